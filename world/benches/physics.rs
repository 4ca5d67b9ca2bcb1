//! Physics throughput of the world: `cargo bench -p swarmpass-world --bench
//! physics` (release build). For 1, 8, 64 and 256 quadrotors it flies
//! `Sim::integrate` (RK4 at 1 kHz, autopilot, motor lag, drag; no agents,
//! no LiDAR) and reports
//!
//! * swarm steps/s: physics steps (1 ms of simulated time for every
//!   vehicle) per wall-clock second, and the real-time factor;
//! * vehicle steps/s: the same times the vehicle count;
//!
//! with the environment off and with downwash (O(n²), re-evaluated every
//! 10 ms) plus gusty wind on.

// Timing processes is this crate's job; it decides nothing (clippy.toml).
#![allow(clippy::disallowed_methods)]

use std::time::Instant;

use model::scenario::Scenario;
use world::sim::Sim;

/// A LOS scenario of `n` quadrotors on a 1 m grid at 2 m height.
fn scenario(n: usize, environment: &str) -> Scenario {
    let slots: Vec<String> = (2..=n)
        .map(|a| format!("{{ attribute = {a}, distance = {a}.0, yaw_deg = 180.0 }}"))
        .collect();
    let side = (n as f64).sqrt().ceil() as usize;
    let vehicles: String = (0..n)
        .map(|i| {
            format!(
                "[[vehicles]]\nposition = [{}.0, {}.0, 2.0]\n",
                i % side,
                i / side
            )
        })
        .collect();
    let formations = if n > 1 {
        format!(
            "[[formations]]\nname = \"spread\"\nslots = [{}]\n",
            slots.join(", ")
        )
    } else {
        String::new()
    };
    let text = format!(
        "name = \"bench\"\nmethod = \"los\"\ndt = 0.05\nspeed = 1.0\n\
         dynamics = \"quadrotor\"\ngoals = [[50.0, 0.0, 2.0]]\n\
         {formations}{vehicles}{environment}"
    );
    Scenario::parse(&text, "bench.toml").expect("bench scenario")
}

/// Physics steps per control period at the default 1 kHz and dt = 0.05 s.
const SUBSTEPS: f64 = 50.0;

fn run(n: usize, environment: &str, label: &str) {
    let mut sim = Sim::new(&scenario(n, environment)).expect("bench sim");
    for (i, v) in sim.vehicles.iter_mut().enumerate() {
        let a = i as f64 * 0.7;
        v.command = nalgebra::Vector3::new(a.cos(), a.sin(), 0.1 * a.sin());
    }
    sim.integrate(); // warm-up
    // Whole control periods until at least a second of wall time.
    let started = Instant::now();
    let mut periods = 0u64;
    while periods < 2 || started.elapsed().as_secs_f64() < 1.0 {
        sim.integrate();
        periods += 1;
    }
    let wall = started.elapsed().as_secs_f64();
    let swarm_steps = periods as f64 * SUBSTEPS / wall;
    println!(
        "{n:>4} vehicles, {label:<19}: {swarm_steps:>10.0} swarm steps/s, \
         {:>10.3e} vehicle steps/s, {:>7.2}x real time",
        swarm_steps * n as f64,
        swarm_steps / 1000.0,
    );
}

fn main() {
    let gusty = "[environment]\nseed = 1\ndownwash = true\nwind = [1.0, 0.0, 0.0]\n\
                 gust_std_mps = 0.5\n";
    for n in [1, 8, 64, 256] {
        run(n, "", "environment off");
        run(n, gusty, "downwash + gusts");
    }
}
