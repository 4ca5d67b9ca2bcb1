//! The LOS leader-follower method (thesis ch. 3-4): its laws and its
//! per-step decisions.
//!
//! * [`law`]: the LOS guidance law, eq. 3.3-3.14;
//! * [`avoidance`]: priority avoidance, eq. 3.15-3.16;
//! * `attribute`: attribute numbers and their re-assignment;
//! * [`formation`]: named formations and their slots;
//! * `relay`: the leader's state passed on hop by hop;
//! * [`method`]: the method's per-step decisions ([`method::LeaderFollower`]).

pub(crate) mod attribute;
pub mod avoidance;
pub mod formation;
pub mod law;
pub mod method;
pub(crate) mod relay;
