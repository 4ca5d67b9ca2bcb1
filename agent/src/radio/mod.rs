//! The radio between neighbours: what an agent knows of each neighbour from
//! its beacons ([`neighbours`]), and what its own transmitter actually sends
//! under the scenario's scheduled channel faults ([`channel`]).

pub mod channel;
pub mod neighbours;
