//! 6-DoF rigid-body quadrotor with its own velocity-tracking autopilot.
//!
//! A [`Quadrotor`] stands for the real vehicle *and* its onboard flight
//! controller: swarm agents only send world-frame velocity setpoints (like
//! PX4 offboard velocity mode) and the vehicle integrates itself.
//!
//! # Conventions
//! * World frame: z up, gravity `-GRAVITY * z`.
//! * Body frame: x forward, y left, z up along the rotor thrust (FLU).
//! * Attitude: unit quaternion rotating body vectors into the world frame.
//! * Body rates: angular velocity of the body, expressed in the body frame.
//! * Rotors (X layout, RotorPy numbering), at `arm_length` from the centre of
//!   mass on the diagonals: 1 front-left (+x,+y), 2 front-right (+x,-y),
//!   3 rear-right (-x,-y), 4 rear-left (-x,+y). Rotors 1 and 3 spin clockwise
//!   seen from above, so their drag reaction yaws the body by `+k_m ω²`;
//!   rotors 2 and 4 give `-k_m ω²` (RotorPy `rotor_directions = [1,-1,1,-1]`).
//!
//! # Model
//! Each rotor gives thrust `k_f ω²` along body z; rotor speeds follow their
//! commands with a first-order lag and stay within the speed limits. Drag is
//! linear in the body frame on the velocity relative to the air:
//! `F_body = -c_d ⊙ (Rᵀ (v - w))` for the wind `w`. The external force passed
//! to [`Quadrotor::step`] acts at the centre of mass in the world frame. The full state, rotor speeds included, is integrated with classic
//! RK4 at `physics_rate_hz`; the flight controller runs once per RK4 substep
//! and its motor commands are held constant during that substep.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Matrix4, Quaternion, Rotation3, UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use shared::scenario::EnvironmentSpec;

use super::External;

/// Gravitational acceleration, m/s² (the value RotorPy uses).
pub const GRAVITY: f64 = 9.81;

/// Sign of each rotor's drag torque about body z (see module docs).
const YAW_SIGNS: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

// ---------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------

/// Physical and autopilot parameters of one quadrotor.
///
/// Defaults describe an AscTec Hummingbird-class vehicle (~0.5 kg, able to
/// carry a small LiDAR) as published in RotorPy's
/// `rotorpy/vehicles/hummingbird_params.py` (Folk et al., RotorPy, 2023),
/// except where a field says otherwise.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadrotorParams {
    /// Total mass, kg. RotorPy: 0.500.
    pub mass: f64,
    /// Principal moments of inertia (Ixx, Iyy, Izz) about the body axes,
    /// kg·m². RotorPy: 3.65e-3, 3.68e-3, 7.03e-3 (its products of inertia are
    /// zero, so they are not modelled).
    pub inertia: Vector3<f64>,
    /// Distance from the centre of mass to each rotor hub, m. RotorPy: 0.17.
    pub arm_length: f64,
    /// Rotor radius, m; used only for the rotor disc area in
    /// [`downwash_force`]. RotorPy: 0.10.
    pub rotor_radius: f64,
    /// Thrust coefficient k_f: rotor thrust = k_f ω², N/(rad/s)².
    /// RotorPy `k_eta`: 5.57e-6.
    pub thrust_coefficient: f64,
    /// Yaw-moment coefficient k_m: rotor drag torque = k_m ω², N·m/(rad/s)².
    /// RotorPy: 1.36e-7.
    pub torque_coefficient: f64,
    /// First-order time constant of the rotor speed response, s. RotorPy uses
    /// 0.005; 0.02 is chosen here as the more typical value for brushless
    /// motors with ~0.2 m propellers, and keeps the autopilot tuning honest.
    pub motor_time_constant: f64,
    /// Lowest rotor speed, rad/s. RotorPy: 0.
    pub rotor_speed_min: f64,
    /// Highest rotor speed, rad/s. RotorPy: 1500 (thrust-to-weight ≈ 10).
    pub rotor_speed_max: f64,
    /// Linear drag coefficients along body x, y, z, N/(m/s):
    /// `F_body = -c_d ⊙ v_body`. RotorPy's dominant low-speed drag is its
    /// rotor ("H-force") drag, `k_d ω` per rotor in x/y and `k_z ω` in z with
    /// k_d = 1.19e-4 and k_z = 2.32e-4 kg/rad; summed over four rotors at the
    /// hover speed (≈ 469 rad/s) that is 0.223 and 0.435 N/(m/s), the values
    /// used here. Approximate: RotorPy's parasitic drag (c_D = 0.5e-2, 0.5e-2,
    /// 1e-2 N/(m/s)², quadratic) and the speed dependence of rotor drag are
    /// folded into this constant.
    pub drag_coefficients: Vector3<f64>,
    /// RK4 integration rate, Hz. The autopilot runs at the same rate.
    pub physics_rate_hz: f64,
    /// Onboard velocity / attitude / rate controller.
    pub controller: ControllerParams,
}

impl Default for QuadrotorParams {
    fn default() -> Self {
        Self {
            mass: 0.500,
            inertia: Vector3::new(3.65e-3, 3.68e-3, 7.03e-3),
            arm_length: 0.17,
            rotor_radius: 0.10,
            thrust_coefficient: 5.57e-6,
            torque_coefficient: 1.36e-7,
            motor_time_constant: 0.02,
            rotor_speed_min: 0.0,
            rotor_speed_max: 1500.0,
            drag_coefficients: Vector3::new(0.223, 0.223, 0.435),
            physics_rate_hz: 1000.0,
            controller: ControllerParams::default(),
        }
    }
}

