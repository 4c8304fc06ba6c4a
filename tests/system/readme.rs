//! The README's tables of deterministic figures are what the binary prints now:
//! `scripts/figures.sh --check` reruns every command behind them (about 400 in-process
//! runs, four replays and a tune of the MRCLAM data) and fails with a diff naming the stale table;
//! it checks the wire contract's generated files (schema.json, docs/protocol.md) and the
//! gallery's pictures (docs/gallery/*.svg) too.

#[test]
fn readme_figures_match_the_binary() {
    let run = crate::harness::script(
        "scripts/figures.sh",
        &["--check"],
        "README figures are stale (run `bash scripts/figures.sh`)",
    );
    // Every marked block was checked, not only some: the count comes from the README.
    let readme = std::fs::read_to_string(crate::harness::repo_root().join("README.md"))
        .expect("read README.md");
    let blocks = readme.matches("<!-- figures: ").count();
    assert!(blocks >= 8, "README has {blocks} generated blocks");
    run.expect_stdout(&format!(
        "the {blocks} generated README tables, the contract files and the gallery's pictures match the binary"
    ));
}
