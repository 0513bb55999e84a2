//! The layering ARCHITECTURE.md states, checked on the source: every
//! non-comment line of every file under `src/` is scanned for the paths a
//! layer must not name (`use` lines and inline paths alike).
//!
//! The rules are data ([`RULES`]); a file that breaks a rule for a known,
//! stated reason is listed in the rule's `except`, and an exception that
//! is no longer needed fails the test too, so the list stays true.

use std::path::{Path, PathBuf};

/// One layering rule: files under any of `under` (but none of `not_under`)
/// never name any of `forbidden`.
struct Rule {
    what: &'static str,
    under: &'static [&'static str],
    not_under: &'static [&'static str],
    forbidden: &'static [&'static str],
    /// Files that break the rule today, with the reason.
    except: &'static [(&'static str, &'static str)],
}

const RULES: &[Rule] = &[
    Rule {
        what: "gpu never depends on engine (engine chooses among backends; gpu is one)",
        under: &["src/gpu/"],
        not_under: &[],
        forbidden: &["crate::engine", "super::engine", "super::super::engine"],
        except: &[],
    },
    Rule {
        what: "the reference backend never depends on engine",
        under: &["src/reference/"],
        not_under: &[],
        forbidden: &["crate::engine", "super::engine", "super::super::engine"],
        except: &[],
    },
    Rule {
        what: "the CPU reference never depends on wgpu or the GPU backend",
        under: &[
            "src/model/",
            "src/reference/",
            "src/lane/",
            "src/quasi_steady.rs",
        ],
        not_under: &[],
        forbidden: &["wgpu", "crate::gpu", "super::gpu", "super::super::gpu"],
        except: &[],
    },
    Rule {
        what: "only src/store/ knows Zarr",
        under: &["src/"],
        not_under: &["src/store/"],
        forbidden: &["zarrs"],
        except: &[],
    },
    Rule {
        what: "what backends share lives below them: backend.rs names no backend",
        under: &["src/backend.rs"],
        not_under: &[],
        forbidden: &["crate::reference", "crate::gpu", "crate::engine"],
        except: &[],
    },
    Rule {
        what: "reductions take Datasets, not the sweep's machinery",
        under: &["src/reduce.rs", "src/operating_point.rs"],
        not_under: &[],
        forbidden: &["crate::sweep", "crate::engine", "crate::gpu"],
        except: &[],
    },
    Rule {
        what: "the library does not parse command lines: only cli/ knows anyhow",
        under: &["src/"],
        not_under: &["src/cli/"],
        forbidden: &["anyhow"],
        except: &[],
    },
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("reading src/") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The file's lines without comments (`//` to the end of the line; block
/// comments are not used in src/), numbered from 1.
fn code_lines(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split("//").next().unwrap_or("").to_string()))
        .filter(|(_, l)| !l.trim().is_empty())
        .collect()
}

/// Whether `line` names `path` as a path (not as part of a longer word:
/// `zarrs` is not in `my_zarrs_like`).
fn names(line: &str, path: &str) -> bool {
    line.match_indices(path).any(|(i, _)| {
        let before = line[..i].chars().next_back();
        let after = line[i + path.len()..].chars().next();
        let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
        !word(before) && !word(after)
    })
}

#[test]
fn every_layering_rule_holds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    files.sort();
    assert!(
        files.len() > 40,
        "found only {} files under src/",
        files.len()
    );
    let mut broken = Vec::new();
    for rule in RULES {
        let mut used_exceptions = Vec::new();
        for file in &files {
            let rel = file
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            let applies = rule.under.iter().any(|u| rel.starts_with(u))
                && !rule.not_under.iter().any(|u| rel.starts_with(u));
            if !applies {
                continue;
            }
            let text = std::fs::read_to_string(file).unwrap();
            let hits: Vec<String> = code_lines(&text)
                .into_iter()
                .filter(|(_, l)| rule.forbidden.iter().any(|p| names(l, p)))
                .map(|(n, l)| format!("{rel}:{n}: {}", l.trim()))
                .collect();
            if hits.is_empty() {
                continue;
            }
            if rule.except.iter().any(|(f, _)| *f == rel) {
                used_exceptions.push(rel);
            } else {
                broken.push(format!("{}:\n    {}", rule.what, hits.join("\n    ")));
            }
        }
        for (f, why) in rule.except {
            if !used_exceptions.iter().any(|u| u == f) {
                broken.push(format!(
                    "{}: {f} is listed as an exception ({why}) but no longer breaks the rule; remove it from RULES",
                    rule.what
                ));
            }
        }
    }
    assert!(broken.is_empty(), "layering broken:\n{}", broken.join("\n"));
}

#[test]
fn the_scanner_sees_what_it_must() {
    assert!(names("use zarrs::array::Array;", "zarrs"));
    assert!(names("    move |e: zarrs::array::ArrayError| {", "zarrs"));
    assert!(!names("let my_zarrs_like = 1;", "zarrs"));
    assert!(names("use crate::engine::{Backend};", "crate::engine"));
    assert!(!names("use crate::engines;", "crate::engine"));
    let lines = code_lines("// use wgpu;\nlet x = 1; // wgpu here\nuse wgpu::X;\n");
    assert_eq!(lines.len(), 2);
    assert!(!names(&lines[0].1, "wgpu") && names(&lines[1].1, "wgpu"));
}
