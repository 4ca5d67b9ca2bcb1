//! The autopilot against the air: a steady wind while flying, a gust step,
//! and a command it cannot reach (no wind-up).

use nalgebra::Vector3;

use super::{GRAVITY, Quadrotor, QuadrotorParams};
use crate::dynamics::External;

/// World step of a lock-step flight, s (the containment scenarios' `dt`).
const STEP: f64 = 0.2;
/// Velocity error allowed once settled in a steady 2 m/s wind, m/s.
const STEADY_WIND_ERROR_BOUND: f64 = 1e-3;
/// Largest velocity error a 0.7 m/s gust step may cause, m/s.
const GUST_ERROR_BOUND: f64 = 0.08;

fn hovering() -> Quadrotor {
    Quadrotor::new(QuadrotorParams::default(), Vector3::new(0.0, 0.0, 2.0)).unwrap()
}

fn air(wind: Vector3<f64>) -> External {
    External {
        force: Vector3::zeros(),
        wind,
    }
}

/// Largest velocity error over `steps` world steps of `setpoint` in `wind`.
fn worst_error(q: &mut Quadrotor, setpoint: Vector3<f64>, wind: Vector3<f64>, steps: usize) -> f64 {
    (0..steps)
        .map(|_| {
            q.step(&setpoint, &air(wind), STEP);
            (q.velocity() - setpoint).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn steady_wind_while_flying_leaves_no_velocity_error() {
    // 2 m/s across the track while flying 0.5 m/s along it, then against
    // it: the drag on the air-relative velocity changes with each command,
    // the observer takes it up.
    let wind = Vector3::new(0.0, 2.0, 0.0);
    let mut q = hovering();
    for setpoint in [Vector3::new(0.5, 0.0, 0.0), Vector3::new(0.0, -0.5, 0.0)] {
        worst_error(&mut q, setpoint, wind, 15); // 3 s to settle
        let settled = worst_error(&mut q, setpoint, wind, 25);
        println!("{setpoint:?}: settled error {settled:.2e} m/s");
        assert!(settled < STEADY_WIND_ERROR_BOUND, "{settled} m/s");
    }
    let expected = QuadrotorParams::default().drag_coefficients.y * 2.5 / 0.5;
    let d = q.controller.disturbance();
    // The drag of the air-relative 2.5 m/s, to within what the tilt
    // mixes in from the body's other axes.
    assert!(
        (d.y / expected - 1.0).abs() < 0.02,
        "estimate {d:?}, drag {expected}"
    );
}

#[test]
fn a_gust_step_is_rejected() {
    // Hovering in 2 m/s, the wind jumps by 0.7 m/s (the strongest gust
    // the environment's range allows, as a step: worse than any
    // Gauss-Markov gust of the same size).
    let base = Vector3::new(2.0, 0.0, 0.0);
    let mut q = hovering();
    worst_error(&mut q, Vector3::zeros(), base, 20);
    let gust = base + Vector3::new(0.0, 0.7, 0.0);
    let peak = worst_error(&mut q, Vector3::zeros(), gust, 10);
    let after = worst_error(&mut q, Vector3::zeros(), gust, 10);
    println!("gust step: peak {peak:.3} m/s, then {after:.2e} m/s");
    assert!(peak < GUST_ERROR_BOUND, "peak {peak} m/s");
    assert!(after < STEADY_WIND_ERROR_BOUND, "{after} m/s");
}

#[test]
fn a_saturated_command_does_not_wind_up() {
    // 30 m/s is beyond the tilt limit's top speed (about 15 m/s): the
    // acceleration stays saturated for 10 s. Then 1 m/s: the vehicle must
    // come down to it as a fresh one would, without undershooting it by
    // an accumulated integral.
    let fast = Vector3::new(30.0, 0.0, 0.0);
    let mut q = hovering();
    worst_error(&mut q, fast, Vector3::zeros(), 50);
    assert!(q.velocity().x > 10.0, "{}", q.velocity().x);
    let slow = Vector3::new(1.0, 0.0, 0.0);
    let mut lowest = f64::INFINITY;
    for _ in 0..25 {
        q.step(&slow, &air(Vector3::zeros()), STEP);
        lowest = lowest.min(q.velocity().x);
    }
    println!(
        "after saturation: lowest {lowest:.3} m/s, ends {:.4}",
        q.velocity().x
    );
    assert!(lowest > 0.9, "undershot to {lowest} m/s");
    assert!((q.velocity().x - 1.0).abs() < 0.01, "{}", q.velocity().x);
    assert!(q.controller.disturbance().norm() < 0.5 * GRAVITY);
}
