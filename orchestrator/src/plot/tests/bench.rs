//! Not a timed test: `cargo test --release -p swarmpass-orchestrator --
//! --ignored --nocapture plot_bench` renders a 5,000-step, 8-vehicle run
//! (40,000 rows): reads its trace.csv and draws the four figures, five
//! times, and prints the times (under 2 s).

use std::time::Instant;

use crate::plot::trace::write_trace_csv;
use crate::plot::{Role, demo::synthetic_run, read_trace_csv, render};

#[test]
#[ignore = "benchmark: run with --release --ignored --nocapture"]
fn plot_bench_5000_steps() {
    let input = synthetic_run(8, 5_000, false);
    let dir = tempfile::tempdir().unwrap();
    let keep = std::env::var_os("PLOT_BENCH_OUT");
    let out = keep.as_deref().map_or(dir.path(), std::path::Path::new);
    let trace = dir.path().join("trace.csv");
    write_trace_csv(&trace, &input.rows).unwrap();
    let mut best = f64::INFINITY;
    for run in 1..=5 {
        let t0 = Instant::now();
        let rows = read_trace_csv(&trace, &|_, _| Role::Follower).expect("read");
        let read = t0.elapsed().as_secs_f64();
        assert_eq!(rows.len(), input.rows.len());
        render(&input, out).expect("render");
        let secs = t0.elapsed().as_secs_f64();
        best = best.min(secs);
        println!(
            "run {run}: {:.0} ms (reading trace.csv {:.0} ms)",
            secs * 1e3,
            read * 1e3
        );
    }
    println!(
        "plot_bench: {} rows, best of 5: {:.0} ms for 4 figures into {}",
        input.rows.len(),
        best * 1e3,
        out.display()
    );
    assert!(best < 2.0, "plotting 5,000 steps took {best:.2} s");
}