/// Gains and limits of the onboard flight controller (see [`FlightController`]).
///
/// Gains were tuned in this simulator for the default vehicle; limits follow
/// PX4 multicopter defaults where one is named.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Horizontal velocity P gain, (m/s²)/(m/s) = 1/s.
    pub velocity_p_gain_xy: f64,
    /// Vertical velocity P gain, 1/s.
    pub velocity_p_gain_z: f64,
    /// Horizontal velocity I gain, (m/s²)/m = 1/s².
    pub velocity_i_gain_xy: f64,
    /// Vertical velocity I gain, 1/s².
    pub velocity_i_gain_z: f64,
    /// Anti-windup bound on each axis' integral term, m/s².
    pub velocity_integral_limit: f64,
    /// Largest commanded horizontal acceleration, m/s².
    pub max_acceleration_xy: f64,
    /// Largest commanded upward acceleration, m/s².
    pub max_acceleration_up: f64,
    /// Largest commanded downward acceleration, m/s²; below `GRAVITY` so that
    /// the commanded thrust always points up.
    pub max_acceleration_down: f64,
    /// Largest commanded tilt of the thrust axis from vertical, degrees.
    pub max_tilt_deg: f64,
    /// Roll/pitch attitude P gain, (rad/s)/rad = 1/s (PX4 MC_ROLL_P: 6.5).
    pub attitude_gain_roll_pitch: f64,
    /// Yaw attitude P gain, 1/s (PX4 MC_YAW_P: 2.8).
    pub attitude_gain_yaw: f64,
    /// Largest roll/pitch rate setpoint, deg/s (PX4 MC_ROLLRATE_MAX: 220).
    pub max_rate_roll_pitch_deg: f64,
    /// Largest yaw rate setpoint, deg/s (PX4 MC_YAWRATE_MAX: 200).
    pub max_rate_yaw_deg: f64,
    /// Body-rate P gain per axis (x, y, z), (rad/s²)/(rad/s) = 1/s. With the
    /// 0.02 s motor lag, 25 gives a rate-loop damping ratio of about 0.7.
    pub rate_p_gain: Vector3<f64>,
    /// Body-rate I gain per axis, (rad/s²)/rad = 1/s². The default vehicle
    /// has no torque disturbance to reject, so I and D are kept small; the
    /// step response barely depends on them.
    pub rate_i_gain: Vector3<f64>,
    /// Body-rate D gain per axis (on the measured rate), dimensionless.
    pub rate_d_gain: Vector3<f64>,
    /// Anti-windup bound on each axis' rate integral term, rad/s².
    pub rate_integral_limit: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            velocity_p_gain_xy: 3.5,
            velocity_p_gain_z: 5.0,
            velocity_i_gain_xy: 1.5,
            velocity_i_gain_z: 4.0,
            velocity_integral_limit: 3.0,
            max_acceleration_xy: 8.0,
            max_acceleration_up: 4.0,
            max_acceleration_down: 4.0,
            max_tilt_deg: 35.0,
            attitude_gain_roll_pitch: 8.0,
            attitude_gain_yaw: 2.8,
            max_rate_roll_pitch_deg: 220.0,
            max_rate_yaw_deg: 200.0,
            rate_p_gain: Vector3::new(25.0, 25.0, 25.0),
            rate_i_gain: Vector3::new(5.0, 5.0, 5.0),
            rate_d_gain: Vector3::new(0.02, 0.02, 0.0),
            rate_integral_limit: 20.0,
        }
    }
}

/// Parameters of the simple rotor-wake model in [`downwash_force`]. The
/// wake is a property of the air between vehicles, so a scenario sets it in
/// `[environment]` (`shared::scenario::EnvironmentSpec`, which also holds
/// the defaults and checks the values); the rotor geometry comes from
/// [`QuadrotorParams`].
#[derive(Debug, Clone, PartialEq)]
pub struct DownwashParams {
    /// Half-angle at which the wake widens below the upper vehicle, degrees.
    /// Chosen value; free round jets spread at roughly 10-20°.
    pub cone_half_angle_deg: f64,
    /// Vertical distance beyond which the wake is ignored, m. Chosen value.
    pub max_range: f64,
    /// Fraction of the intercepted wake momentum flux that pushes the lower
    /// vehicle down, dimensionless. 1.0 (full stagnation) is an uncalibrated
    /// upper-end choice.
    pub coefficient: f64,
}

impl From<&EnvironmentSpec> for DownwashParams {
    fn from(e: &EnvironmentSpec) -> Self {
        Self {
            cone_half_angle_deg: e.downwash_cone_half_angle_deg,
            max_range: e.downwash_max_range_m,
            coefficient: e.downwash_coefficient,
        }
    }
}

impl Default for DownwashParams {
    fn default() -> Self {
        Self::from(&EnvironmentSpec::default())
    }
}

/// A parameter that [`QuadrotorParams::validate`] rejected; `field` is the
/// dotted path of the offending field, e.g. `"controller.max_tilt_deg"`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("`{field}` must be finite, got {value}")]
    NotFinite { field: &'static str, value: f64 },
    #[error("`{field}` must be positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("`{field}` must not be negative, got {value}")]
    Negative { field: &'static str, value: f64 },
    #[error("`{field}` must lie in ({min}, {max}), got {value}")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("`{field}` = {value} rad/s cannot hold hover, which needs {hover} rad/s")]
    CannotHover {
        field: &'static str,
        value: f64,
        hover: f64,
    },
}

impl ParamError {
    /// Dotted path of the offending field.
    pub fn field(&self) -> &'static str {
        match self {
            Self::NotFinite { field, .. }
            | Self::NotPositive { field, .. }
            | Self::Negative { field, .. }
            | Self::OutOfRange { field, .. }
            | Self::CannotHover { field, .. } => field,
        }
    }
}

fn finite(field: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::NotFinite { field, value })
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), ParamError> {
    if finite(field, value)? > 0.0 {
        Ok(())
    } else {
        Err(ParamError::NotPositive { field, value })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), ParamError> {
    if finite(field, value)? >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::Negative { field, value })
    }
}

/// Open interval check.
fn within(field: &'static str, value: f64, min: f64, max: f64) -> Result<(), ParamError> {
    if finite(field, value)? > min && value < max {
        Ok(())
    } else {
        Err(ParamError::OutOfRange {
            field,
            value,
            min,
            max,
        })
    }
}

