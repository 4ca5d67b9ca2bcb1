//! What the agent's own transmitter actually sends under the scenario's
//! scheduled channel faults ([`channel`]). What it knows of each neighbour
//! from their beacons is [`model::neighbours`].

pub mod channel;
