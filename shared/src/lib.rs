//! The contracts between swarmpass processes: what crosses a process
//! boundary and how it is named. Nothing here does I/O or decides.
//!
//! * [`msg`]: every message a process sends on iceoryx2, `#[repr(C)]`;
//! * [`topic`]: the topic and node names of a run;
//! * [`wire`]: the versioned format between hosts (serde in postcard's
//!   format behind a fixed header);
//! * [`clock`]: the stamp clock and the run's [`clock::ClockMode`];
//! * [`outcome`]: how a run ended, as `summary.json` says it;
//! * [`exit`]: the processes' exit codes;
//! * [`run`]: a run's name prefix and build id; [`digest`]: the hashes
//!   both build on.

pub mod clock;
pub mod digest;
pub mod exit;
pub mod msg;
pub mod outcome;
pub mod run;
pub mod topic;
pub mod wire;
