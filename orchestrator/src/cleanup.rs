//! Leftovers of runs whose orchestrator died (SIGKILL, power loss): their
//! children died with them (PR_SET_PDEATHSIG), but iceoryx2 resources stay
//! until someone removes them. `up` does, before it starts.

use std::path::Path;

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

/// Removes what runs of dead orchestrators left behind; returns how many
/// runs it cleaned.
pub fn stale_runs() -> usize {
    let root = Path::new("/tmp/iceoryx2");
    let dirs = [
        root.join("nodes"),
        root.join("services"),
        Path::new("/dev/shm").to_path_buf(),
    ];
    // Run roots are named by the orchestrator's pid.
    let roots = entries(Path::new(shared::ipc::RUNS_ROOT))
        .into_iter()
        .filter_map(|pid| pid.parse::<u32>().ok())
        .map(shared::run::prefix);
    let mut prefixes: Vec<String> = dirs
        .iter()
        .flat_map(|d| entries(d))
        .chain(roots)
        .filter_map(|n| dead_prefix(&n))
        .collect();
    prefixes.sort();
    prefixes.dedup();
    for prefix in &prefixes {
        // iceoryx2's own cleanup first: it knows every resource of a node.
        if let Ok(cfg) = shared::ipc::run_config(prefix) {
            let _ = shared::ipc::node_liveness(&cfg, shared::ipc::Cleanup::Remove);
        }
        for d in &dirs {
            for name in entries(d)
                .into_iter()
                .filter(|n| n.starts_with(prefix.as_str()))
            {
                let p = d.join(&name);
                let _ = std::fs::remove_file(&p).or_else(|_| std::fs::remove_dir_all(&p));
            }
        }
        let _ = std::fs::remove_dir_all(shared::ipc::run_root(prefix));
        tracing::info!(prefix, "cleaned up a dead run");
    }
    prefixes.len()
}