impl QuadrotorParams {
    /// Rotor speed at which four rotors carry the weight, `sqrt(m g / (4 k_f))`, rad/s.
    pub fn hover_rotor_speed(&self) -> f64 {
        (self.mass * GRAVITY / (4.0 * self.thrust_coefficient)).sqrt()
    }

    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("mass", self.mass)?;
        positive("inertia.x", self.inertia.x)?;
        positive("inertia.y", self.inertia.y)?;
        positive("inertia.z", self.inertia.z)?;
        positive("arm_length", self.arm_length)?;
        positive("rotor_radius", self.rotor_radius)?;
        positive("thrust_coefficient", self.thrust_coefficient)?;
        positive("torque_coefficient", self.torque_coefficient)?;
        positive("motor_time_constant", self.motor_time_constant)?;
        non_negative("rotor_speed_min", self.rotor_speed_min)?;
        finite("rotor_speed_max", self.rotor_speed_max)?;
        let hover = self.hover_rotor_speed();
        if self.rotor_speed_max <= hover {
            return Err(ParamError::CannotHover {
                field: "rotor_speed_max",
                value: self.rotor_speed_max,
                hover,
            });
        }
        if self.rotor_speed_min >= hover {
            return Err(ParamError::CannotHover {
                field: "rotor_speed_min",
                value: self.rotor_speed_min,
                hover,
            });
        }
        non_negative("drag_coefficients.x", self.drag_coefficients.x)?;
        non_negative("drag_coefficients.y", self.drag_coefficients.y)?;
        non_negative("drag_coefficients.z", self.drag_coefficients.z)?;
        positive("physics_rate_hz", self.physics_rate_hz)?;
        self.controller.validate()
    }
}

impl ControllerParams {
    fn validate(&self) -> Result<(), ParamError> {
        non_negative("controller.velocity_p_gain_xy", self.velocity_p_gain_xy)?;
        non_negative("controller.velocity_p_gain_z", self.velocity_p_gain_z)?;
        non_negative("controller.velocity_i_gain_xy", self.velocity_i_gain_xy)?;
        non_negative("controller.velocity_i_gain_z", self.velocity_i_gain_z)?;
        non_negative(
            "controller.velocity_integral_limit",
            self.velocity_integral_limit,
        )?;
        positive("controller.max_acceleration_xy", self.max_acceleration_xy)?;
        positive("controller.max_acceleration_up", self.max_acceleration_up)?;
        within(
            "controller.max_acceleration_down",
            self.max_acceleration_down,
            0.0,
            GRAVITY,
        )?;
        within("controller.max_tilt_deg", self.max_tilt_deg, 0.0, 90.0)?;
        positive(
            "controller.attitude_gain_roll_pitch",
            self.attitude_gain_roll_pitch,
        )?;
        positive("controller.attitude_gain_yaw", self.attitude_gain_yaw)?;
        positive(
            "controller.max_rate_roll_pitch_deg",
            self.max_rate_roll_pitch_deg,
        )?;
        positive("controller.max_rate_yaw_deg", self.max_rate_yaw_deg)?;
        positive("controller.rate_p_gain.x", self.rate_p_gain.x)?;
        positive("controller.rate_p_gain.y", self.rate_p_gain.y)?;
        positive("controller.rate_p_gain.z", self.rate_p_gain.z)?;
        non_negative("controller.rate_i_gain.x", self.rate_i_gain.x)?;
        non_negative("controller.rate_i_gain.y", self.rate_i_gain.y)?;
        non_negative("controller.rate_i_gain.z", self.rate_i_gain.z)?;
        non_negative("controller.rate_d_gain.x", self.rate_d_gain.x)?;
        non_negative("controller.rate_d_gain.y", self.rate_d_gain.y)?;
        non_negative("controller.rate_d_gain.z", self.rate_d_gain.z)?;
        non_negative("controller.rate_integral_limit", self.rate_integral_limit)
    }
}

// ---------------------------------------------------------------------------
// State and rigid-body dynamics
// ---------------------------------------------------------------------------

/// Integrated state of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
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

/// Time derivative of [`VehicleState`], field by field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDerivative {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub attitude: Quaternion<f64>,
    pub body_rates: Vector3<f64>,
    pub motor_speeds: Vector4<f64>,
}

impl VehicleState {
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
    state: &VehicleState,
    h: f64,
    f: impl Fn(&VehicleState) -> StateDerivative,
) -> VehicleState {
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
    state: &VehicleState,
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
    state: &VehicleState,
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

// ---------------------------------------------------------------------------
// Mixer
// ---------------------------------------------------------------------------

/// Maps rotor thrusts to (collective thrust, body torque) and back.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// Rows: collective thrust, τx, τy, τz; columns: rotors 1..4.
    allocation: Matrix4<f64>,
    inverse: Matrix4<f64>,
    min_rotor_thrust: f64,
    max_rotor_thrust: f64,
}

impl Mixer {
    /// Builds the X-layout allocation from validated parameters.
    pub fn new(params: &QuadrotorParams) -> Self {
        // Rotor hubs on the diagonals; τ = r × (0, 0, f) = (r_y f, -r_x f, 0).
        let l = params.arm_length / std::f64::consts::SQRT_2;
        let hubs = [(l, l), (l, -l), (-l, -l), (-l, l)];
        let yaw_per_thrust = params.torque_coefficient / params.thrust_coefficient;
        let mut allocation = Matrix4::zeros();
        for (i, &(x, y)) in hubs.iter().enumerate() {
            allocation[(0, i)] = 1.0;
            allocation[(1, i)] = y;
            allocation[(2, i)] = -x;
            allocation[(3, i)] = YAW_SIGNS[i] * yaw_per_thrust;
        }
        let inverse = allocation
            .try_inverse()
            .expect("X allocation is invertible for positive arm length and k_m");
        let k_f = params.thrust_coefficient;
        Self {
            allocation,
            inverse,
            min_rotor_thrust: k_f * params.rotor_speed_min.powi(2),
            max_rotor_thrust: k_f * params.rotor_speed_max.powi(2),
        }
    }

    /// Collective thrust (N) and body torque (N·m) produced by rotor thrusts (N).
    pub fn wrench(&self, rotor_thrusts: &Vector4<f64>) -> (f64, Vector3<f64>) {
        let w = self.allocation * rotor_thrusts;
        (w[0], Vector3::new(w[1], w[2], w[3]))
    }

    /// Rotor thrusts realising the wrench, clamped to what rotors can give.
    /// When the exact solution is infeasible, the yaw torque is dropped first
    /// (yaw authority is weak and least important), then thrusts are clipped.
    pub fn rotor_thrusts(&self, thrust: f64, torque: &Vector3<f64>) -> Vector4<f64> {
        let feasible = |f: &Vector4<f64>| {
            f.iter()
                .all(|&fi| (self.min_rotor_thrust..=self.max_rotor_thrust).contains(&fi))
        };
        let mut f = self.inverse * Vector4::new(thrust, torque.x, torque.y, torque.z);
        if !feasible(&f) {
            f = self.inverse * Vector4::new(thrust, torque.x, torque.y, 0.0);
        }
        f.map(|fi| fi.clamp(self.min_rotor_thrust, self.max_rotor_thrust))
    }
}

