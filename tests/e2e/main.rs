//! The end-to-end tests: real processes flying the bundled scenarios and
//! small fixtures (`tests/fixtures/`). One test binary, so the test run
//! builds and links once; `harness` starts the processes that cargo built
//! for it (the `e2e-*` binaries of this package) and reads the run back
//! with the orchestrator's own readers.

// Timing processes is this crate's job; it decides nothing (clippy.toml).
#![allow(clippy::disallowed_methods)]

mod foxglove_view;
mod harness;
mod machine;

// The longest test, named to sort first: libtest starts tests in name
// order, and started last the soak ran alone at the end of the suite.
#[path = "soak.rs"]
mod a_soak;

mod air;
mod bad_input;
mod containment;
mod containment_auto;
mod containment_loss;
mod faults;
mod flight_record;
mod leader_loss;
mod live;
mod los_chokepoint;
mod los_follow;
mod multi_host;
mod nothing_lost;
mod overload;
mod profile;
mod python;
mod quadrotor;
mod scale;
mod stale;
mod stranger;
