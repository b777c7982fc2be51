//! Every file that a doc or a program output cites exists in the repository, every
//! `docs/paper-notes.md#anchor` it cites exists in that file, and nothing cites notes a
//! user cannot open.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The texts a user reads: the README, docs, scenario files, and the recorded outputs of
/// reproduce and check (tests/golden), each with its name.
fn texts() -> Vec<(String, String)> {
    let mut files = vec![root().join("README.md")];
    for dir in [
        "docs",
        "scenarios",
        "scenarios/examples",
        "scenarios/sweeps",
        "crates/ppsmc/tests/golden/reproduce",
        "crates/ppsmc/tests/golden/check",
    ] {
        let Ok(entries) = std::fs::read_dir(root().join(dir)) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.extension()
                .is_some_and(|x| ["md", "toml", "txt", "json"].contains(&x.to_str().unwrap_or("")))
            {
                files.push(p);
            }
        }
    }
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            (
                p.strip_prefix(root()).unwrap_or(&p).display().to_string(),
                text,
            )
        })
        .collect()
}

/// Repository paths written in a text: tokens starting with a top-level folder of the
/// repository and naming a file (an extension), without trailing punctuation.
fn cited_paths(text: &str) -> BTreeSet<String> {
    const TOPS: [&str; 6] = [
        "docs/",
        "scenarios/",
        "crates/",
        "bench/",
        "examples/",
        ".ci/",
    ];
    let mut out = BTreeSet::new();
    for raw in text.split(|c: char| c.is_whitespace() || "`()[]<>\"'|,;".contains(c)) {
        let token = raw.trim_end_matches(['.', ':', '*']);
        if !TOPS.iter().any(|t| token.starts_with(t)) || token.contains('*') {
            continue;
        }
        let file = token.split('#').next().unwrap_or(token);
        let has_ext = Path::new(file).extension().is_some();
        if has_ext && !file.contains("NAME") && !file.contains('{') && !token.ends_with("-N") {
            out.insert(token.to_string());
        }
    }
    out
}

fn anchors(doc: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for part in doc.split("<a id=\"").skip(1) {
        if let Some(id) = part.split('"').next() {
            out.insert(id.to_string());
        }
    }
    out
}

#[test]
fn every_cited_file_and_paper_notes_anchor_exists() {
    let notes = std::fs::read_to_string(root().join("docs/paper-notes.md")).expect("notes");
    let ids = anchors(&notes);
    assert!(
        ids.contains("claim-1") && ids.contains("defaults"),
        "{ids:?}"
    );
    let mut missing = Vec::new();
    for (name, text) in texts() {
        for cited in cited_paths(&text) {
            let (file, anchor) = match cited.split_once('#') {
                Some((f, a)) => (f.to_string(), Some(a.to_string())),
                None => (cited.clone(), None),
            };
            if !root().join(&file).exists() {
                missing.push(format!("{name}: cites {file}, which does not exist"));
            }
            if let Some(a) = anchor
                && file == "docs/paper-notes.md"
                && !ids.contains(&a)
            {
                missing.push(format!(
                    "{name}: cites {file}#{a}, which has no such anchor"
                ));
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn nothing_cites_notes_outside_the_repository() {
    for (name, text) in texts() {
        // Spelled in pieces so that this file does not cite them itself.
        for word in [
            concat!("PAPER", "-NOTES"),
            concat!("..", "/shared"),
            concat!("shared", "/paper"),
        ] {
            assert!(!text.contains(word), "{name} cites {word}");
        }
    }
}
