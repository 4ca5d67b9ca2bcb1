//! The vehicle's physical and autopilot parameters (`[quadrotor]`), their
//! defaults and their checks.

use model::scenario::EnvironmentSpec;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::GRAVITY;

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
    /// [`downwash_force`](super::downwash_force). RotorPy: 0.10.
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

/// Gains and limits of the onboard flight controller (see [`FlightController`](super::FlightController)).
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

/// Parameters of the simple rotor-wake model in [`downwash_force`](super::downwash_force). The
/// wake is a property of the air between vehicles, so a scenario sets it in
/// `[environment]` (`model::scenario::EnvironmentSpec`, which also holds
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
