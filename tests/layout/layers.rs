//! Which crate may depend on which (ARCHITECTURE.md, "Crates"): read from
//! every workspace member's `Cargo.toml`, so a crate added or a dependency
//! taken across a layer fails here first.

use std::collections::BTreeMap;

use toml::Table;

use super::root;

/// Each workspace member (its folder) and the swarmpass crates (folders)
/// it may use in `[dependencies]` and `[build-dependencies]`.
/// Dev-dependencies are the tests' and may reach anything.
const ALLOWED: [(&str, &[&str]); 8] = [
    // The contracts: what crosses a process boundary.
    ("shared", &[]),
    // The pure model: the scenario and the laws, on the contracts' types.
    ("model", &["shared"]),
    // What every process stands on: iceoryx2, the step board, ringing.
    ("runtime", &["shared"]),
    // Process shells. The world reads the scenario (never a method:
    // `the_world_never_reaches_a_method`).
    ("world", &["shared", "model", "runtime"]),
    // A drone's companion computer has no world.
    ("agent", &["shared", "model", "runtime"]),
    ("bridge", &["shared", "model", "runtime"]),
    // The orchestrator checks scenarios with the world's own checks.
    ("orchestrator", &["shared", "model", "runtime", "world"]),
    // The in-process swarm flies the agent over the world's physics: only
    // here may the two meet.
    (
        "tests",
        &[
            "shared",
            "model",
            "runtime",
            "world",
            "agent",
            "orchestrator",
            "bridge",
        ],
    ),
];

/// The parts of [`model`] that decide: the world, which is physics and
/// sensors only, names none of them.
const DECIDING: [&str; 7] = [
    "model::method",
    "model::registry",
    "model::los",
    "model::containment",
    "model::neighbours",
    "model::perception",
    "model::failsafe",
];

fn manifest(dir: &str) -> Table {
    manifest_at(&format!("{dir}/Cargo.toml"))
}

/// A TOML file of the tree, by its path from the root.
fn manifest_at(path: &str) -> Table {
    let path = root().join(path);
    let text = std::fs::read_to_string(&path).unwrap();
    text.parse()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The workspace's members, as folders.
pub(crate) fn members() -> Vec<String> {
    let root = manifest(".");
    root["workspace"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap().to_string())
        .collect()
}

/// Package name → folder, for every member.
fn folders() -> BTreeMap<String, String> {
    members()
        .into_iter()
        .map(|dir| {
            let name = manifest(&dir)["package"]["name"]
                .as_str()
                .unwrap()
                .to_string();
            (name, dir)
        })
        .collect()
}

/// The member folders `dir` depends on (normal and build dependencies).
fn uses(dir: &str, folders: &BTreeMap<String, String>) -> Vec<String> {
    let m = manifest(dir);
    ["dependencies", "build-dependencies"]
        .iter()
        .filter_map(|section| m.get(*section).and_then(|s| s.as_table()))
        .flat_map(|deps| deps.keys())
        .filter_map(|name| folders.get(name).cloned())
        .collect()
}

#[test]
fn every_crate_is_in_the_layer_table() {
    let listed: Vec<&str> = ALLOWED.iter().map(|(c, _)| *c).collect();
    for m in members() {
        assert!(
            listed.contains(&m.as_str()),
            "workspace member {m} has no row in tests/layout/layers.rs ALLOWED"
        );
    }
}

#[test]
fn each_crate_depends_only_on_the_crates_below_it() {
    let folders = folders();
    let mut crossed = Vec::new();
    for (krate, allowed) in ALLOWED {
        for used in uses(krate, &folders) {
            if !allowed.contains(&used.as_str()) {
                crossed.push(format!("{krate} depends on {used}"));
            }
        }
    }
    assert!(
        crossed.is_empty(),
        "layers crossed:\n{}",
        crossed.join("\n")
    );
}

#[test]
fn the_world_never_reaches_a_method() {
    let mut found = Vec::new();
    let mut files = Vec::new();
    super::rust_files(&root().join("world"), &mut files);
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for path in DECIDING.iter().filter(|p| text.contains(*p)) {
            found.push(format!("{} names {path}", file.display()));
        }
    }
    assert!(found.is_empty(), "the world decides:\n{}", found.join("\n"));
}

/// A method is added by its `MethodKind` variant, its `traits()` and its
/// registry arm (docs/adding-a-method.md): the process shells read its
/// `MethodTraits`, never the kind, so none of them changes.
#[test]
fn no_process_shell_names_a_method_kind() {
    let mut found = Vec::new();
    for krate in ["agent", "world", "orchestrator", "bridge"] {
        let mut files = Vec::new();
        super::rust_files(&root().join(krate), &mut files);
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            // Unit tests may pick a kind to test with.
            let code = text.split("#[cfg(test)]").next().unwrap_or_default();
            if code.contains("MethodKind") {
                found.push(file.display().to_string());
            }
        }
    }
    assert!(
        found.is_empty(),
        "these read the method's kind, not its traits:\n{}",
        found.join("\n")
    );
}

#[test]
fn every_advisory_waiver_says_why_and_when_it_is_reviewed() {
    let deny = manifest_at("deny.toml");
    let waivers = deny["advisories"]["ignore"].as_array().unwrap();
    for w in waivers {
        let id = w["id"].as_str().unwrap_or("?");
        let reason = w.get("reason").and_then(|r| r.as_str()).unwrap_or("");
        let dated = reason.split("review ").nth(1).is_some_and(|d| {
            let d = d.as_bytes();
            d.len() >= 7 && d[4] == b'-' && d[..4].iter().chain(&d[5..7]).all(u8::is_ascii_digit)
        });
        assert!(
            dated,
            "deny.toml waiver {id}: its reason must end \"review YYYY-MM\", got {reason:?}"
        );
    }
}

/// A per-crate override in `[profile.dev.package]` names a package of
/// Cargo.lock: one left behind by a dependency's removal or rename fails
/// here rather than silently doing nothing.
#[test]
fn every_dev_profile_override_names_a_locked_package() {
    let workspace = manifest_at("Cargo.toml");
    let overrides = workspace["profile"]["dev"]["package"].as_table().unwrap();
    let lock = manifest_at("Cargo.lock");
    let locked: Vec<&str> = lock["package"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p["name"].as_str())
        .collect();
    for name in overrides.keys().filter(|k| *k != "*") {
        assert!(
            locked.contains(&name.as_str()),
            "[profile.dev.package.{name}] names no package of Cargo.lock"
        );
    }
}
