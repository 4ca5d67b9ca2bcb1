//! The world process: physics and sensors only — it never decides.
//!
//! * [`dynamics`]: vehicle motion models behind one trait;
//! * [`environment`]: downwash between vehicles, wind, sensor noise (seeded);
//! * [`scene`]: obstacles (parry3d) and contacts;
//! * [`lidar`]: the two planar scanners of every sensing vehicle;
//! * `section`: the scene cut at a scanner's height, where beams are 2-D rays;
//! * [`sim`]: every vehicle's state, pure;
//! * [`failsafe`]: the flight controller's hold on a stale command (real time);
//! * [`ports`]: what the stepper sends and receives (a trait), over iceoryx2;
//! * the time the stepper reads is passed in ([`runtime::clock`]);
//! * [`stepper`]: the lock-step and real-time clocks.

pub mod dynamics;
pub mod environment;
pub mod failsafe;
pub mod lidar;
pub mod ports;
pub mod scene;
pub(crate) mod section;
pub mod sim;
pub mod stepper;

/// What the world checks in a scenario before any process starts (the
/// orchestrator calls it, `Scenario::load_with`): every vehicle's dynamics
/// parameters, the field and its place named. Checked whatever `dynamics`
/// says, so a typo in a table the run does not use yet is found too.
pub fn validate(s: &model::scenario::Scenario) -> Result<(), model::scenario::Finding> {
    dynamics::all_params(s).map(|_| ())
}
