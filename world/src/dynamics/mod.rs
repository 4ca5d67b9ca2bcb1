//! Vehicle dynamics behind one trait, so the world can fly the thesis's
//! kinematic points or rigid bodies without the rest of it changing.

mod kinematic;
pub mod quadrotor;

pub use kinematic::Kinematic;
pub use quadrotor::{DownwashParams, ParamError, Quadrotor, QuadrotorParams, downwash_force};

use nalgebra::{UnitQuaternion, Vector3};

/// What the surroundings do to a vehicle over one step (world frame).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct External {
    /// Force at the centre of mass, N (e.g. another vehicle's downwash).
    pub force: Vector3<f64>,
    /// Velocity of the air, m/s; drag acts on the velocity relative to it.
    pub wind: Vector3<f64>,
}

impl External {
    /// A force in still air.
    pub fn force(force: Vector3<f64>) -> Self {
        Self {
            force,
            wind: Vector3::zeros(),
        }
    }
}

/// One vehicle's motion model. It receives a velocity setpoint, as a flight
/// controller in offboard velocity mode does, plus what its surroundings do
/// to it.
pub trait Dynamics: Send {
    /// Advances by `dt` seconds flying `setpoint` (world frame, m/s) under
    /// `external` (held for the whole step).
    fn step(&mut self, setpoint: &Vector3<f64>, external: &External, dt: f64);
    fn position(&self) -> Vector3<f64>;
    fn velocity(&self) -> Vector3<f64>;
    fn attitude(&self) -> UnitQuaternion<f64>;
    fn body_rates(&self) -> Vector3<f64>;
    /// Rotor speeds, rad/s; zeros for models without rotors.
    fn motor_speeds(&self) -> [f64; 4];
    /// Collective rotor thrust, N; zero for models without rotors (and so
    /// without a wake).
    fn thrust(&self) -> f64;
}

impl Dynamics for Quadrotor {
    fn step(&mut self, setpoint: &Vector3<f64>, external: &External, dt: f64) {
        Quadrotor::step(self, setpoint, external, dt);
    }
    fn position(&self) -> Vector3<f64> {
        Quadrotor::position(self)
    }
    fn velocity(&self) -> Vector3<f64> {
        Quadrotor::velocity(self)
    }
    fn attitude(&self) -> UnitQuaternion<f64> {
        Quadrotor::attitude(self)
    }
    fn body_rates(&self) -> Vector3<f64> {
        Quadrotor::body_rates(self)
    }
    fn motor_speeds(&self) -> [f64; 4] {
        Quadrotor::motor_speeds(self)
    }
    fn thrust(&self) -> f64 {
        self.total_thrust()
    }
}

/// The rigid-body parameters a scenario asks for (`[quadrotor]`, every field
/// optional; defaults: AscTec Hummingbird), checked before any process
/// starts. The error names the field.
pub fn quadrotor_params(table: Option<&toml::Table>) -> Result<QuadrotorParams, String> {
    let params: QuadrotorParams = match table {
        None => QuadrotorParams::default(),
        Some(t) => t
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| format!("`quadrotor`: {}", e.message()))?,
    };
    params
        .validate()
        .map_err(|e| format!("`quadrotor.{}`: {e}", e.field()))?;
    Ok(params)
}
