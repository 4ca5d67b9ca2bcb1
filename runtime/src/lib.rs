//! The runtime every swarmpass process stands on: iceoryx2 plumbing
//! ([`ipc`], whose [`ipc::Wake`] is also what both seams' waits report),
//! the lock-step countdowns ([`step_board`]), the one rule for waking an
//! owner on an arrival ([`ringing`]), the clock a process's loop reads,
//! passed in ([`clock`]: the wall clock, or a fake for unit tests),
//! signal handling ([`signal`]), and the runner of Python methods
//! ([`python`]).

pub mod clock;
pub mod ipc;
pub mod python;
pub mod ringing;
pub mod signal;
pub mod step_board;
