//! Real time: the world keeps the clock. When the machine cannot run every
//! process in time, the world's ticks must stay on schedule and the agents
//! be the ones that are late (their vehicles then hold on the offboard-loss
//! failsafe, `world::failsafe`), never the other way round: a late world
//! makes every vehicle fly its last command for longer than `dt`.
//!
//! So the world (and the orchestrator, whose recorder the world feeds) get
//! precedence over the agents, in the first way the machine allows:
//! 1. `SCHED_FIFO` at the lowest real-time priority for the world: it runs
//!    whenever it is runnable (it sleeps between ticks, so it takes no more
//!    than it needs); the orchestrator at nice −10;
//! 2. else nice −15 for the world and −10 for the orchestrator (needs
//!    `CAP_SYS_NICE`);
//! 3. else (an unprivileged user) every agent at nice +5, which any user
//!    may do, so the world weighs about three agents.
//!
//! The run's log says which (`up` prints it too).

use std::fmt;

/// How much precedence the world got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Precedence {
    /// The world runs `SCHED_FIFO` (priority 1).
    RealTimeClass,
    /// The world runs at nice −15.
    Niced,
    /// Nothing could be raised: the agents run at nice +5.
    AgentsLowered,
}

impl fmt::Display for Precedence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::RealTimeClass => "world SCHED_FIFO (priority 1), orchestrator nice -10",
            Self::Niced => "world nice -15, orchestrator nice -10 (SCHED_FIFO refused)",
            Self::AgentsLowered => {
                "agents nice +5 (raising the world needs CAP_SYS_NICE: it runs at nice 0)"
            }
        })
    }
}

/// The nice value the agents get when the world could not be raised.
pub(crate) const AGENT_NICE: i32 = 5;

/// Gives process `world` precedence over the agents about to be spawned;
/// says how.
pub(crate) fn raise_world(world: u32) -> Precedence {
    if fifo(world) {
        Precedence::RealTimeClass
    } else if nice(world, -15) {
        Precedence::Niced
    } else {
        Precedence::AgentsLowered
    }
}

/// Raises this process (the recorder drains the world's telemetry: it must
/// not starve either), once every agent is spawned: children inherit a
/// nice value.
pub(crate) fn raise_orchestrator(precedence: Precedence) {
    if precedence != Precedence::AgentsLowered && !nice(std::process::id(), -10) {
        tracing::warn!("the orchestrator could not raise its own priority");
    }
}

/// Lowers agent `pid` where the world could not be raised.
pub(crate) fn lower_agent(precedence: Precedence, pid: u32) {
    if precedence == Precedence::AgentsLowered && !nice(pid, AGENT_NICE) {
        tracing::warn!(pid, "could not lower an agent's priority");
    }
}

/// Puts `pid` in `SCHED_FIFO` at priority 1.
fn fifo(pid: u32) -> bool {
    let param = libc::sched_param { sched_priority: 1 };
    // SAFETY: sched_setscheduler reads the struct it is given.
    unsafe { libc::sched_setscheduler(pid as libc::pid_t, libc::SCHED_FIFO, &param) == 0 }
}

/// Sets `pid`'s nice value.
fn nice(pid: u32, value: i32) -> bool {
    // SAFETY: setpriority takes plain integers.
    unsafe { libc::setpriority(libc::PRIO_PROCESS, pid as libc::id_t, value) == 0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pid`'s nice value, if it can be read.
    fn nice_of(pid: u32) -> Option<i32> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        // Field 19 (nice), counted after the command name's closing parenthesis.
        stat.rsplit_once(')')?
            .1
            .split_whitespace()
            .nth(16)?
            .parse()
            .ok()
    }

    #[test]
    fn a_lowered_agent_runs_at_the_agents_nice_value() {
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        lower_agent(Precedence::AgentsLowered, child.id());
        assert_eq!(nice_of(child.id()), Some(AGENT_NICE));
        // Raised worlds leave the agents alone.
        let mut other = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        lower_agent(Precedence::Niced, other.id());
        assert_eq!(nice_of(other.id()), nice_of(std::process::id()));
        for c in [&mut child, &mut other] {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
