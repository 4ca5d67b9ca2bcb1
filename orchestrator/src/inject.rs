//! Scheduled process faults (`[[faults]]` of kind `kill` and `stall`),
//! injected when the recorder receives the step's telemetry. In lock-step
//! the world waits for the recorder at those steps, so the fault lands
//! between the same two steps in every run.

use std::time::Duration;

use model::fault::{FaultKind, FaultSpec};

use crate::launch::Proc;
use crate::summary::{EventKind, RunEvent};

pub(crate) struct Injector {
    pending: Vec<FaultSpec>,
}

impl Injector {
    pub(crate) fn new(faults: impl IntoIterator<Item = FaultSpec>) -> Self {
        Self {
            pending: faults
                .into_iter()
                .filter(FaultSpec::is_process_fault)
                .collect(),
        }
    }

    /// Injects the faults due at `step` into `agents` (found by name:
    /// `agent-<id>`). A vehicle flying on another host has none here: its
    /// host injects the fault at the same step, and here it is recorded.
    pub(crate) fn at(&mut self, step: u64, agents: &mut [Proc], events: &mut Vec<RunEvent>) {
        let (due, later): (Vec<FaultSpec>, Vec<FaultSpec>) =
            self.pending.iter().partition(|f| f.at_step <= step);
        self.pending = later;
        for f in due {
            let Some(kind) = f.kind() else {
                continue;
            };
            let name = shared::topic::node_name::agent(f.agent);
            let label = match agents.iter_mut().find(|p| p.name == name) {
                Some(p) => inject(p, kind),
                None => label(kind),
            };
            tracing::info!(agent = f.agent, step, fault = label, "fault injected");
            events.push(RunEvent {
                step,
                kind: EventKind::Fault {
                    agent: f.agent,
                    fault: label,
                },
            });
        }
    }
}

/// How a process fault is named in the events.
fn label(kind: FaultKind) -> String {
    match kind {
        FaultKind::Kill => "kill".into(),
        FaultKind::Stall { ms } => format!("stall {ms} ms"),
        FaultKind::DropBeacons { percent } => format!("drop-beacons {percent} %"),
        FaultKind::CorruptBeacons { percent } => format!("corrupt-beacons {percent} %"),
    }
}

/// Kills or stalls `p`; the fault's label.
fn inject(p: &mut Proc, kind: FaultKind) -> String {
    let pid = p.pid() as i32;
    match kind {
        FaultKind::Kill => {
            let _ = p.child.kill();
            p.exit = p.child.wait().ok();
        }
        FaultKind::Stall { ms } => {
            // SAFETY: signals to our own child's pid.
            unsafe { libc::kill(pid, libc::SIGSTOP) };
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(ms));
                // SAFETY: a signal to the same child's pid.
                unsafe { libc::kill(pid, libc::SIGCONT) };
            });
        }
        // Channel faults are the agent's own radio's (`Injector::new`
        // keeps none).
        FaultKind::DropBeacons { .. } | FaultKind::CorruptBeacons { .. } => {}
    }
    label(kind)
}
