//! ARCHITECTURE.md stays true (issue 13): at most 150 lines, and every file it names in
//! backticks exists, a path as written from the repository root, a bare file name
//! somewhere in the tracked tree.

use std::path::Path;

/// The backticked words of `text` that name a file (end in a source or doc extension).
fn named_files(text: &str) -> Vec<&str> {
    // Not .json: the page names run outputs such as `summary.json`.
    const EXTENSIONS: [&str; 5] = [".rs", ".md", ".toml", ".sh", ".py"];
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|word| !word.contains(' ') && EXTENSIONS.iter().any(|ext| word.ends_with(ext)))
        .collect()
}

/// Whether a file named `name` is anywhere below `dir` (build output and venvs skipped).
fn exists_below(dir: &Path, name: &str) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return false;
    };
    entries.flatten().any(|entry| {
        let path = entry.path();
        let file_name = entry.file_name();
        let skip = [".git", "target", ".venv", "runs"].map(std::ffi::OsStr::new);
        if path.is_dir() {
            !skip.contains(&file_name.as_os_str()) && exists_below(&path, name)
        } else {
            file_name == name
        }
    })
}

#[test]
fn architecture_md_is_short_and_names_only_files_that_exist() {
    let root = crate::harness::repo_root();
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).expect("read it");
    let lines = text.lines().count();
    assert!(
        lines <= 150,
        "ARCHITECTURE.md has {lines} lines; keep it to 150"
    );
    let files = named_files(&text);
    assert!(files.len() > 50, "only {} file names found", files.len());
    let missing: Vec<&str> = files
        .into_iter()
        .filter(|name| {
            if name.contains('/') {
                !root.join(name).exists()
                    && !exists_below(&root, name.rsplit('/').next().unwrap_or(name))
            } else {
                !exists_below(&root, name)
            }
        })
        .collect();
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md names files that do not exist: {missing:?}"
    );
}
