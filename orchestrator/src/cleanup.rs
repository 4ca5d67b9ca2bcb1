//! Leftovers of runs whose orchestrator died (SIGKILL, power loss): their
//! children died with them (PR_SET_PDEATHSIG), but iceoryx2 resources stay
//! until someone removes them. `up` does, before it starts, and so does
//! `orchestrator clean`; a run that ends removes its own on the way out
//! ([`finished_run`]).
//!
//! A run keeps its iceoryx2 node and service files and its step board in
//! a root of its own ([`runtime::ipc::run_root`], named by the
//! orchestrator's pid), and its segments as files named after its prefix
//! in `/dev/shm` (`global_mgmt`, `.data`). Runs of older versions used
//! iceoryx2's default root: files named after the prefix in
//! `/tmp/iceoryx2/services`, and one directory per node under
//! `/tmp/iceoryx2/nodes/<node id>/` whose files carry the prefix; those are
//! cleaned too.

use std::path::{Path, PathBuf};

const IOX_ROOT: &str = "/tmp/iceoryx2";

/// The prefix of the run `name` belongs to, if its orchestrator is dead.
fn dead_prefix(name: &str) -> Option<String> {
    let pid = shared::run::orchestrator_of(name)?;
    // SAFETY: signal 0 only checks whether the pid exists.
    let alive = pid == std::process::id() || unsafe { libc::kill(pid as i32, 0) } == 0;
    (!alive).then(|| shared::run::prefix(pid))
}

fn entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

/// Directories whose entries are named after a run's prefix (`nodes`
/// holds such files, beside the node directories).
fn flat_dirs() -> [PathBuf; 3] {
    [
        Path::new(IOX_ROOT).join("nodes"),
        Path::new(IOX_ROOT).join("services"),
        Path::new("/dev/shm").to_path_buf(),
    ]
}

/// Every node directory with the names of the files inside it.
fn node_dirs() -> Vec<(PathBuf, Vec<String>)> {
    let nodes = Path::new(IOX_ROOT).join("nodes");
    entries(&nodes)
        .into_iter()
        .filter(|id| nodes.join(id).is_dir())
        .map(|id| {
            let dir = nodes.join(id);
            let names = entries(&dir);
            (dir, names)
        })
        .collect()
}

/// Removes every resource of the run with `prefix` (its orchestrator must
/// be gone, or be this process at its end).
fn remove_run(prefix: &str) {
    // iceoryx2's own cleanup first: it knows every resource of a node.
    if let Ok(cfg) = runtime::ipc::run_config(prefix) {
        let _ = runtime::ipc::node_liveness(&cfg, runtime::ipc::Cleanup::Remove);
    }
    for d in flat_dirs() {
        for name in entries(&d).into_iter().filter(|n| n.starts_with(prefix)) {
            let p = d.join(&name);
            let _ = std::fs::remove_file(&p).or_else(|_| std::fs::remove_dir_all(&p));
        }
    }
    let _ = std::fs::remove_dir_all(runtime::ipc::run_root(prefix));
    for (dir, names) in node_dirs() {
        // A node directory is the run's if its files are; a directory
        // mixing runs (never seen) keeps the other run's files.
        for name in names.iter().filter(|n| n.starts_with(prefix)) {
            let _ = std::fs::remove_file(dir.join(name));
        }
        if !names.is_empty() && entries(&dir).is_empty() {
            let _ = std::fs::remove_dir(&dir);
        }
    }
}

/// Removes what runs of dead orchestrators left behind; returns how many
/// runs it cleaned.
pub fn stale_runs() -> usize {
    let nodes = node_dirs().into_iter().flat_map(|(_, names)| names);
    let roots = entries(&runtime::ipc::runs_root())
        .into_iter()
        .filter_map(|pid| pid.parse::<u32>().ok())
        .map(shared::run::prefix);
    let mut prefixes: Vec<String> = flat_dirs()
        .iter()
        .flat_map(|d| entries(d))
        .chain(nodes)
        .chain(roots)
        .filter_map(|n| dead_prefix(&n))
        .collect();
    prefixes.sort();
    prefixes.dedup();
    for prefix in &prefixes {
        remove_run(prefix);
        tracing::info!(prefix, "cleaned up a dead run");
    }
    prefixes.len()
}

/// Removes what this orchestrator's run (and its latency baseline) left,
/// once every child is reaped: a finished run leaves nothing behind.
pub fn finished_run() {
    let pid = std::process::id();
    // The baseline's prefix extends the run's: removing the run's covers it.
    remove_run(&shared::run::prefix(pid));
}

/// `orchestrator clean`: [`stale_runs`], and the network namespaces of
/// dead soaks ([`crate::soak::hosts::remove_stale`]), said aloud.
pub fn clean() -> usize {
    let n = stale_runs();
    let spaces = crate::soak::hosts::remove_stale();
    println!("cleaned {n} dead run(s), {spaces} dead soak namespace(s)");
    n
}

/// The files of the run with `prefix` still in /dev/shm or /tmp/iceoryx2
/// (node directories' files too), and its root if it is still there.
pub fn files_of(prefix: &str) -> Vec<String> {
    let root = runtime::ipc::run_root(prefix);
    let root = root.exists().then(|| root.display().to_string());
    let nodes = node_dirs()
        .into_iter()
        .flat_map(|(dir, names)| names.into_iter().map(move |n| dir.join(n)));
    flat_dirs()
        .into_iter()
        .flat_map(|d| entries(&d).into_iter().map(move |n| d.join(n)))
        .chain(nodes)
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
        })
        .map(|p| p.display().to_string())
        .chain(root)
        .collect()
}
