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

/// The module paths (lower-case segments) that `text` names after `crate::` or
/// `super::`, grouped imports (`crate::{a::X, b}`) spread out; `super` paths come back
/// with a leading `super`.
fn module_paths(text: &str) -> Vec<Vec<String>> {
    fn segments(mut rest: &str, mut path: Vec<String>, out: &mut Vec<Vec<String>>) {
        loop {
            rest = rest.trim_start();
            if let Some(group) = rest.strip_prefix('{') {
                let mut depth = 0;
                let mut start = 0;
                for (i, c) in group.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => {
                            segments(&group[start..i], path.clone(), out);
                            return;
                        }
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            segments(&group[start..i], path.clone(), out);
                            start = i + 1;
                        }
                        _ => {}
                    }
                }
                return;
            }
            let end = rest
                .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'))
                .unwrap_or(rest.len());
            if end == 0 {
                break;
            }
            path.push(rest[..end].to_owned());
            match rest[end..].strip_prefix("::") {
                Some(next) => rest = next,
                None => break,
            }
        }
        if !path.is_empty() {
            out.push(path);
        }
    }
    let mut out = Vec::new();
    for (marker, lead) in [("crate::", None), ("super::", Some("super"))] {
        for (at, _) in text.match_indices(marker) {
            let before = text[..at].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let path = lead.map(|l| vec![l.to_owned()]).unwrap_or_default();
            segments(&text[at + marker.len()..], path, &mut out);
        }
    }
    out
}

/// The `.rs` files below `dir`.
fn rust_files(dir: &Path, into: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir)
        .expect("read a source folder")
        .flatten()
    {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, into);
        } else if path.extension() == Some(OsStr::new("rs")) {
            into.push(path);
        }
    }
}

/// The file a module path names from `file` (the longest prefix that is a file; a
/// module's own `mod.rs` or the crate root, which only re-export, name nothing).
fn resolve(src: &Path, file: &Path, path: &[String]) -> Option<std::path::PathBuf> {
    let (base, segments) = match path.split_first() {
        Some((first, rest)) if first == "super" => {
            let dir = file.parent()?;
            let dir = if file.file_name() == Some(OsStr::new("mod.rs")) {
                dir.parent()?
            } else {
                dir
            };
            (dir.to_path_buf(), rest)
        }
        _ => (src.to_path_buf(), path),
    };
    (1..=segments.len()).rev().find_map(|n| {
        let mut module = base.clone();
        for segment in &segments[..n] {
            module.push(segment);
        }
        let as_file = module.with_extension("rs");
        (as_file.is_file() && as_file != file).then_some(as_file)
    })
}

/// Inside every crate, no production file imports, directly or through others, a file
/// that imports it (the test modules at a file's end are left out; so are re-exports
/// through a crate root or a `mod.rs`, which this reading does not follow).
#[test]
fn no_crate_has_an_import_circle_between_its_files() {
    let root = crate::harness::repo_root();
    let mut circles = Vec::new();
    let mut crates = vec![root.join("src")];
    for entry in std::fs::read_dir(&root).expect("read the root").flatten() {
        let src = entry.path().join("src");
        if entry.path().join("Cargo.toml").is_file() && src.is_dir() {
            crates.push(src);
        }
    }
    let mut edges_seen = 0;
    for src in crates {
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        let mut edges: std::collections::BTreeMap<_, std::collections::BTreeSet<_>> =
            Default::default();
        for file in &files {
            let text = std::fs::read_to_string(file).expect("read a source file");
            let production = text.split("#[cfg(test)]").next().unwrap_or("");
            let code: String = production
                .lines()
                .filter(|line| !line.trim_start().starts_with("//"))
                .collect::<Vec<_>>()
                .join("\n");
            let targets = edges.entry(file.clone()).or_default();
            for path in module_paths(&code) {
                if let Some(target) = resolve(&src, file, &path) {
                    targets.insert(target);
                }
            }
            edges_seen += targets.len();
        }
        // A file is on a circle when it reaches itself.
        for start in &files {
            let mut stack = vec![start.clone()];
            let mut seen = HashSet::new();
            while let Some(file) = stack.pop() {
                for next in edges.get(&file).into_iter().flatten() {
                    if next == start {
                        circles.push(start.strip_prefix(&root).unwrap_or(start).to_owned());
                    } else if seen.insert(next.clone()) {
                        stack.push(next.clone());
                    }
                }
            }
        }
    }
    assert!(edges_seen > 100, "only {edges_seen} imports read");
    circles.sort();
    circles.dedup();
    assert!(circles.is_empty(), "files on an import circle: {circles:?}");
}

/// The Rust files below `dir` that are not tests, examples or benches (by folder).
fn production_sources(dir: &Path, into: &mut Vec<std::path::PathBuf>) {
    const SKIPPED: [&str; 7] = [
        ".git", "target", ".venv", "runs", "tests", "examples", "benches",
    ];
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if !SKIPPED
                .iter()
                .any(|skipped| entry.file_name() == OsStr::new(skipped))
            {
                production_sources(&path, into);
            }
        } else if path.extension() == Some(OsStr::new("rs")) {
            into.push(path);
        }
    }
}

/// Issue 13's rule: no production file over 600 lines, its unit tests (from its
/// `#[cfg(test)]` on) not counted. Regression: `src/cmd/tune/mod.rs` grew to 601 with
/// `--jobs` and nothing said so.
#[test]
fn no_production_file_is_over_600_lines() {
    let root = crate::harness::repo_root();
    let mut files = Vec::new();
    production_sources(&root, &mut files);
    assert!(files.len() > 100, "only {} sources found", files.len());
    let long: Vec<String> = files
        .iter()
        .filter_map(|path| {
            let text = std::fs::read_to_string(path).expect("read a source");
            let lines: Vec<&str> = text.lines().collect();
            // The first `#[cfg(test)]` on an inline module (`mod tests {`), not on a
            // `mod x;` declaration.
            let lines = (0..lines.len())
                .find(|&i| {
                    lines[i].trim() == "#[cfg(test)]"
                        && lines
                            .get(i + 1)
                            .is_some_and(|next| next.trim_end().ends_with('{'))
                })
                .unwrap_or(lines.len());
            let name = path.strip_prefix(&root).unwrap_or(path).display();
            (lines > 600).then(|| format!("{name}: {lines} lines"))
        })
        .collect();
    assert!(long.is_empty(), "over 600 lines: {long:?}");
}

/// Regression (issue 30): ARCHITECTURE.md still counted 21 fault kinds after `wheel-spin` was
/// removed. The number both pages give is the length of `bikeloop faults`' list.
#[test]
fn the_docs_count_the_fault_kinds_that_bikeloop_faults_lists() {
    let run = crate::harness::bikeloop(&["faults", "--format", "json"]);
    run.expect_code(0);
    let kinds = run.json().as_array().expect("a list of kinds").len();
    let root = crate::harness::repo_root();
    for (file, before) in [
        ("ARCHITECTURE.md", "is the kind table ("),
        ("README.md", "`bikeloop faults` lists the "),
    ] {
        let text = std::fs::read_to_string(root.join(file)).expect("read the page");
        let at = text
            .find(before)
            .unwrap_or_else(|| panic!("{file} no longer says {before:?}"));
        let stated: String = text[at + before.len()..]
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        assert_eq!(stated, kinds.to_string(), "{file} counts the fault kinds");
    }
}
