//! The onboard autopilot: velocity, attitude and body-rate loops.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3, Vector4};

use super::{
    ControllerParams, GRAVITY, Mixer, QuadrotorParams, RigidBodyState, motor_speed_commands,
};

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
    // A positive z gives both a direction; anything else is a caller's bug
    // the world must not fly as NaN: straight up, then.
    let b3 = thrust_direction
        .try_normalize(0.0)
        .filter(|b| b.z > 0.0)
        .unwrap_or_else(Vector3::z);
    let b1 = Vector3::y()
        .cross(&b3)
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::x);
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

/// The velocity loop's commanded acceleration: P on the velocity `error`
/// minus the estimated `disturbance`, within the acceleration limits.
pub fn velocity_acceleration(
    error: &Vector3<f64>,
    disturbance: &Vector3<f64>,
    c: &ControllerParams,
) -> Vector3<f64> {
    let kp = Vector3::new(
        c.velocity_p_gain_xy,
        c.velocity_p_gain_xy,
        c.velocity_p_gain_z,
    );
    limit_acceleration(&(kp.component_mul(error) - disturbance), c)
}

/// Clamps each component to `±limit`.
fn clamp_components(v: Vector3<f64>, limit: f64) -> Vector3<f64> {
    v.map(|x| x.clamp(-limit, limit))
}

/// Cascaded velocity → attitude → body-rate autopilot (PX4-like).
///
/// 1. Velocity loop: `a = Kp e − d̂` (world frame, horizontal/vertical
///    gains), `d̂` the [`DisturbanceObserver`]'s estimate of every
///    acceleration the rotors do not make (drag, wind, gusts, downwash);
///    then the acceleration limits.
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
/// and overshoot < 10 %): 0 → 1 m/s along x settles to within 5 % in 0.82 s
/// with no overshoot. In a 2 m/s wind the velocity error settles below
/// 1e-4 m/s, a 0.7 m/s gust step costs at most 0.061 m/s (`wind_tests`).
/// A diagonal 5 m/s step and its reversal reach 34.988°
/// of tilt under the 35° limit (the tilt approaches the limit from below) and
/// swing the heading by up to 2.5° before the yaw loop brings it back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlightController {
    /// What pushes the vehicle besides its rotors; `None` before the first update.
    observer: Option<DisturbanceObserver>,
    /// ∫ body-rate error dt, rad.
    rate_integral: Vector3<f64>,
    /// Body rates at the previous update, for the D term.
    previous_rates: Option<Vector3<f64>>,
}

/// Linear extended state observer of the translational dynamics
/// `v̇ = a_rotors + d` (Han 2009, "From PID to active disturbance rejection
/// control"): it estimates the velocity and the lumped disturbance `d` (drag
/// on the air-relative velocity, wind, gusts, downwash, model error) from
/// the measured velocity and the acceleration the rotors produce now (their
/// measured speeds along the measured body z, as an autopilot reads its ESCs
/// and its attitude estimate). Its poles sit at `−ω` (double) per axis, so
/// `d̂` follows `d` through `(2ω s + ω²) / (s + ω)²`: a steady wind is
/// cancelled with no steady velocity error, and since `d̂` is driven by what
/// the rotors actually did, not by the velocity error, a saturated command
/// cannot wind it up (the PI integral this replaces could).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver {
    /// Estimated world velocity, m/s.
    velocity: Vector3<f64>,
    /// Estimated disturbance acceleration, m/s².
    disturbance: Vector3<f64>,
}

impl DisturbanceObserver {
    /// At rest with no disturbance, at the measured `velocity`.
    pub fn new(velocity: Vector3<f64>) -> Self {
        Self {
            velocity,
            disturbance: Vector3::zeros(),
        }
    }

    /// The disturbance estimate, m/s².
    pub fn disturbance(&self) -> Vector3<f64> {
        self.disturbance
    }

    /// One observer period `h` with the measured `velocity` and the world
    /// acceleration the rotors and gravity produce, `rotor_acceleration`.
    pub fn update(
        &mut self,
        velocity: &Vector3<f64>,
        rotor_acceleration: &Vector3<f64>,
        c: &ControllerParams,
        h: f64,
    ) {
        let w = Vector3::new(
            c.disturbance_bandwidth_xy,
            c.disturbance_bandwidth_xy,
            c.disturbance_bandwidth_z,
        );
        let innovation = velocity - self.velocity;
        self.velocity +=
            h * (rotor_acceleration + self.disturbance + (2.0 * w).component_mul(&innovation));
        self.disturbance += h * w.component_mul(&w).component_mul(&innovation);
        self.disturbance = clamp_components(self.disturbance, c.disturbance_limit);
    }
}

/// World acceleration of the rotors' measured thrust along body z, plus
/// gravity: what the vehicle would do in still air.
pub fn rotor_acceleration(state: &RigidBodyState, params: &QuadrotorParams) -> Vector3<f64> {
    let thrust: f64 = state
        .motor_speeds
        .iter()
        .map(|w| params.thrust_coefficient * w * w)
        .sum();
    state.rotation() * Vector3::new(0.0, 0.0, thrust / params.mass)
        - Vector3::new(0.0, 0.0, GRAVITY)
}

impl FlightController {
    /// Rotor speed commands (rad/s) for one controller period `h` (s).
    pub fn update(
        &mut self,
        state: &RigidBodyState,
        velocity_setpoint: &Vector3<f64>,
        params: &QuadrotorParams,
        mixer: &Mixer,
        h: f64,
    ) -> Vector4<f64> {
        let c = &params.controller;
        let observer = self
            .observer
            .get_or_insert_with(|| DisturbanceObserver::new(state.velocity));
        observer.update(&state.velocity, &rotor_acceleration(state, params), c, h);
        let error = velocity_setpoint - state.velocity;
        let acceleration = velocity_acceleration(&error, &observer.disturbance(), c);
        let force = thrust_vector(&acceleration, params);
        let attitude = state.rotation();
        let thrust = force.dot(&(attitude * Vector3::z())).max(0.0);
        let rates = rate_setpoint(&attitude, &desired_attitude(&force), c);
        let torque = self.rate_loop(&rates, &state.body_rates, params, h);
        motor_speed_commands(&mixer.rotor_thrusts(thrust, &torque), params)
    }

    /// The disturbance estimate, m/s² (zero before the first update).
    pub fn disturbance(&self) -> Vector3<f64> {
        self.observer.map_or(Vector3::zeros(), |o| o.disturbance())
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
