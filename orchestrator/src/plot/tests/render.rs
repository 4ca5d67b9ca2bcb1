//! Render synthetic runs and check the PNGs that come out.

use crate::plot::{
    PlotError, PlotInput, SEPARATION_SIZE, TOP_SIZE, VELOCITY_SIZE, demo::synthetic_run, render,
    tracking_size,
};
use std::collections::HashMap;
use std::path::Path;

/// A decoded figure. `tests/flight_record.rs` has its own copy: that crate
/// cannot see this binary crate's code, and this one should not depend on
/// the end-to-end test package; keep the two alike.
struct Png {
    width: u32,
    height: u32,
    pixels: Vec<[u8; 3]>,
}

fn decode(path: &Path) -> Png {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(file).read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    let channels = info.color_type.samples();
    assert!(
        channels >= 3,
        "{}: colour type {:?}",
        path.display(),
        info.color_type
    );
    let pixels = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Png {
        width: info.width,
        height: info.height,
        pixels,
    }
}

/// More than a few colours and no colour covering almost everything.
fn assert_non_trivial(name: &str, png: &Png) {
    let mut counts: HashMap<[u8; 3], usize> = HashMap::new();
    for p in &png.pixels {
        *counts.entry(*p).or_default() += 1;
    }
    let top = counts.values().max().copied().unwrap_or(0) as f64 / png.pixels.len() as f64;
    assert!(counts.len() > 3, "{name}: only {} colours", counts.len());
    assert!(
        top < 0.95,
        "{name}: one colour covers {:.1}% of the image",
        top * 100.0
    );
}

fn render_and_check(input: &PlotInput, followers: usize) {
    let dir = tempfile::tempdir().unwrap();
    let paths = render(input, dir.path()).expect("render");
    let expected = [
        ("top.png", TOP_SIZE),
        ("tracking_error.png", tracking_size(followers)),
        ("leader_velocity.png", VELOCITY_SIZE),
        ("separation.png", SEPARATION_SIZE),
    ];
    assert_eq!(paths.len(), expected.len());
    for ((name, size), path) in expected.iter().zip(&paths) {
        assert_eq!(path, &dir.path().join(name));
        let png = decode(path);
        assert_eq!((png.width, png.height), *size, "{name}");
        assert_non_trivial(name, &png);
    }
}

#[test]
fn five_vehicles_past_two_boxes() {
    let input = synthetic_run(5, 600, false);
    assert_eq!(input.obstacles.len(), 2);
    assert!(input.events.iter().any(|e| e.kind == "formation_change"));
    render_and_check(&input, 5);
}

#[test]
fn containment_run_with_virtual_leader() {
    let input = synthetic_run(4, 300, true);
    assert!(input.rows.iter().any(|r| r.id == u32::MAX));
    render_and_check(&input, 4);
}

#[test]
fn sparse_run_without_obstacles_goals_or_events() {
    let mut input = synthetic_run(1, 2, false);
    input.obstacles.clear();
    input.goals.clear();
    input.events.clear();
    input.collision_radius = f64::NAN;
    let dir = tempfile::tempdir().unwrap();
    let paths = render(&input, &dir.path().join("nested/out")).expect("render");
    for path in paths {
        let png = decode(&path);
        assert!(png.width > 0 && png.height > 0);
    }
}

#[test]
fn many_followers_get_a_taller_grid() {
    assert_eq!(tracking_size(4), (1600, 1000));
    assert!(tracking_size(40).1 > 1000);
    let input = synthetic_run(20, 120, false);
    render_and_check(&input, 20);
}

#[test]
fn empty_input_is_an_error() {
    let mut input = synthetic_run(2, 10, false);
    input.rows.clear();
    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(render(&input, dir.path()), Err(PlotError::Empty)));
}

#[test]
fn non_finite_values_do_not_break_rendering() {
    let mut input = synthetic_run(5, 200, false);
    for (i, row) in input
        .rows
        .iter_mut()
        .enumerate()
        .filter(|(i, _)| i % 37 == 0)
    {
        row.pos[i % 2] = f64::NAN;
        row.vel = [f64::INFINITY; 3];
        row.tracking_error = f64::NAN;
    }
    render_and_check(&input, 5);
}

#[test]
fn leaders_get_the_panels_when_only_leaders_report_an_error() {
    use crate::plot::{Role, data::Prepared, tracking::tracked_role};
    let mut input = synthetic_run(5, 120, false);
    assert_eq!(tracked_role(&Prepared::new(&input)), Role::Follower);
    // Containment: followers carry 0, leaders their formation error.
    for r in &mut input.rows {
        r.tracking_error = if r.role == Role::Follower { 0.0 } else { 0.3 };
    }
    assert_eq!(tracked_role(&Prepared::new(&input)), Role::Leader);
    render_and_check(&input, 2);
}
