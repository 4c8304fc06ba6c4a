//! ARCHITECTURE.md stays true (issue 13): at most 150 lines, and every file it names in
//! backticks exists, a path as written from the repository root, a bare file name
//! somewhere in the tracked tree.

use std::collections::HashSet;
use std::ffi::{OsStr, OsString};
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

/// The names of the files below `dir` (build output, venvs and runs skipped), read once.
fn file_names_below(dir: &Path, into: &mut HashSet<OsString>) {
    const SKIPPED: [&str; 4] = [".git", "target", ".venv", "runs"];
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        if entry.path().is_dir() {
            if !SKIPPED.iter().any(|skipped| name == OsStr::new(skipped)) {
                file_names_below(&entry.path(), into);
            }
        } else {
            into.insert(name);
        }
    }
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
    let mut names = HashSet::new();
    file_names_below(&root, &mut names);
    let missing: Vec<&str> = files
        .into_iter()
        .filter(|file| {
            let name = file.rsplit('/').next().unwrap_or(file);
            !root.join(file).exists() && !names.contains(OsStr::new(name))
        })
        .collect();
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md names files that do not exist: {missing:?}"
    );
}
