//! The rigid body: its state, the Newton-Euler equations with rotor lag,
//! drag and gravity, and the RK4 step that integrates them.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3, Vector4};

use super::{GRAVITY, Mixer, QuadrotorParams};
use crate::dynamics::External;

/// Integrated state of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyState {
    /// World position, m.
    pub position: Vector3<f64>,
    /// World velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Body→world attitude. Kept as a plain quaternion so that RK4 stages are
    /// not projected (that would spoil the method's order); it is normalised
    /// after every full substep.
    pub attitude: Quaternion<f64>,
    /// Body angular velocity in the body frame, rad/s.
    pub body_rates: Vector3<f64>,
    /// Rotor speeds, rad/s.
    pub motor_speeds: Vector4<f64>,
}

/// Time derivative of [`RigidBodyState`], field by field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDerivative {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub attitude: Quaternion<f64>,
    pub body_rates: Vector3<f64>,
    pub motor_speeds: Vector4<f64>,
}

impl RigidBodyState {
    /// Level, at rest, rotors spinning at `motor_speed`.
    pub fn at_rest(position: Vector3<f64>, motor_speed: f64) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: Quaternion::identity(),
            body_rates: Vector3::zeros(),
            motor_speeds: Vector4::repeat(motor_speed),
        }
    }

    /// Attitude as a unit quaternion (normalises a copy).
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(self.attitude)
    }

    /// `self + h * d`.
    pub fn add_scaled(&self, d: &StateDerivative, h: f64) -> Self {
        Self {
            position: self.position + d.position * h,
            velocity: self.velocity + d.velocity * h,
            attitude: self.attitude + d.attitude * h,
            body_rates: self.body_rates + d.body_rates * h,
            motor_speeds: self.motor_speeds + d.motor_speeds * h,
        }
    }
}

/// One classic fourth-order Runge-Kutta step of length `h`.
pub fn rk4_step(
    state: &RigidBodyState,
    h: f64,
    f: impl Fn(&RigidBodyState) -> StateDerivative,
) -> RigidBodyState {
    let k1 = f(state);
    let k2 = f(&state.add_scaled(&k1, h / 2.0));
    let k3 = f(&state.add_scaled(&k2, h / 2.0));
    let k4 = f(&state.add_scaled(&k3, h));
    state
        .add_scaled(&k1, h / 6.0)
        .add_scaled(&k2, h / 3.0)
        .add_scaled(&k3, h / 3.0)
        .add_scaled(&k4, h / 6.0)
}

/// Newton-Euler equations for a given body wrench; rotor speeds are left
/// unchanged (their derivative is zero), which lets tests drive the rigid
/// body directly.
///
/// `thrust` (N) acts along body z, `torque` (N·m) is in the body frame;
/// `external.force` (N) is in the world frame, and drag acts on the velocity
/// relative to the air, `v - external.wind`.
pub fn rigid_body_derivative(
    state: &RigidBodyState,
    thrust: f64,
    torque: &Vector3<f64>,
    external: &External,
    params: &QuadrotorParams,
) -> StateDerivative {
    let rotation = state.rotation();
    let air_velocity = rotation.inverse_transform_vector(&(state.velocity - external.wind));
    let drag_body = -params.drag_coefficients.component_mul(&air_velocity);
    let body_force = Vector3::new(0.0, 0.0, thrust) + drag_body;
    let acceleration =
        (rotation * body_force + external.force) / params.mass - Vector3::new(0.0, 0.0, GRAVITY);

    let w = state.body_rates;
    let inertia = Matrix3::from_diagonal(&params.inertia);
    let angular_momentum = inertia * w;
    let angular_acceleration = (torque - w.cross(&angular_momentum)).component_div(&params.inertia);

    StateDerivative {
        position: state.velocity,
        velocity: acceleration,
        // q̇ = ½ q ⊗ (0, ω) for body-frame ω.
        attitude: state.attitude * Quaternion::from_imag(w) * 0.5,
        body_rates: angular_acceleration,
        motor_speeds: Vector4::zeros(),
    }
}

/// First-order rotor speed response towards the (already clamped) commands.
pub fn motor_speed_derivative(
    speeds: &Vector4<f64>,
    commands: &Vector4<f64>,
    time_constant: f64,
) -> Vector4<f64> {
    (commands - speeds) / time_constant
}

/// Full vehicle derivative: rotor thrusts from the current rotor speeds,
/// through the mixer to a body wrench, into the rigid body; plus motor lag.
pub fn vehicle_derivative(
    state: &RigidBodyState,
    motor_commands: &Vector4<f64>,
    external: &External,
    params: &QuadrotorParams,
    mixer: &Mixer,
) -> StateDerivative {
    let rotor_thrusts = state
        .motor_speeds
        .map(|w| params.thrust_coefficient * w * w);
    let (thrust, torque) = mixer.wrench(&rotor_thrusts);
    let mut derivative = rigid_body_derivative(state, thrust, &torque, external, params);
    derivative.motor_speeds = motor_speed_derivative(
        &state.motor_speeds,
        motor_commands,
        params.motor_time_constant,
    );
    derivative
}
