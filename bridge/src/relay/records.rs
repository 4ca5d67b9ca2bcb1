//! What the relay keeps on disk: the step a joined host flies, and on the
//! main host the joined hosts' logs; a joined host's sending of them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::prelude::Config;
use model::scenario::MAIN_HOST;
use shared::topic::node_name;
use shared::wire::{self, Packet};

use crate::placement::VehiclePlacement;
use crate::streams::Streams;

/// The newest step a joined host flies, written out at every new one.
#[derive(Default)]
pub(super) struct StepNote {
    step: Option<u64>,
}

impl StepNote {
    pub(super) fn note(&mut self, file: Option<&Path>, step: u64) {
        let (Some(file), true) = (file, self.step.is_none_or(|s| step > s)) else {
            return;
        };
        self.step = Some(step);
        let tmp = file.with_extension("tmp");
        let wrote =
            std::fs::write(&tmp, step.to_string()).and_then(|()| std::fs::rename(&tmp, file));
        if let Err(e) = wrote {
            tracing::warn!("{}: {e}", file.display());
        }
    }
}

/// The main host, once the run stops: the joined hosts' logs, kept in
/// `<run dir>/logs/<host>/` until every host sent its last (or a deadline).
#[derive(Default)]
pub(super) struct Logs {
    done: BTreeSet<String>,
    stopped: Option<Instant>,
}

/// How long the main host's bridge waits for the other hosts' logs.
const LOGS_WAIT: Duration = Duration::from_millis(2500);

impl Logs {
    pub(super) fn keep(&mut self, hosts_dir: Option<&Path>, host: &str, name: &str, text: &[u8]) {
        let Some(run_dir) = hosts_dir.and_then(Path::parent) else {
            return;
        };
        if name.is_empty() {
            self.done.insert(host.to_string());
            return;
        }
        // A name, never a path: what a peer sends stays in its folder.
        let file = Path::new(name).file_name().unwrap_or_default();
        let dir = run_dir.join("logs").join(host);
        if let Err(e) =
            std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(dir.join(file), text))
        {
            tracing::warn!(host, "log {name} not kept: {e}");
        }
    }

    /// Whether the inbound side is done once the run `stopped`: at once on
    /// a joined host; on the main one once every host still there (not
    /// `lost`) sent its logs.
    pub(super) fn finished(
        &mut self,
        stopped: bool,
        plan: &VehiclePlacement,
        lost: &BTreeSet<String>,
    ) -> bool {
        if !stopped {
            return false;
        }
        if !plan.is_main() {
            return true;
        }
        let since = *self.stopped.get_or_insert_with(Instant::now);
        let waiting = plan
            .peers()
            .into_iter()
            .any(|h| !self.done.contains(&h) && !lost.contains(&h));
        !waiting || since.elapsed() > LOGS_WAIT
    }
}

/// A joined host, at the end: once its agents are gone, sends their logs
/// and its own to the main host.
pub(super) fn send_logs(cfg: &Config, plan: &VehiclePlacement, dir: &Path, streams: &Streams) {
    let names: Vec<String> = plan.local().into_iter().map(node_name::agent).collect();
    let until = Instant::now() + Duration::from_millis(1500);
    while Instant::now() < until {
        let nodes = runtime::ipc::node_liveness(cfg, runtime::ipc::Cleanup::Leave);
        if names.iter().all(|n| !runtime::ipc::is_alive(&nodes, n)) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("logs"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    for f in files {
        let (Some(name), Ok(mut text)) = (f.file_name(), std::fs::read(&f)) else {
            continue;
        };
        text.truncate(wire::MAX_LOG_BYTES);
        let name = name.to_string_lossy().into_owned();
        streams.send(MAIN_HOST, &Packet::Log { name, text });
    }
    streams.send(
        MAIN_HOST,
        &Packet::Log {
            name: String::new(),
            text: Vec::new(),
        },
    );
}
