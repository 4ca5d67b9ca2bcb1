//! `top.png` true to the scene: obstacles turned by their yaw, the swarm's
//! outline round the vehicles still flying.

use crate::figure::{self, Png};
use crate::plot::style::OBSTACLE_FILL;
use crate::plot::{Obstacle, PlotInput, demo::synthetic_run, render};

fn top_png(input: &PlotInput) -> Png {
    let dir = tempfile::tempdir().unwrap();
    render(input, dir.path()).expect("render");
    figure::decode(&dir.path().join("top.png")).unwrap()
}

fn is(png: &Png, x: u32, y: u32, c: [u8; 3]) -> bool {
    png.pixels[(y * png.width + x) as usize] == c
}

/// The largest 4-connected region of colour `c`: its pixel count and its
/// bounding box's area.
fn largest_region(png: &Png, c: [u8; 3]) -> (usize, usize) {
    let mut seen = vec![false; png.pixels.len()];
    let mut best = (0, 0);
    for start in 0..png.pixels.len() {
        if seen[start] || png.pixels[start] != c {
            continue;
        }
        let (mut stack, mut count) = (vec![start], 0);
        let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
        seen[start] = true;
        while let Some(i) = stack.pop() {
            count += 1;
            let (x, y) = (i as u32 % png.width, i as u32 / png.width);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            let near = [
                (x.wrapping_sub(1), y),
                (x + 1, y),
                (x, y.wrapping_sub(1)),
                (x, y + 1),
            ];
            for (nx, ny) in near {
                if nx < png.width && ny < png.height && is(png, nx, ny, c) {
                    let j = (ny * png.width + nx) as usize;
                    if !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if count > best.0 {
            best = (count, ((x1 - x0 + 1) * (y1 - y0 + 1)) as usize);
        }
    }
    best
}

#[test]
fn a_yawed_box_is_drawn_turned() {
    // A long thin box turned 45°, away from the paths: drawn turned it
    // fills about a fifth of its bounding box; drawn axis-aligned (or as
    // the box round its footprint), all of it.
    let mut input = synthetic_run(3, 200, false);
    let c = [35.0, 25.0];
    input.obstacles = vec![Obstacle {
        min: [c[0] - 6.0, c[1] - 0.5, 0.0],
        max: [c[0] + 6.0, c[1] + 0.5, 6.0],
        yaw_deg: 45.0,
    }];
    let fill = |input: &PlotInput| {
        let (count, bbox) = largest_region(
            &top_png(input),
            [OBSTACLE_FILL.0, OBSTACLE_FILL.1, OBSTACLE_FILL.2],
        );
        count as f64 / bbox as f64
    };
    let turned = fill(&input);
    assert!(
        turned < 0.4,
        "the box fills {turned:.2} of its bounding box"
    );
    input.obstacles[0].yaw_deg = 0.0;
    let straight = fill(&input);
    assert!(straight > 0.8, "unturned, it fills {straight:.2}");
}

#[test]
fn the_outline_leaves_out_a_vehicle_that_stopped_flying() {
    // Vehicle 5 is lost at 85 % of the run; its body stays, 20 m off the
    // swarm's way, while the swarm flies on.
    let mut input = synthetic_run(6, 400, false);
    let (lost, at) = input.gone.iter().next().map(|(&i, &s)| (i, s)).unwrap();
    let mut last = input.rows.iter().rfind(|r| r.id == lost).unwrap().clone();
    last.row.y -= 20.0;
    let end = input.rows.iter().map(|r| r.step).max().unwrap();
    for step in at..=end {
        let mut r = last.clone();
        r.row.step = step;
        input.rows.push(r);
    }
    input.rows.sort_by_key(|r| (r.step, r.id));
    // The outlines stretched 20 m down to the body at k = 340, 350 and 399
    // (and the body's dots): over a thousand pixels.
    let living = top_png(&input);
    input.gone.clear();
    let with_body = top_png(&input);
    let differ = living
        .pixels
        .iter()
        .zip(&with_body.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert!(differ > 1000, "only {differ} pixels differ");
}
