//! What every swarmpass process shares: message types ([`msg`]), the scenario
//! file ([`scenario`]), topic names ([`topic`]), iceoryx2 plumbing ([`ipc`]),
//! the clock ([`clock`]), signal handling ([`signal`]), a run's prefix
//! ([`run`]) and the lock-step countdowns ([`step_board`]).

pub mod allocations;
pub mod clock;
/// The `[containment]` table and its checks (thesis ch. 5-6).
pub mod containment_spec;
pub mod digest;
pub mod exit;
/// Scheduled faults: kill, stall, beacon loss.
pub mod fault;
pub mod hull;
pub mod ipc;
pub mod msg;
pub mod outcome;
pub mod ringing;
pub mod run;
pub mod scenario;
pub mod signal;
pub mod step_board;
pub mod topic;
pub mod wire;