/// Rotor speed commands (rad/s) that produce the given rotor thrusts (N).
pub fn motor_speed_commands(
    rotor_thrusts: &Vector4<f64>,
    params: &QuadrotorParams,
) -> Vector4<f64> {
    rotor_thrusts.map(|f| {
        (f.max(0.0) / params.thrust_coefficient)
            .sqrt()
            .clamp(params.rotor_speed_min, params.rotor_speed_max)
    })
}

// ---------------------------------------------------------------------------
// Flight controller
// ---------------------------------------------------------------------------

/// Commanded acceleration limited to the controller's acceleration bounds:
/// horizontal magnitude, then the vertical component.
pub fn limit_acceleration(acceleration: &Vector3<f64>, c: &ControllerParams) -> Vector3<f64> {
    let horizontal = Vector3::new(acceleration.x, acceleration.y, 0.0);
    let horizontal = horizontal.cap_magnitude(c.max_acceleration_xy);
    let z = acceleration
        .z
        .clamp(-c.max_acceleration_down, c.max_acceleration_up);
    Vector3::new(horizontal.x, horizontal.y, z)
}

/// World-frame force the rotors should produce for a commanded acceleration,
/// with its tilt from vertical capped at `max_tilt_deg`. The vertical part is
/// kept and the horizontal part shortened (altitude has priority, as in PX4).
pub fn thrust_vector(acceleration: &Vector3<f64>, params: &QuadrotorParams) -> Vector3<f64> {
    let force = params.mass * (acceleration + Vector3::new(0.0, 0.0, GRAVITY));
    let max_horizontal = force.z * params.controller.max_tilt_deg.to_radians().tan();
    let horizontal = Vector3::new(force.x, force.y, 0.0).cap_magnitude(max_horizontal);
    Vector3::new(horizontal.x, horizontal.y, force.z)
}

/// Attitude whose body z points along `thrust_direction` with zero yaw (ZYX
/// Euler heading). Built as in PX4's `bodyzToAttitude`: body x is the world
/// y axis crossed with body z, so it has no world-y component.
/// `thrust_direction` must have a positive z component.
pub fn desired_attitude(thrust_direction: &Vector3<f64>) -> UnitQuaternion<f64> {
    let b3 = thrust_direction.normalize();
    let b1 = Vector3::y().cross(&b3).normalize();
    let b2 = b3.cross(&b1);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3]));
    UnitQuaternion::from_rotation_matrix(&rotation)
}

/// Body-rate setpoint (rad/s) from the attitude error, clamped to the rate
/// limits.
///
/// Tilt and heading are separated as in PX4 (Brescianini et al. 2013): the
/// shortest rotation taking the current body z onto the desired one is
/// corrected at the roll/pitch gain, and the remaining rotation about body z
/// at the weaker yaw gain. A plain body-frame rotation vector would couple
/// them: during a large diagonal tilt its body-z part, under-weighted by the
/// lower yaw gain, bends the path and leaves the vehicle yawed.
pub fn rate_setpoint(
    attitude: &UnitQuaternion<f64>,
    desired: &UnitQuaternion<f64>,
    c: &ControllerParams,
) -> Vector3<f64> {
    let body_z = attitude * Vector3::z_axis();
    let tilt = UnitQuaternion::rotation_between_axis(&body_z, &(desired * Vector3::z_axis()))
        // Only `None` when upside down: any horizontal axis will do.
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&(attitude * Vector3::x_axis()), PI));
    let tilted = tilt * attitude;
    let yaw_weight = (c.attitude_gain_yaw / c.attitude_gain_roll_pitch).min(1.0);
    let heading = (tilted.inverse() * desired).scaled_axis().z;
    let target = tilted * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_weight * heading);
    // scaled_axis() takes the shorter way round (angle in [0, π]).
    let rates = (attitude.inverse() * target).scaled_axis() * c.attitude_gain_roll_pitch;
    let rp_max = c.max_rate_roll_pitch_deg.to_radians();
    let yaw_max = c.max_rate_yaw_deg.to_radians();
    Vector3::new(
        rates.x.clamp(-rp_max, rp_max),
        rates.y.clamp(-rp_max, rp_max),
        rates.z.clamp(-yaw_max, yaw_max),
    )
}

/// Clamps each component to `±limit`.
fn clamp_components(v: Vector3<f64>, limit: f64) -> Vector3<f64> {
    v.map(|x| x.clamp(-limit, limit))
}

/// Cascaded velocity → attitude → body-rate autopilot (PX4-like).
///
/// 1. Velocity PI: `a = Kp e + Ki ∫e` (world frame, horizontal/vertical
///    gains), each integral term bounded for anti-windup; then the
///    acceleration limits.
/// 2. Thrust vector `m (a + g ẑ)` with tilt limit; collective thrust is its
///    projection on the current body z (Lee et al. 2010), so thrust is not
///    spent in a wrong direction while the body is still rotating.
/// 3. Desired attitude from the thrust direction, yaw held at 0.
/// 4. Attitude P → body-rate setpoint (rate-limited).
/// 5. Rate PID → angular acceleration, times inertia plus gyroscopic term →
///    body torque; mixer inverse → rotor thrusts → rotor speed commands.
///
/// Step response of the default vehicle (measured by the test
/// `velocity_step_settles_with_small_overshoot`, which asserts settle < 1.0 s
/// and overshoot < 10 %): 0 → 1 m/s along x settles to within 5 % in 0.56 s
/// with 1.3 % overshoot. A diagonal 5 m/s step and its reversal reach 34.996°
/// of tilt under the 35° limit (the tilt approaches the limit from below) and
/// swing the heading by up to 2.5° before the yaw loop brings it back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlightController {
    /// ∫ velocity error dt, m.
    velocity_integral: Vector3<f64>,
    /// ∫ body-rate error dt, rad.
    rate_integral: Vector3<f64>,
    /// Body rates at the previous update, for the D term.
    previous_rates: Option<Vector3<f64>>,
}

