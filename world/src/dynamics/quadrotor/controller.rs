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
        state: &RigidBodyState,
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
