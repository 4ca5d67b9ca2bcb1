//! The soak draws no containment gap the swarm cannot pass: a swarm stuck
//! before a gap narrower than its smallest safe width (soak seed 2026, runs
//! 14, 16, 34, 55, 128, 131, 138, 166: "agent 0 gave up") tests nothing.

use model::containment::setup::ContainmentSetup;
use model::scenario::Scenario;
use orchestrator::soak::BASES;
use orchestrator::soak::scenario::{SoakSwarm, Variant, build};

#[test]
fn soak_containment_gaps_start_above_what_each_swarm_needs() {
    for (base, lo, _) in BASES.iter().filter(|b| b.0.starts_with("containment")) {
        let v = Variant {
            swarm: SoakSwarm::Bundled(base),
            vehicles: 0,
            gap_m: Some(*lo),
            heading_deg: 0.0,
        };
        let s = Scenario::parse(&build(&v, None).unwrap(), base).unwrap();
        assert_eq!(
            s.narrowest_gap_m().map(|g| (g * 1e6).round() / 1e6),
            Some(*lo)
        );
        let spec = s.containment.as_ref().unwrap();
        let setup = ContainmentSetup::new(spec, s.collision_radius).unwrap();
        let needed = setup.scaling.limits().needed_width_m();
        // The gap is measured to within a beam spacing at the LiDAR's range.
        let beam = s.lidar.max_range * s.lidar.fov_deg.to_radians() / f64::from(s.lidar.beams);
        assert!(
            *lo >= needed + beam,
            "{base}: the soak draws gaps from {lo} m, the swarm needs {needed:.3} m (+ {beam:.3})"
        );
    }
}
