//! Render synthetic runs and check the PNGs that come out.

use crate::figure::{self, Png};
use crate::plot::{
    PlotError, PlotInput, SEPARATION_SIZE, TOP_SIZE, VELOCITY_SIZE, demo::synthetic_run, render,
    tracking_size,
};
use std::path::Path;

fn decode(path: &Path) -> Png {
    figure::decode(path).unwrap()
}

/// More than a few colours and no colour covering almost everything.
fn assert_non_trivial(name: &str, png: &Png) {
    let top = png.commonest_share();
    assert!(png.colours() > 3, "{name}: only {} colours", png.colours());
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
        if i % 2 == 0 {
            row.row.x = f64::NAN;
        } else {
            row.row.y = f64::NAN;
        }
        [row.row.vx, row.row.vy, row.row.vz] = [f64::INFINITY; 3];
        row.row.tracking_error = f64::NAN;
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
        r.row.tracking_error = if r.role == Role::Follower { 0.0 } else { 0.3 };
    }
    assert_eq!(tracked_role(&Prepared::new(&input)), Role::Leader);
    render_and_check(&input, 2);
}
