//! The profiler drops nothing and changes nothing.

use crate::harness::up;
use shared::outcome::Outcome;

#[test]
fn latency_json_counts_every_message_and_profiling_leaves_the_trajectory_alone() {
    let plain = up("scenarios/los-follow.toml", "unprofiled", &[]);
    let profiled = up("scenarios/los-follow.toml", "profiled", &["--profile"]);
    assert_eq!(
        profiled.outcome(),
        Outcome::Completed,
        "{}",
        profiled.stderr()
    );
    let trace = |r: &crate::harness::Run| std::fs::read_to_string(r.dir.join("trace.csv")).unwrap();
    assert!(
        trace(&plain) == trace(&profiled),
        "profiling changed the trajectory"
    );

    let latency: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(profiled.dir.join("latency.json")).unwrap())
            .unwrap();
    // The world stops one step past the last recorded step (K), so steps
    // 0..=K+1 were flown: 5 agents, each hearing 4 neighbours.
    let steps = profiled.summary["steps"].as_u64().unwrap() + 2;
    let expected = [
        ("state", steps * 5),
        ("beacon", steps * 5 * 4),
        ("command", steps * 5),
        ("end_to_end", steps * 5),
        ("compute", steps * 5),
    ];
    for (hop, count) in expected {
        let h = &latency["hops"][hop];
        assert_eq!(h["count"].as_u64(), Some(count), "hop {hop}: {h}");
        for q in ["min_us", "p50_us", "p90_us", "p99_us", "p999_us", "max_us"] {
            assert!(h[q].as_f64().unwrap() > 0.0, "hop {hop} {q}");
        }
        assert!(h["p50_us"].as_f64() <= h["p99_us"].as_f64());
    }
    assert_eq!(latency["baseline"]["count"].as_u64(), Some(10_000));
}
