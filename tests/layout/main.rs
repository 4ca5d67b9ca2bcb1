//! The tree's own rules, checked on the sources (ARCHITECTURE.md, "Crates"):
//! each type name means one thing in the whole workspace, no source file is
//! too long to read, comments cite the thesis or `docs/`, never a file
//! outside the repository nor an issue of a tracker, each crate depends
//! only on the crates below it (the agent never on the world), and every
//! advisory waiver is dated.

mod layers;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Longest source file under `*/src`, lines.
const MAX_LINES: usize = 800;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() && p.file_name().is_some_and(|n| n != "target") {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn sources() -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    for c in layers::members() {
        rust_files(&root().join(c), &mut files);
    }
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p.strip_prefix(root()).unwrap().to_path_buf(), text)
        })
        .collect()
}

/// Every `struct`, `enum` and `trait` (any visibility) and every `pub type`
/// (a private `type` is an associated type or a local alias).
fn defined_types(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let (public, rest) = match l.strip_prefix("pub ") {
                Some(r) => (true, r),
                None => match l.strip_prefix("pub(") {
                    Some(r) => (true, r.split_once(") ")?.1),
                    None => (false, l),
                },
            };
            let rest = ["struct ", "enum ", "trait "]
                .iter()
                .find_map(|k| rest.strip_prefix(k))
                .or_else(|| rest.strip_prefix("type ").filter(|_| public))?;
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            name.starts_with(char::is_uppercase).then_some(name)
        })
        .collect()
}

/// Names defined twice on purpose: one definition per cargo feature (only
/// one built), or private to each binary's `main.rs` (never imported).
const FEATURE_TWINS: [&str; 3] = [
    // orchestrator/src/flight_record: `record.rs` with the view, `absent.rs` without.
    "FlightRecord",
    // Each binary's own command line (clap), private to its `main.rs`.
    "Cli",
    "Cmd",
];

#[test]
fn every_type_name_is_defined_once() {
    let mut seen: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (path, text) in sources() {
        for name in defined_types(&text)
            .into_iter()
            .filter(|n| !FEATURE_TWINS.contains(&n.as_str()))
        {
            seen.entry(name)
                .or_default()
                .push(path.display().to_string());
        }
    }
    let twice: Vec<String> = seen
        .iter()
        .filter(|(_, at)| at.len() > 1)
        .map(|(name, at)| format!("{name}: {}", at.join(", ")))
        .collect();
    assert!(
        twice.is_empty(),
        "one name, several types:\n{}",
        twice.join("\n")
    );
}

#[test]
fn no_source_file_is_over_800_lines() {
    let long: Vec<String> = sources()
        .into_iter()
        .filter(|(p, _)| p.components().any(|c| c.as_os_str() == "src"))
        .map(|(p, t)| (p, t.lines().count()))
        .filter(|(_, n)| *n > MAX_LINES)
        .map(|(p, n)| format!("{}: {n} lines", p.display()))
        .collect();
    assert!(long.is_empty(), "{}", long.join("\n"));
}

#[test]
fn comments_cite_nothing_outside_the_repository() {
    // The spec and the measurement notes live beside the checkout, not in
    // it: a reader of the repository cannot follow such a citation.
    let outside = [
        concat!("SPEC ", "§"),
        concat!("NOTES", ".md"),
        concat!("../", "shared/"),
    ];
    let mut cited = Vec::new();
    for (path, text) in sources() {
        for (n, line) in text.lines().enumerate() {
            if outside.iter().any(|o| line.contains(o)) || cites_an_issue(line) {
                cited.push(format!("{}:{}: {}", path.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(cited.is_empty(), "{}", cited.join("\n"));
}

/// The word "issue" followed by a number (with or without `#`): a
/// tracker's entry, which a reader of the repository cannot follow.
fn cites_an_issue(line: &str) -> bool {
    let lower = line.to_lowercase();
    let number_after = |i: usize| {
        let rest = lower[i..].trim_start_matches(['#', ' ']);
        rest.starts_with(|c: char| c.is_ascii_digit())
    };
    lower
        .match_indices("issue")
        .any(|(i, w)| number_after(i + w.len()))
}

#[test]
fn an_issue_number_is_a_citation_and_a_word_is_not() {
    assert!(cites_an_issue(concat!("// see issue", " 14")));
    assert!(cites_an_issue(concat!("// fixed in Issue", " #3")));
    assert!(!cites_an_issue("// the issue is the wall clock"));
    assert!(!cites_an_issue("// issues 0 commands"));
}

#[test]
fn the_agent_never_depends_on_the_world() {
    let manifest = std::fs::read_to_string(root().join("agent/Cargo.toml")).unwrap();
    assert!(
        !manifest.contains("swarmpass-world"),
        "agent/Cargo.toml names the world: a drone's companion computer has no world"
    );
}

#[test]
fn the_scanner_finds_every_kind_of_definition() {
    // The scanner itself: what the rule above counts as a definition.
    let text = "pub struct Alpha;\npub(crate) enum Beta {}\n    pub trait Gamma {}\nstruct Delta;\n    type Error = String;\npub type Epsilon = u8;";
    assert_eq!(
        defined_types(text),
        ["Alpha", "Beta", "Gamma", "Delta", "Epsilon"]
    );
}
