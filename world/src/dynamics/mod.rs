//! Vehicle dynamics behind one trait, so the world can fly the thesis's
//! kinematic points or rigid bodies without the rest of it changing.

mod kinematic;

pub use kinematic::Kinematic;

use nalgebra::{UnitQuaternion, Vector3};

/// One vehicle's motion model. It receives a velocity setpoint, as a flight
/// controller in offboard velocity mode does, plus any external force.
pub trait Dynamics: Send {
    /// Advances by `dt` seconds flying `setpoint` (world frame, m/s) under
    /// `external_force` (world frame, N).
    fn step(&mut self, setpoint: &Vector3<f64>, external_force: &Vector3<f64>, dt: f64);
    fn position(&self) -> Vector3<f64>;
    fn velocity(&self) -> Vector3<f64>;
    fn attitude(&self) -> UnitQuaternion<f64>;
    fn body_rates(&self) -> Vector3<f64>;
    /// Rotor speeds, rad/s; zeros for models without rotors.
    fn motor_speeds(&self) -> [f64; 4];
}