impl FlightController {
    /// Rotor speed commands (rad/s) for one controller period `h` (s).
    pub fn update(
        &mut self,
        state: &VehicleState,
        velocity_setpoint: &Vector3<f64>,
        params: &QuadrotorParams,
        mixer: &Mixer,
        h: f64,
    ) -> Vector4<f64> {
        let c = &params.controller;
        let acceleration = self.velocity_loop(&(velocity_setpoint - state.velocity), c, h);
        let force = thrust_vector(&acceleration, params);
        let attitude = state.rotation();
        let thrust = force.dot(&(attitude * Vector3::z())).max(0.0);
        let rates = rate_setpoint(&attitude, &desired_attitude(&force), c);
        let torque = self.rate_loop(&rates, &state.body_rates, params, h);
        motor_speed_commands(&mixer.rotor_thrusts(thrust, &torque), params)
    }

    fn velocity_loop(
        &mut self,
        error: &Vector3<f64>,
        c: &ControllerParams,
        h: f64,
    ) -> Vector3<f64> {
        let kp = Vector3::new(
            c.velocity_p_gain_xy,
            c.velocity_p_gain_xy,
            c.velocity_p_gain_z,
        );
        let ki = Vector3::new(
            c.velocity_i_gain_xy,
            c.velocity_i_gain_xy,
            c.velocity_i_gain_z,
        );
        self.velocity_integral += error * h;
        // Bound the integral term itself, then store the matching integral.
        let integral_term = clamp_components(
            ki.component_mul(&self.velocity_integral),
            c.velocity_integral_limit,
        );
        self.velocity_integral =
            integral_term.zip_map(&ki, |t, k| if k > 0.0 { t / k } else { 0.0 });
        limit_acceleration(&(kp.component_mul(error) + integral_term), c)
    }

    fn rate_loop(
        &mut self,
        setpoint: &Vector3<f64>,
        rates: &Vector3<f64>,
        params: &QuadrotorParams,
        h: f64,
    ) -> Vector3<f64> {
        let c = &params.controller;
        let error = setpoint - rates;
        self.rate_integral += error * h;
        let integral_term = clamp_components(
            c.rate_i_gain.component_mul(&self.rate_integral),
            c.rate_integral_limit,
        );
        self.rate_integral =
            integral_term.zip_map(&c.rate_i_gain, |t, k| if k > 0.0 { t / k } else { 0.0 });
        // D on the measurement, so setpoint jumps do not kick the rotors.
        let rate_change = self
            .previous_rates
            .map_or(Vector3::zeros(), |previous| (rates - previous) / h);
        self.previous_rates = Some(*rates);
        let angular_acceleration = c.rate_p_gain.component_mul(&error) + integral_term
            - c.rate_d_gain.component_mul(&rate_change);
        let inertia = Matrix3::from_diagonal(&params.inertia);
        inertia * angular_acceleration + rates.cross(&(inertia * rates))
    }
}

// ---------------------------------------------------------------------------
// Vehicle
// ---------------------------------------------------------------------------

/// One simulated quadrotor: rigid body, rotors and autopilot.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    params: QuadrotorParams,
    mixer: Mixer,
    controller: FlightController,
    state: VehicleState,
}

impl Quadrotor {
    /// A level vehicle at rest at `position`, rotors at the hover speed.
    pub fn new(params: QuadrotorParams, position: Vector3<f64>) -> Result<Self, ParamError> {
        params.validate()?;
        let state = VehicleState::at_rest(position, params.hover_rotor_speed());
        Ok(Self {
            mixer: Mixer::new(&params),
            controller: FlightController::default(),
            state,
            params,
        })
    }

    /// Advances by `dt` seconds under a world-frame velocity setpoint (m/s)
    /// and the surroundings (a world-frame force at the centre of mass, N,
    /// and the wind, m/s), all held for the whole step. Runs `round(dt * physics_rate_hz)` substeps of
    /// length `dt / n`, so the time advanced is exactly `dt`; a `dt` shorter
    /// than half a physics period (or non-positive) does nothing.
    /// Non-finite setpoint components are treated as 0 (hold still), so a bad
    /// command cannot poison the state.
    pub fn step(&mut self, velocity_setpoint: &Vector3<f64>, external: &External, dt: f64) {
        let substeps = (dt * self.params.physics_rate_hz).round();
        if substeps.is_nan() || substeps < 1.0 {
            return;
        }
        let h = dt / substeps;
        let setpoint = velocity_setpoint.map(|v| if v.is_finite() { v } else { 0.0 });
        for _ in 0..substeps as u64 {
            let commands =
                self.controller
                    .update(&self.state, &setpoint, &self.params, &self.mixer, h);
            let (params, mixer) = (&self.params, &self.mixer);
            self.state = rk4_step(&self.state, h, |s| {
                vehicle_derivative(s, &commands, external, params, mixer)
            });
            self.state.attitude = self.state.attitude.normalize();
        }
    }

    /// World position, m.
    pub fn position(&self) -> Vector3<f64> {
        self.state.position
    }

    /// World velocity, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.state.velocity
    }

    /// Body→world attitude.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.state.rotation()
    }

    /// Body angular velocity in the body frame, rad/s.
    pub fn body_rates(&self) -> Vector3<f64> {
        self.state.body_rates
    }

    /// Rotor speeds, rad/s, in rotor order 1..4.
    pub fn motor_speeds(&self) -> [f64; 4] {
        self.state.motor_speeds.into()
    }

    /// Collective rotor thrust along body z, N.
    pub fn total_thrust(&self) -> f64 {
        self.state
            .motor_speeds
            .iter()
            .map(|w| self.params.thrust_coefficient * w * w)
            .sum()
    }

    /// Parameters the vehicle was built with.
    pub fn params(&self) -> &QuadrotorParams {
        &self.params
    }

    /// Full integrated state.
    pub fn state(&self) -> &VehicleState {
        &self.state
    }
}

// ---------------------------------------------------------------------------
// Downwash
// ---------------------------------------------------------------------------

