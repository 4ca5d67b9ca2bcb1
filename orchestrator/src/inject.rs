//! Scheduled process faults (`[[faults]]` of kind `kill` and `stall`),
//! injected when the recorder receives the step's telemetry. In lock-step
//! the world waits for the recorder at those steps, so the fault lands
//! between the same two steps in every run.

use std::time::Duration;

use shared::fault::{FaultKind, FaultSpec};

use crate::launch::Proc;
use crate::summary::{EventKind, RunEvent};

pub struct Injector {
    pending: Vec<FaultSpec>,
}

impl Injector {
    pub fn new(faults: impl IntoIterator<Item = FaultSpec>) -> Self {
        Self {
            pending: faults
                .into_iter()
                .filter(FaultSpec::is_process_fault)
                .collect(),
        }
    }

    /// Injects the faults due at `step` into `agents` (found by name:
    /// `agent-<id>`; a vehicle flying on another host has none here).
    pub fn at(&mut self, step: u64, agents: &mut [Proc], events: &mut Vec<RunEvent>) {
        let (due, later): (Vec<FaultSpec>, Vec<FaultSpec>) =
            self.pending.iter().partition(|f| f.at_step <= step);
        self.pending = later;
        for f in due {
            let name = shared::topic::node_name::agent(f.agent);
            let Some(p) = agents.iter_mut().find(|p| p.name == name) else {
                continue;
            };
            let pid = p.pid() as i32;
            let label = match f.kind() {
                Some(FaultKind::Kill) => {
                    let _ = p.child.kill();
                    p.exit = p.child.wait().ok();
                    "kill".to_string()
                }
                Some(FaultKind::Stall { ms }) => {
                    // SAFETY: signals to our own child's pid.
                    unsafe { libc::kill(pid, libc::SIGSTOP) };
                    std::thread::spawn(move || {
                        std::thread::sleep(Duration::from_millis(ms));
                        // SAFETY: a signal to the same child's pid.
                        unsafe { libc::kill(pid, libc::SIGCONT) };
                    });
                    format!("stall {ms} ms")
                }
                _ => continue,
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
