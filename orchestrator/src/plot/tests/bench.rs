//! Not a timed test: `cargo test --release -p swarmpass-orchestrator --
//! --ignored --nocapture plot_bench` renders a 5,000-step, 8-vehicle run
//! (40,000 rows) five times and prints the times (issue 8: under 2 s).

use std::time::Instant;

use crate::plot::{demo::synthetic_run, render};

#[test]
#[ignore = "benchmark: run with --release --ignored --nocapture"]
fn plot_bench_5000_steps() {
    let input = synthetic_run(8, 5_000, false);
    let dir = tempfile::tempdir().unwrap();
    let keep = std::env::var_os("PLOT_BENCH_OUT");
    let out = keep.as_deref().map_or(dir.path(), std::path::Path::new);
    let mut best = f64::INFINITY;
    for run in 1..=5 {
        let t0 = Instant::now();
        render(&input, out).expect("render");
        let secs = t0.elapsed().as_secs_f64();
        best = best.min(secs);
        println!("run {run}: {:.0} ms", secs * 1e3);
    }
    println!(
        "plot_bench: {} rows, best of 5: {:.0} ms for 4 figures into {}",
        input.rows.len(),
        best * 1e3,
        out.display()
    );
    assert!(best < 2.0, "plotting 5,000 steps took {best:.2} s");
}