/// World-frame force (N) that the rotor wake of a vehicle at `upper_pos`
/// producing `upper_thrust_n` exerts on an identical vehicle at `lower_pos`.
///
/// Model (uncalibrated, momentum theory): the wake is a jet carrying momentum
/// flux equal to the upper thrust T, uniform over a disc whose radius grows
/// from the vehicle's radius `R0 = arm_length + rotor_radius` with the cone
/// half-angle α: `R(dz) = R0 + dz·tan α`. The lower vehicle's rotor discs
/// (area `A = 4 π r²`) intercept the fraction `min(1, A / (π R²))` of that
/// flux, and `coefficient` of it pushes down:
///
/// `F = -ẑ · C · T · min(1, A / (π R(dz)²)) · (1 - dz / max_range)`
///
/// The last factor tapers the force to zero at `max_range` so it has no jump
/// there. Zero when the lower vehicle is not below (dz ≤ 0), beyond
/// `max_range`, or laterally outside `R(dz)`. The wake is taken as vertical
/// whatever the upper vehicle's tilt, and is not carried by the wind.
/// `params` gives the rotor geometry, `dw` the wake.
pub fn downwash_force(
    upper_pos: &Vector3<f64>,
    lower_pos: &Vector3<f64>,
    upper_thrust_n: f64,
    params: &QuadrotorParams,
    dw: &DownwashParams,
) -> Vector3<f64> {
    let offset = upper_pos - lower_pos;
    let dz = offset.z;
    let lateral = offset.xy().norm();
    let wake_radius =
        params.arm_length + params.rotor_radius + dz * dw.cone_half_angle_deg.to_radians().tan();
    if dz <= 0.0 || dz >= dw.max_range || lateral > wake_radius || upper_thrust_n <= 0.0 {
        return Vector3::zeros();
    }
    let disc_area = 4.0 * PI * params.rotor_radius.powi(2);
    let wake_area = PI * wake_radius.powi(2);
    let intercepted = (disc_area / wake_area).min(1.0);
    let taper = 1.0 - dz / dw.max_range;
    Vector3::new(
        0.0,
        0.0,
        -dw.coefficient * upper_thrust_n * intercepted * taper,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const CONTROL_PERIOD: f64 = 0.05;
    // Bounds asserted by the tests, with margin over measured values; keep
    // in sync with the `FlightController` doc comment.
    const SETTLE_BOUND_S: f64 = 1.0;
    const OVERSHOOT_BOUND: f64 = 0.10;
    const ENERGY_DRIFT_BOUND_J: f64 = 1e-3;
    const DOWNWASH_DROP_BELOW_M: f64 = 0.05;

    fn hovering(position: Vector3<f64>) -> Quadrotor {
        Quadrotor::new(QuadrotorParams::default(), position).unwrap()
    }

    fn tilt(q: &UnitQuaternion<f64>) -> f64 {
        (q * Vector3::z()).z.clamp(-1.0, 1.0).acos()
    }

    /// Kinetic (translational + rotational) plus potential energy, J.
    fn mechanical_energy(s: &VehicleState, p: &QuadrotorParams) -> f64 {
        let rotational = 0.5 * s.body_rates.dot(&p.inertia.component_mul(&s.body_rates));
        0.5 * p.mass * s.velocity.norm_squared() + rotational + p.mass * GRAVITY * s.position.z
    }

    /// x-velocity samples at the physics rate for a 0 → `speed` step along x.
    fn step_response(speed: f64, duration: f64) -> Vec<(f64, Quadrotor)> {
        let mut quad = hovering(Vector3::zeros());
        let h = 1.0 / quad.params().physics_rate_hz;
        let n = (duration / h).round() as usize;
        (1..=n)
            .map(|i| {
                quad.step(&Vector3::new(speed, 0.0, 0.0), &External::default(), h);
                (i as f64 * h, quad.clone())
            })
            .collect()
    }

    /// (settle time to within 5 %, overshoot fraction) of a step along x.
    fn settle_and_overshoot(speed: f64, duration: f64) -> (f64, f64) {
        let samples = step_response(speed, duration);
        let peak = samples
            .iter()
            .map(|(_, q)| q.velocity().x)
            .fold(f64::MIN, f64::max);
        let settle = samples
            .iter()
            .rev()
            .find(|(_, q)| (q.velocity().x - speed).abs() > 0.05 * speed)
            .map_or(0.0, |(t, _)| *t);
        (settle, (peak - speed) / speed)
    }

    #[test]
    fn hover_thrust_carries_the_weight() {
        let params = QuadrotorParams::default();
        let weight = params.mass * GRAVITY;
        let expected_speed = (weight / (4.0 * params.thrust_coefficient)).sqrt();
        let quad = Quadrotor::new(params.clone(), Vector3::zeros()).unwrap();
        assert_relative_eq!(quad.total_thrust(), weight, max_relative = 1e-9);
        for speed in quad.motor_speeds() {
            assert_relative_eq!(speed, expected_speed, max_relative = 1e-12);
        }
        // The autopilot, at rest with a zero setpoint, commands the same speed.
        let mixer = Mixer::new(&params);
        let commands = FlightController::default().update(
            quad.state(),
            &Vector3::zeros(),
            &params,
            &mixer,
            1e-3,
        );
        for command in commands.iter() {
            assert_relative_eq!(*command, expected_speed, max_relative = 1e-9);
        }
    }

    #[test]
    fn hover_holds_position_for_10_s() {
        let start = Vector3::new(1.0, -2.0, 3.0);
        let mut quad = hovering(start);
        for _ in 0..200 {
            quad.step(&Vector3::zeros(), &External::default(), CONTROL_PERIOD);
        }
        let drift = (quad.position() - start).norm();
        assert!(drift < 1e-3, "drift {drift} m");
    }

    #[test]
    fn free_fall_follows_the_parabola() {
        let params = QuadrotorParams {
            drag_coefficients: Vector3::zeros(),
            ..QuadrotorParams::default()
        };
        let mixer = Mixer::new(&params);
        let mut state = VehicleState::at_rest(Vector3::zeros(), 0.0);
        let h = 1e-3;
        for _ in 0..1000 {
            state = rk4_step(&state, h, |s| {
                vehicle_derivative(s, &Vector4::zeros(), &External::default(), &params, &mixer)
            });
        }
        assert!((state.position.z + GRAVITY / 2.0).abs() < 1e-6);
        assert!((state.velocity.z + GRAVITY).abs() < 1e-9);
        assert!(state.position.xy().norm() < 1e-12);
    }

    #[test]
    fn pure_yaw_torque_spins_up_linearly() {
        let params = QuadrotorParams::default();
        let torque = Vector3::new(0.0, 0.0, 2e-3);
        let h = 1e-3;
        let mut state = VehicleState::at_rest(Vector3::zeros(), 0.0);
        for i in 1..=1000 {
            state = rk4_step(&state, h, |s| {
                rigid_body_derivative(s, 0.0, &torque, &External::default(), &params)
            });
            state.attitude = state.attitude.normalize();
            let t = i as f64 * h;
            let alpha = torque.z / params.inertia.z;
            assert!((state.body_rates.z - alpha * t).abs() < 1e-9);
            assert!(state.body_rates.xy().norm() < 1e-12);
            // Heading ψ = α t² / 2 about world z.
            let (_, _, yaw) = state.rotation().euler_angles();
            assert!((yaw - alpha * t * t / 2.0).abs() < 1e-9);
        }
    }

    #[test]
    fn mixer_inverts_and_has_physical_signs() {
        let params = QuadrotorParams::default();
        let mixer = Mixer::new(&params);
        let torque = Vector3::new(0.02, -0.03, 0.001);
        let (thrust, back) = mixer.wrench(&mixer.rotor_thrusts(6.0, &torque));
        assert_relative_eq!(thrust, 6.0, max_relative = 1e-12);
        assert_relative_eq!(back, torque, epsilon = 1e-12);
        // Front-left rotor alone: lifts the left side (+roll) and the nose
        // (-pitch about y), and spins clockwise, so yaws the body +z.
        let (_, t) = mixer.wrench(&Vector4::new(1.0, 0.0, 0.0, 0.0));
        let arm = params.arm_length / 2f64.sqrt();
        let yaw = params.torque_coefficient / params.thrust_coefficient;
        assert_relative_eq!(t, Vector3::new(arm, -arm, yaw), epsilon = 1e-15);
        let (_, none) = mixer.wrench(&Vector4::repeat(1.0));
        assert!(none.norm() < 1e-15);
    }

    #[test]
    fn velocity_step_settles_with_small_overshoot() {
        let (settle, overshoot) = settle_and_overshoot(1.0, 5.0);
        println!("settle {settle:.3} s, overshoot {:.2} %", overshoot * 100.0);
        assert!(settle < SETTLE_BOUND_S, "settle {settle} s");
        assert!(overshoot < OVERSHOOT_BOUND, "overshoot {overshoot}");
    }

    #[test]
    fn aggressive_step_respects_tilt_limit_and_holds_heading() {
        let mut quad = hovering(Vector3::zeros());
        let limit = quad.params().controller.max_tilt_deg.to_radians();
        let (mut max_tilt, mut max_yaw) = (0.0f64, 0.0f64);
        for i in 0..160 {
            // 5 m/s along a diagonal, then reversed.
            let sign = if i < 80 { 1.0 } else { -1.0 };
            let setpoint = sign * Vector3::new(4.0, 3.0, 0.0);
            quad.step(&setpoint, &External::default(), CONTROL_PERIOD);
            max_tilt = max_tilt.max(tilt(&quad.attitude()));
            max_yaw = max_yaw.max(quad.attitude().euler_angles().2.abs());
        }
        println!(
            "max tilt {:.4} deg, max |yaw| {max_yaw:e} rad",
            max_tilt.to_degrees()
        );
        assert!(
            max_tilt > limit - 1f64.to_radians(),
            "step was not aggressive"
        );
        assert!(max_tilt <= limit, "tilt {} deg", max_tilt.to_degrees());
        // Heading (ZYX yaw) swings by ~2.5° while the tilt is corrected first
        // at the stronger gain, then comes back.
        assert!(max_yaw < 5f64.to_radians(), "yaw swung {max_yaw} rad");
        let final_yaw = quad.attitude().euler_angles().2;
        assert!(final_yaw.abs() < 1e-3, "yaw not recovered: {final_yaw} rad");
    }

    #[test]
    fn hover_conserves_mechanical_energy_for_60_s() {
        let mut quad = hovering(Vector3::new(0.0, 0.0, 2.0));
        let start = mechanical_energy(quad.state(), quad.params());
        let mut worst = 0.0f64;
        for _ in 0..1200 {
            quad.step(&Vector3::zeros(), &External::default(), CONTROL_PERIOD);
            let energy = mechanical_energy(quad.state(), quad.params());
            assert!(energy.is_finite());
            worst = worst.max((energy - start).abs());
        }
        println!("energy drift {worst:e} J");
        assert!(worst < ENERGY_DRIFT_BOUND_J, "energy drift {worst} J");
    }

    #[test]
    fn rk4_conserves_energy_of_a_tumbling_free_body() {
        // Motors off, no drag: a free-falling body spinning near its unstable
        // intermediate axis. Kinetic plus potential energy is an invariant.
        let params = QuadrotorParams {
            drag_coefficients: Vector3::zeros(),
            ..QuadrotorParams::default()
        };
        let mixer = Mixer::new(&params);
        let mut state = VehicleState::at_rest(Vector3::new(0.0, 0.0, 100.0), 0.0);
        state.velocity = Vector3::new(1.0, -2.0, 3.0);
        state.body_rates = Vector3::new(0.1, 3.0, 0.2);
        let start = mechanical_energy(&state, &params);
        let mut worst = 0.0f64;
        for _ in 0..60_000 {
            state = rk4_step(&state, 1e-3, |s| {
                vehicle_derivative(s, &Vector4::zeros(), &External::default(), &params, &mixer)
            });
            state.attitude = state.attitude.normalize();
            worst = worst.max((mechanical_energy(&state, &params) - start).abs());
        }
        println!("tumbling energy drift {worst:e} J of {start:.1} J");
        // After 60 s of fall the kinetic and potential terms are ~1e5 J each,
        // so 1e-6 J is ~1e-11 relative: round-off level.
        assert!(worst < 1e-6, "energy drift {worst} J");
    }

    #[test]
    fn downwash_only_acts_below_inside_the_cone() {
        let params = QuadrotorParams::default();
        let upper = Vector3::new(0.0, 0.0, 5.0);
        let thrust = params.mass * GRAVITY;
        let wake = DownwashParams::default();
        let force = |lower: Vector3<f64>| downwash_force(&upper, &lower, thrust, &params, &wake);
        assert_eq!(force(Vector3::new(0.5, 0.0, 5.0)), Vector3::zeros());
        assert_eq!(force(Vector3::new(0.0, 0.0, 5.5)), Vector3::zeros());
        assert_eq!(force(Vector3::new(1.0, 0.0, 4.5)), Vector3::zeros());
        assert_eq!(force(Vector3::new(0.0, 0.0, 3.4)), Vector3::zeros());
        let mut previous = f64::NEG_INFINITY;
        for i in 1..15 {
            let f = force(Vector3::new(0.05, 0.0, 5.0 - 0.1 * i as f64));
            assert_eq!(f.xy(), nalgebra::Vector2::zeros());
            assert!(f.z < 0.0 && f.z > previous, "not weakening at step {i}");
            previous = f.z;
        }
    }

    #[test]
    fn downwash_pushes_a_vehicle_below_down() {
        let params = QuadrotorParams::default();
        let uppers = [Vector3::new(0.0, 0.0, 10.5), Vector3::new(20.0, 0.0, 10.5)];
        let lowers = [Vector3::new(0.0, 0.0, 10.0), Vector3::new(23.0, 0.0, 10.0)];
        let mut uppers = uppers.map(hovering);
        let mut lowers = lowers.map(hovering);
        let mut min_z = [f64::INFINITY; 2];
        for _ in 0..60 {
            for (upper, lower) in uppers.iter_mut().zip(lowers.iter_mut()) {
                let push = downwash_force(
                    &upper.position(),
                    &lower.position(),
                    upper.total_thrust(),
                    &params,
                    &DownwashParams::default(),
                );
                upper.step(&Vector3::zeros(), &External::default(), CONTROL_PERIOD);
                lower.step(&Vector3::zeros(), &External::force(push), CONTROL_PERIOD);
            }
            for (m, lower) in min_z.iter_mut().zip(&lowers) {
                *m = m.min(lower.position().z);
            }
        }
        println!(
            "height lost: below {:.3} m, aside {:.3} m",
            10.0 - min_z[0],
            10.0 - min_z[1]
        );
        assert!(10.0 - min_z[0] > DOWNWASH_DROP_BELOW_M);
        assert!(10.0 - min_z[1] < 1e-3);
    }

    #[test]
    fn steady_wind_is_held_off_by_leaning_into_it() {
        // 2 m/s of wind along +x, from rest: the drag on the air-relative
        // velocity pushes the vehicle downwind until the velocity integral
        // leans the thrust into the wind. At rest, Newton:
        // R (0,0,T) + drag = m g ẑ with drag = R c_d ⊙ Rᵀ w (v = 0), so the
        // tilt is about atan(c_x w / (m g)) = atan(0.446 / 4.905) ≈ 5.2°,
        // against the wind.
        let params = QuadrotorParams::default();
        let wind = Vector3::new(2.0, 0.0, 0.0);
        let air = External {
            force: Vector3::zeros(),
            wind,
        };
        let mut quad = hovering(Vector3::new(0.0, 0.0, 2.0));
        let mut max_drift = 0.0f64;
        for _ in 0..400 {
            quad.step(&Vector3::zeros(), &air, CONTROL_PERIOD);
            max_drift = max_drift.max(quad.position().x);
        }
        let s = quad.state();
        assert!(s.velocity.norm() < 1e-3, "still moving: {:?}", s.velocity);
        let r = s.rotation();
        let drag = r * -params
            .drag_coefficients
            .component_mul(&r.inverse_transform_vector(&(s.velocity - wind)));
        let net = r * Vector3::new(0.0, 0.0, quad.total_thrust()) + drag
            - Vector3::new(0.0, 0.0, params.mass * GRAVITY);
        assert!(net.norm() < 1e-3, "forces do not balance: {net:?}");
        let (_, pitch, _) = r.euler_angles();
        let expected = -(params.drag_coefficients.x * wind.x / (params.mass * GRAVITY)).atan();
        println!(
            "pitch {:.3}° (expected ≈ {:.3}°), blown {max_drift:.3} m downwind",
            pitch.to_degrees(),
            expected.to_degrees()
        );
        assert!((pitch - expected).abs() < 0.3f64.to_radians());
        // A velocity-mode autopilot does not return: the velocity integral
        // that holds the drag acceleration d = c_x w / m is ∫(0 - v) dt, so
        // the vehicle ends d / K_i downwind (0.595 m).
        let offset = params.drag_coefficients.x * wind.x
            / params.mass
            / params.controller.velocity_i_gain_xy;
        assert!(
            (max_drift / offset - 1.0).abs() < 0.05,
            "{max_drift} vs {offset}"
        );
    }

    #[test]
    fn validate_names_the_offending_field() {
        type Spoil = fn(&mut QuadrotorParams);
        let cases: [(Spoil, &str); 7] = [
            (|p| p.mass = 0.0, "mass"),
            (|p| p.inertia.z = f64::NAN, "inertia.z"),
            (|p| p.rotor_speed_max = 300.0, "rotor_speed_max"),
            (|p| p.motor_time_constant = -0.01, "motor_time_constant"),
            (|p| p.drag_coefficients.y = -1.0, "drag_coefficients.y"),
            (
                |p| p.controller.max_tilt_deg = 95.0,
                "controller.max_tilt_deg",
            ),
            (|p| p.physics_rate_hz = 0.0, "physics_rate_hz"),
        ];
        assert_eq!(QuadrotorParams::default().validate(), Ok(()));
        for (spoil, field) in cases {
            let mut params = QuadrotorParams::default();
            spoil(&mut params);
            let error = Quadrotor::new(params, Vector3::zeros()).unwrap_err();
            assert_eq!(error.field(), field);
            assert!(error.to_string().contains(field), "{error}");
        }
    }

    #[test]
    fn params_deserialize_with_defaults_and_reject_unknown_fields() {
        let params: QuadrotorParams =
            serde_json::from_str(r#"{"mass": 0.6, "controller": {"max_tilt_deg": 30.0}}"#).unwrap();
        assert_eq!(params.mass, 0.6);
        assert_eq!(params.controller.max_tilt_deg, 30.0);
        assert_eq!(params.arm_length, QuadrotorParams::default().arm_length);
        assert!(serde_json::from_str::<QuadrotorParams>(r#"{"mas": 0.6}"#).is_err());
    }

    #[test]
    fn bad_inputs_leave_the_state_sane() {
        let mut quad = hovering(Vector3::zeros());
        quad.step(
            &Vector3::new(f64::NAN, f64::INFINITY, 0.0),
            &External::default(),
            0.05,
        );
        assert!(quad.position().norm() < 1e-9);
        let before = *quad.state();
        quad.step(&Vector3::new(1.0, 0.0, 0.0), &External::default(), 1e-4);
        quad.step(&Vector3::new(1.0, 0.0, 0.0), &External::default(), -1.0);
        assert_eq!(*quad.state(), before);
    }
}
