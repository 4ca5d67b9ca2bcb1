//! `top.png` true to the scene: obstacles turned by their yaw, the swarm's
//! outline round the vehicles still flying.

use crate::figure::{self, Png};
use crate::plot::style::{HULL, OBSTACLE_FILL};
use crate::plot::{Obstacle, PlotInput, Role, demo::synthetic_run, render};

fn top_png(input: &PlotInput) -> Png {
    let dir = tempfile::tempdir().unwrap();
    render(input, dir.path()).expect("render");
    figure::decode(&dir.path().join("top.png")).unwrap()
}

fn is(png: &Png, x: u32, y: u32, c: [u8; 3]) -> bool {
    png.pixels[(y * png.width + x) as usize] == c
}

/// A 4-connected region of one colour: its pixel count and bounding box
/// (x0, y0, x1, y1), inclusive.
struct Region {
    count: usize,
    bbox: (u32, u32, u32, u32),
}

impl Region {
    fn area(&self) -> usize {
        let (x0, y0, x1, y1) = self.bbox;
        ((x1 - x0 + 1) * (y1 - y0 + 1)) as usize
    }

    fn centre(&self) -> (f64, f64) {
        let (x0, y0, x1, y1) = self.bbox;
        (0.5 * f64::from(x0 + x1), 0.5 * f64::from(y0 + y1))
    }
}

/// Every 4-connected region of colour `c`, largest first.
fn regions(png: &Png, c: [u8; 3]) -> Vec<Region> {
    let mut seen = vec![false; png.pixels.len()];
    let mut out = Vec::new();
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
        out.push(Region {
            count,
            bbox: (x0, y0, x1, y1),
        });
    }
    out.sort_by_key(|r| std::cmp::Reverse(r.count));
    out
}

fn largest_region(png: &Png, c: [u8; 3]) -> (usize, usize) {
    regions(png, c)
        .first()
        .map_or((0, 0), |r| (r.count, r.area()))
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

/// World x-y to image pixels, read off two boxes drawn where the input
/// puts them (their fills' centres).
struct PixelMap {
    origin: ([f64; 2], (f64, f64)),
    scale: (f64, f64),
}

impl PixelMap {
    fn read(png: &Png, boxes: [[f64; 2]; 2]) -> Self {
        let fill = [OBSTACLE_FILL.0, OBSTACLE_FILL.1, OBSTACLE_FILL.2];
        let mut found: Vec<(f64, f64)> = regions(png, fill)
            .iter()
            .take(2)
            .map(Region::centre)
            .collect();
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (a, b) = (found[0], found[1]);
        let ([ax, ay], [bx, by]) = (boxes[0], boxes[1]);
        Self {
            origin: (boxes[0], a),
            scale: ((b.0 - a.0) / (bx - ax), (b.1 - a.1) / (by - ay)),
        }
    }

    fn px(&self, x: f64, y: f64) -> (u32, u32) {
        let ([wx, wy], (px, py)) = self.origin;
        let (sx, sy) = self.scale;
        (
            (px + (x - wx) * sx).round() as u32,
            (py + (y - wy) * sy).round() as u32,
        )
    }
}

/// Whether a pixel within two of `at` has colour `c`, give or take the
/// blending of the outlines drawn over one another.
fn near(png: &Png, at: (u32, u32), c: [u8; 3]) -> bool {
    let like = |p: [u8; 3]| (0..3).all(|k| p[k].abs_diff(c[k]) <= 12);
    (at.0 - 2..=at.0 + 2)
        .any(|x| (at.1 - 2..=at.1 + 2).any(|y| like(png.pixels[(y * png.width + x) as usize])))
}

/// Points `t` of the way from `a` to `b`, for `t` in `range`, 20 of them.
fn along(a: [f64; 2], b: [f64; 2], range: (f64, f64)) -> Vec<[f64; 2]> {
    (0..20)
        .map(|k| range.0 + (range.1 - range.0) * f64::from(k) / 19.0)
        .map(|t| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
        .collect()
}

/// 100 steps of vehicles standing still at `living`, and one more inside
/// them until step 30, when it is lost and its body lies at `body`; the
/// two boxes for [`PixelMap`] centred at `boxes`; no events, no goals.
fn lost_body_run(living: &[[f64; 2]], body: [f64; 2], boxes: [[f64; 2]; 2]) -> PlotInput {
    let mut input = synthetic_run(living.len() + 1, 100, false);
    input.events.clear();
    input.goals.clear();
    input.obstacles = boxes
        .iter()
        .map(|&[x, y]| Obstacle {
            min: [x - 1.0, y - 1.0, 0.0],
            max: [x + 1.0, y + 1.0, 4.0],
            yaw_deg: 0.0,
        })
        .collect();
    let lost = living.len() as u32;
    input.gone = [(lost, 30)].into_iter().collect();
    let n = living.len() as f64;
    let inside = [0, 1].map(|k| living.iter().map(|p| p[k]).sum::<f64>() / n);
    let template = input.rows[0].clone();
    input.rows = (0..100u64)
        .flat_map(|k| {
            let last = if k < 30 { inside } else { body };
            let all: Vec<[f64; 2]> = living.iter().copied().chain([last]).collect();
            all.into_iter()
                .enumerate()
                .map(move |(id, [x, y])| (k, id as u32, x, y))
        })
        .map(|(k, id, x, y)| {
            let mut s = template.clone();
            (s.row.step, s.row.t, s.row.id, s.row.x, s.row.y) = (k, k as f64 * 0.1, id, x, y);
            (s.row.vx, s.row.vy, s.row.vz) = (0.0, 0.0, 0.0);
            s.role = if id == 0 {
                Role::Leader
            } else {
                Role::Follower
            };
            s.row.attribute = u32::from(id == 0);
            s
        })
        .collect();
    input
}

#[test]
fn the_outline_is_the_hull_of_the_living_vehicles() {
    // Four vehicles hold a quadrilateral A B C D; a fifth sits inside it
    // until step 30, when it is lost and its body lies at P, far off.
    let (a, b, c, d, p) = (
        [0.0, 0.0],
        [4.0, 1.0],
        [3.0, 4.0],
        [-1.0, 3.0],
        [14.0, -6.0],
    );
    let boxes = [[-6.0, -9.0], [19.0, 9.0]];
    let png = top_png(&lost_body_run(&[a, b, c, d], p, boxes));
    let map = PixelMap::read(&png, boxes);
    let hull = [HULL.0, HULL.1, HULL.2];
    // Every edge of A B C D is drawn (away from the corners' dots)...
    for (from, to) in [(a, b), (b, c), (c, d), (d, a)] {
        for q in along(from, to, (0.25, 0.75)) {
            assert!(near(&png, map.px(q[0], q[1]), hull), "no outline at {q:?}");
        }
    }
    // ... and none of the hull with the body at P: A-P, P-C.
    for (from, to) in [(a, p), (p, c)] {
        let drawn: Vec<_> = along(from, to, (0.35, 0.85))
            .into_iter()
            .filter(|q| near(&png, map.px(q[0], q[1]), hull))
            .collect();
        assert!(
            drawn.is_empty(),
            "outline through the body's corner at {drawn:?}"
        );
    }
}
