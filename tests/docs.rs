//! The commands and files that README.md and docs/model.md cite exist: every number there
//! names the command that prints it, so a renamed example, bench, test, script or subcommand
//! would leave a number without its source. Cheap: files are only looked up, and each cited
//! subcommand is asked for `--help`; nothing long is run.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

const DOCS: [&str; 2] = ["README.md", "docs/model.md"];

fn read(doc: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(doc))
        .unwrap_or_else(|e| panic!("{doc}: {e}"))
}

fn is_path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/')
}

/// The word right after every occurrence of `prefix` (path characters only).
fn words_after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    text.match_indices(prefix)
        .map(|(i, _)| {
            let rest = &text[i + prefix.len()..];
            let end = rest.find(|c: char| !is_path_char(c)).unwrap_or(rest.len());
            rest[..end].trim_end_matches(['.', '/'])
        })
        .filter(|w| !w.is_empty())
        .collect()
}

/// Repository paths cited in the text: tokens that start with one of the repository's
/// top-level directories, at a word boundary.
fn cited_paths(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for dir in [
        "src/",
        "tests/",
        "benches/",
        "examples/",
        "tools/",
        "scenes/",
        "figures/",
        "docs/",
        "assets/",
    ] {
        for (i, _) in text.match_indices(dir) {
            let boundary = text[..i]
                .chars()
                .next_back()
                .is_none_or(|c| !is_path_char(c));
            if !boundary {
                continue;
            }
            let rest = &text[i..];
            let end = rest.find(|c: char| !is_path_char(c)).unwrap_or(rest.len());
            let p = rest[..end].trim_end_matches('.');
            // A glob or a placeholder is not a path.
            if !p.contains('*') && !rest[end..].starts_with('*') {
                out.insert(p.to_string());
            }
        }
    }
    out
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn cited_examples_benches_and_tests_exist() {
    for doc in DOCS {
        let text = read(doc);
        for (flag, dir) in [
            ("--example ", "examples"),
            ("--bench ", "benches"),
            ("--test ", "tests"),
        ] {
            for name in words_after(&text, flag) {
                let f = root().join(dir).join(format!("{name}.rs"));
                assert!(
                    f.is_file(),
                    "{doc} cites `{flag}{name}`: no {}",
                    f.display()
                );
            }
        }
    }
}

#[test]
fn cited_files_exist() {
    for doc in DOCS {
        let text = read(doc);
        let paths = cited_paths(&text);
        assert!(
            !paths.is_empty(),
            "{doc}: no paths found (the scan is broken)"
        );
        for p in paths {
            assert!(
                root().join(&p).exists(),
                "{doc} cites `{p}`, which does not exist"
            );
        }
        for p in words_after(&text, "<!-- from ") {
            assert!(
                root().join(p).is_file(),
                "{doc}: `<!-- from {p} -->` does not exist"
            );
        }
    }
}

#[test]
fn cited_subcommands_exist() {
    let mut subcommands = BTreeSet::new();
    for doc in DOCS {
        // Commands are in code spans (which the prose wraps across lines) or code blocks.
        let text = read(doc).replace('\n', " ");
        for prefix in ["`saltation ", "cargo run --release -- "] {
            for w in words_after(&text, prefix) {
                if w.chars().all(|c| c.is_ascii_lowercase() || c == '-') {
                    subcommands.insert(w.to_string());
                }
            }
        }
    }
    assert!(subcommands.contains("reproduce") && subcommands.contains("run"));
    for sub in subcommands {
        let o = Command::new(env!("CARGO_BIN_EXE_saltation"))
            .args([sub.as_str(), "--help"])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "the docs cite `saltation {sub}`, which is not a subcommand: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
