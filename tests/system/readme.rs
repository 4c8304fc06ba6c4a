//! The README's tables of deterministic figures are what the binary prints now:
//! `scripts/figures.sh --check` reruns every command behind them (about 400 in-process
//! runs, four replays and a tune of the MRCLAM data) and fails with a diff naming the stale table;
//! it checks the wire contract's generated files (schema.json, docs/protocol.md) too.

use std::process::Command;

#[test]
fn readme_figures_match_the_binary() {
    let root = &crate::harness::repo_root();
    let output = Command::new("bash")
        .arg(root.join("scripts/figures.sh"))
        .arg("--check")
        .env("BIKELOOP_BIN", env!("CARGO_BIN_EXE_bikeloop"))
        .current_dir(root)
        .output()
        .expect("run scripts/figures.sh --check");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "README figures are stale (run `bash scripts/figures.sh`):\n{stdout}\n{stderr}"
    );
    // Every marked block was checked, not only some: the count comes from the README.
    let readme = std::fs::read_to_string(root.join("README.md")).expect("read README.md");
    let blocks = readme.matches("<!-- figures: ").count();
    assert!(blocks >= 8, "README has {blocks} generated blocks");
    assert!(
        stdout.contains(&format!(
            "the {blocks} generated README tables and the contract files match the binary"
        )),
        "{stdout}\n{stderr}"
    );
}
