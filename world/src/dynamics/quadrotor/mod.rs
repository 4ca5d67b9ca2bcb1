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
//! to [`Quadrotor::step`] acts at the centre of mass in the world frame. The
//! full state, rotor speeds included, is integrated with classic RK4 at `physics_rate_hz`; the flight controller runs once per RK4 substep
//! and its motor commands are held constant during that substep.
//!
//! # Layout
//! `params` (the `[quadrotor]` table and its checks), `rigid_body` (state,
//! equations of motion, RK4), `mixer` (rotor thrusts to wrench and back),
//! `controller` (the autopilot); this module puts them together as one
//! [`Quadrotor`] and adds the rotor wake one vehicle casts on another.

mod controller;
mod mixer;
mod params;
mod rigid_body;
#[cfg(test)]
mod wind_tests;

use std::f64::consts::PI;

use nalgebra::{UnitQuaternion, Vector3};

pub use controller::{
    DisturbanceObserver, FlightController, desired_attitude, limit_acceleration, rate_setpoint,
    rotor_acceleration, thrust_vector, velocity_acceleration,
};
pub use mixer::{Mixer, motor_speed_commands};
pub use params::{ControllerParams, DownwashParams, ParamError, QuadrotorParams};
pub use rigid_body::{
    RigidBodyState, StateDerivative, motor_speed_derivative, rigid_body_derivative, rk4_step,
    vehicle_derivative,
};

use super::External;

/// Gravitational acceleration, m/s² (the value RotorPy uses).
pub const GRAVITY: f64 = 9.81;

/// One simulated quadrotor: rigid body, rotors and autopilot.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    params: QuadrotorParams,
    mixer: Mixer,
    controller: FlightController,
    state: RigidBodyState,
}

impl Quadrotor {
    /// A level vehicle at rest at `position`, rotors at the hover speed.
    pub fn new(params: QuadrotorParams, position: Vector3<f64>) -> Result<Self, ParamError> {
        params.validate()?;
        let state = RigidBodyState::at_rest(position, params.hover_rotor_speed());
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
    pub fn state(&self) -> &RigidBodyState {
        &self.state
    }
}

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
    use nalgebra::Vector4;

    const CONTROL_PERIOD: f64 = 0.05;
    // Bounds asserted by the tests, with margin over measured values; keep
    // in sync with the `FlightController` doc comment.
    const SETTLE_BOUND_S: f64 = 1.0;
    const OVERSHOOT_BOUND: f64 = 0.10;
    const ENERGY_DRIFT_BOUND_J: f64 = 1e-3;
    const DOWNWASH_DROP_BELOW_M: f64 = 0.05;
    const WIND_DRIFT_BOUND_M: f64 = 0.15;

    fn hovering(position: Vector3<f64>) -> Quadrotor {
        Quadrotor::new(QuadrotorParams::default(), position).unwrap()
    }

    fn tilt(q: &UnitQuaternion<f64>) -> f64 {
        (q * Vector3::z()).z.clamp(-1.0, 1.0).acos()
    }

    /// Kinetic (translational + rotational) plus potential energy, J.
    fn mechanical_energy(s: &RigidBodyState, p: &QuadrotorParams) -> f64 {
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
        let mut state = RigidBodyState::at_rest(Vector3::zeros(), 0.0);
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
        let mut state = RigidBodyState::at_rest(Vector3::zeros(), 0.0);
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
        let mut state = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 100.0), 0.0);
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
        // A velocity-mode autopilot does not return (it holds velocity, not
        // position), but the disturbance observer cancels the drag before
        // the vehicle has drifted far: 0.12 m (the PI integral it replaced
        // let it drift by the drag over K_i, 0.595 m).
        assert!(max_drift < WIND_DRIFT_BOUND_M, "blown {max_drift} m");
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
