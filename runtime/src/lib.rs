//! The runtime every swarmpass process stands on: iceoryx2 plumbing
//! ([`ipc`], whose [`ipc::Wake`] is also what both seams' waits report),
//! the lock-step countdowns ([`step_board`]), the one rule for waking an
//! owner on an arrival ([`ringing`]), the clock a process's loop reads,
//! passed in ([`clock`]: the wall clock, or a fake for unit tests),
//! signal handling ([`signal`]), the runner of Python methods
//! ([`python`]), and a counting allocator for the tests that hold a
//! per-step path to no allocation ([`allocations`]).

pub mod allocations;
pub mod clock;
pub mod ipc;
pub mod python;
pub mod ringing;
pub mod signal;
pub mod step_board;
