//! One quadrotor's companion computer: a thin shell that flies the method
//! [`model::registry`] builds from the scenario. It decides only from its own
//! sensor topics and its neighbours' beacons.
//!
//! * [`protocol`]: the [`protocol::Pilot`] flying a method step by step, in
//!   lock-step or real time;
//! * [`link`]: the one messaging seam, trait [`link::Link`] whose waits
//!   return the most urgent [`runtime::ipc::Wake`]; [`link::iox`] over iceoryx2, `link::fake`
//!   in memory for tests;
//! * the time the protocol reads is passed in ([`runtime::clock`]: wall or fake);
//! * [`radio`]: what the agent's own transmitter sends under the scenario's
//!   scheduled channel faults;
//! * [`profile`]: latency histograms, the agent's CPU;
//! * [`python`]: a method written in Python, flown in one Python child of
//!   the agent ([`python::PythonMethod`]), which the agent builds itself
//!   ([`python::build`]; the others come from [`model::registry`]).
//!
//! The methods, their laws and the scenario they read are the pure
//! [`model`] crate's.

pub mod link;
/// Latency histograms of the agent's hops (`up --profile`); its CPU.
pub mod profile;
pub mod protocol;
pub mod python;
pub mod radio;
