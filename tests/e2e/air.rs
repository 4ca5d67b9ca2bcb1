//! The containment scenarios whose swarms squeeze closest, flown on
//! quadrotors in an ordinary outdoor breeze with gusts, downwash and
//! sensor noise (docs/algorithms.md §1 and §5, "in the air"): each
//! completes as in still air, with no collision, no vehicle's surface
//! within 0.20 m of a box, and in at most 1.3 times its calm step count.

use shared::outcome::Outcome;

use crate::quadrotor::{fly, scenario_text};

/// A 0.58 m/s breeze with 0.3 m/s gusts, the wake of vehicles above, and
/// 2 cm position, 5 cm/s velocity and 1 cm range noise.
const BREEZE: &str = "[environment]\nseed = 7\ndownwash = true\n\
                      wind = [0.5, 0.3, 0.0]\ngust_std_mps = 0.3\ngust_time_constant_s = 2.0\n\
                      position_noise_std_m = 0.02\nvelocity_noise_std_mps = 0.05\n\
                      range_noise_std_m = 0.01\n";

/// No vehicle's surface within this of a box, m.
const MIN_SURFACE_CLEARANCE: f64 = 0.20;
/// Two collision radii, m.
const CONTACT: f64 = 0.30;
/// Steps in the breeze at most this many times those in still air.
const SLOWDOWN_BOUND: f64 = 1.3;

fn steps(run: &crate::harness::Run) -> u64 {
    run.summary["steps"].as_u64().unwrap()
}

fn flies_through_the_breeze(file: &str) {
    let name = file
        .trim_start_matches("scenarios/")
        .trim_end_matches(".toml");
    let calm = fly(
        &format!("{name}-air-calm"),
        &scenario_text(file, "quadrotor", ""),
    );
    let windy = fly(
        &format!("{name}-air-breeze"),
        &scenario_text(file, "quadrotor", BREEZE),
    );
    let s = &windy.summary;
    let clearance = s["min_obstacle_clearance_m"].as_f64().unwrap();
    let separation = s["min_separation_m"].as_f64().unwrap();
    println!(
        "{name}: calm {} in {} steps; breeze {} in {} steps, min separation {separation:.3} m, \
         min surface clearance {clearance:.3} m",
        calm.outcome(),
        steps(&calm),
        windy.outcome(),
        steps(&windy)
    );
    assert_eq!(calm.outcome(), Outcome::Completed, "{}", calm.stderr());
    assert_eq!(windy.outcome(), Outcome::Completed, "{}", windy.stderr());
    assert_eq!(
        s["collisions"].as_array().unwrap().len(),
        0,
        "{}",
        s["collisions"]
    );
    assert!(separation > CONTACT, "{separation}");
    assert!(clearance >= MIN_SURFACE_CLEARANCE, "{clearance}");
    assert!(
        steps(&windy) as f64 <= SLOWDOWN_BOUND * steps(&calm) as f64,
        "{} steps in the breeze against {} calm",
        steps(&windy),
        steps(&calm)
    );
}

#[test]
fn containment_hexagon_flies_through_a_breeze_with_noise() {
    flies_through_the_breeze("scenarios/containment-hexagon.toml");
}

#[test]
fn containment_turn_flies_through_a_breeze_with_noise() {
    flies_through_the_breeze("scenarios/containment-turn.toml");
}
