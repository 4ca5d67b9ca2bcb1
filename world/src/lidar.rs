//! Two planar scanners per vehicle against the obstacles and the other
//! vehicles (a real LiDAR sees its neighbours); listing A.3's geometry,
//! docs/algorithms.md §1.
//!
//! Beams are horizontal, so a scan is cast in the scene's cross-section at
//! the scanner's height (`crate::section`): each shape in range is cast
//! only for the beams inside its angular span, instead of every beam
//! against every shape. [`Lidar::scan_3d`] is the same scan cast with
//! parry3d in 3-D: the reference the tests hold the planar scan to.

use model::scenario::LidarSpec;
use nalgebra::{Vector2, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::Ball;
use shared::msg::{MAX_BEAMS, SCANNERS};
use std::f64::consts::{PI, TAU};

use crate::scene::{Scene, vec};
use crate::section::disc;

/// What a scan looks at: the scene and the other vehicles (spheres of
/// `radius` at their centres) from a body at `position` with `yaw`.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub scene: &'a Scene,
    pub position: Vector3<f64>,
    pub yaw: f64,
    pub others: &'a [Vector3<f64>],
    pub radius: f64,
}

/// Scanner geometry.
#[derive(Debug, Clone)]
pub struct Lidar {
    beams: usize,
    fov: f64,
    max_range: f32,
    offset: f64,
    /// Angular step between beams, rad.
    step: f64,
    /// (cos, sin) of beam k's angle from the first beam: one sincos per
    /// scan instead of one per beam.
    fan: Vec<(f64, f64)>,
}

impl Lidar {
    pub fn new(spec: &LidarSpec) -> Self {
        let beams = spec.beams as usize;
        let fov = spec.fov_deg.to_radians();
        let step = fov / beams as f64;
        Self {
            beams,
            fov,
            max_range: spec.max_range as f32,
            offset: spec.offset,
            step,
            fan: (0..beams)
                .map(|k| (k as f64 * step).sin_cos())
                .map(|(s, c)| (c, s))
                .collect(),
        }
    }

    pub fn beams(&self) -> usize {
        self.beams
    }

    pub fn max_range(&self) -> f32 {
        self.max_range
    }

    /// Origin and first-beam angle of scanner `s` on a body at `p` with yaw
    /// `yaw`: scanner 1 at +offset facing forward (first beam at yaw − 2π/3
    /// for 240°), scanner 2 at −offset facing back (first beam at yaw + π/3).
    fn mount(&self, s: usize, p: &Vector3<f64>, yaw: f64) -> (Vector3<f64>, f64) {
        let (sign, facing) = if s == 0 { (1.0, 0.0) } else { (-1.0, PI) };
        let origin = p + sign * self.offset * Vector3::new(yaw.cos(), yaw.sin(), 0.0);
        (origin, yaw + facing - self.fov / 2.0)
    }

    /// Beam k's direction for a scanner whose first beam is at `first`
    /// = (cos, sin): beam k at first + k·fov/beams, evenly over the field
    /// of view as listing A.3 casts them.
    fn direction(&self, first: (f64, f64), k: usize) -> Vector2<f64> {
        let ((c0, s0), (c, s)) = (first, self.fan[k]);
        Vector2::new(c0 * c - s0 * s, s0 * c + c0 * s)
    }

    /// Indices of the beams whose angle lies in `[lo, hi]` (absolute, rad),
    /// one beam of margin each side: the exact cast decides the edges.
    fn beams_within(&self, first: f64, lo: f64, hi: f64) -> impl Iterator<Item = usize> + '_ {
        let from = (lo - first).rem_euclid(TAU);
        let to = from + (hi - lo);
        // The span may wrap past the first beam's angle + 2π.
        [0.0, -TAU].into_iter().flat_map(move |wrap| {
            let a = ((from + wrap) / self.step).floor() - 1.0;
            let b = ((to + wrap) / self.step).ceil() + 1.0;
            let a = a.max(0.0) as usize;
            let b = (b.min(self.beams as f64 - 1.0)).max(-1.0);
            a..(b + 1.0) as usize
        })
    }

    /// Scans `view` into `out` (max range = no hit).
    pub fn scan(&self, view: &View, out: &mut [[f32; MAX_BEAMS]; SCANNERS]) {
        let View {
            scene,
            position: p,
            yaw,
            others,
            radius,
        } = *view;
        let max = self.max_range as f64;
        for (s, ranges) in out.iter_mut().enumerate() {
            let ranges = &mut ranges[..self.beams];
            ranges.fill(self.max_range);
            let (origin, first) = self.mount(s, &p, yaw);
            let o = origin.xy();
            let (s0, c0) = first.sin_cos();
            let shapes = scene
                .footprints()
                .iter()
                .filter_map(|f| f.at(origin.z))
                .chain(others.iter().filter_map(|q| disc(q, radius, origin.z)))
                .map(|shape| (shape.distance(&o), shape))
                .filter(|(d, _)| *d <= max);
            for (distance, shape) in shapes {
                if distance == 0.0 {
                    ranges.fill(0.0); // inside a solid: every beam at 0
                    break;
                }
                let (lo, hi) = shape.angular_span(&o);
                for k in self.beams_within(first, lo, hi) {
                    let hit = shape.cast(&o, &self.direction((c0, s0), k));
                    if let Some(t) = hit.filter(|t| *t <= max) {
                        ranges[k] = ranges[k].min(t as f32);
                    }
                }
            }
        }
    }

    /// The same scan cast with parry3d against the 3-D shapes: spheres for
    /// the vehicles, the scene's compound (with its BVH) for the boxes. The
    /// reference for [`Lidar::scan`]'s tests and the bench's comparison.
    pub fn scan_3d(&self, view: &View, out: &mut [[f32; MAX_BEAMS]; SCANNERS]) {
        let radius = view.radius;
        let ball = Ball::new(radius as f32);
        for (s, ranges) in out.iter_mut().enumerate() {
            let (origin, first) = self.mount(s, &view.position, view.yaw);
            let near: Vec<Pose> = view
                .others
                .iter()
                .filter(|q| {
                    (q.z - origin.z).abs() < radius
                        && (*q - origin).norm() < self.max_range as f64 + radius
                })
                .map(|q| Pose::from_translation(vec(q)))
                .collect();
            let o = vec(&origin);
            for (k, r) in ranges.iter_mut().take(self.beams).enumerate() {
                let a = first + k as f64 * self.step; // listing A.3: evenly spaced beams
                let ray = Ray::new(o, Vector::new(a.cos() as f32, a.sin() as f32, 0.0));
                *r = near
                    .iter()
                    .filter_map(|pose| ball.cast_ray(pose, &ray, self.max_range, true))
                    .chain(view.scene.cast(&ray, self.max_range))
                    .fold(self.max_range, f32::min);
            }
        }
    }
}

/// Adds white Gaussian range noise of `std` (m) to every return in `ranges`
/// that hit something (below `max_range`): the optional noise source of a
/// scan, applied after the geometry. A no-hit stays exactly `max_range`; a
/// hit stays a hit, within `[0, max_range)`.
pub fn add_range_noise(ranges: &mut [f32], max_range: f32, std: f32, rng: &mut impl rand::Rng) {
    let below_max = f32::from_bits(max_range.to_bits() - 1);
    for r in ranges.iter_mut().filter(|r| **r < max_range) {
        let noisy = *r + std * crate::environment::standard_normal(rng) as f32;
        *r = noisy.clamp(0.0, below_max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::scenario::ObstacleSpec;

    #[test]
    fn range_noise_spreads_hits_and_leaves_no_hits_alone() {
        use rand::SeedableRng;
        let mut ranges = vec![4.0f32; 20_000];
        for r in ranges.iter_mut().step_by(2) {
            *r = 2.0;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        add_range_noise(&mut ranges, 4.0, 0.02, &mut rng);
        let hits: Vec<f64> = ranges.iter().step_by(2).map(|&r| r as f64).collect();
        assert!(ranges.iter().skip(1).step_by(2).all(|&r| r == 4.0));
        let n = hits.len() as f64;
        let mean = hits.iter().sum::<f64>() / n;
        let std = (hits.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!((mean - 2.0).abs() < 0.001, "mean {mean}");
        assert!((std / 0.02 - 1.0).abs() < 0.03, "std {std}");
        // Near the ends a hit stays a hit.
        let mut edge = [0.001f32, 3.999];
        add_range_noise(&mut edge, 4.0, 0.5, &mut rng);
        assert!(edge.iter().all(|&r| (0.0..4.0).contains(&r)), "{edge:?}");
    }

    fn lidar() -> Lidar {
        Lidar::new(&LidarSpec::default())
    }

    fn scan(scene: &Scene, others: &[Vector3<f64>]) -> Box<[[f32; MAX_BEAMS]; SCANNERS]> {
        let mut out = Box::new([[0.0; MAX_BEAMS]; SCANNERS]);
        let view = View {
            scene,
            position: Vector3::new(0.0, 0.0, 2.0),
            yaw: 0.0,
            others,
            radius: 0.15,
        };
        lidar().scan(&view, &mut out);
        out
    }

    #[test]
    fn empty_world_returns_max_range_everywhere() {
        let out = scan(&Scene::new(&[]), &[]);
        assert!(out.iter().all(|s| s[..684].iter().all(|&r| r == 4.0)));
    }

    #[test]
    fn wall_ahead_is_seen_by_the_forward_scanner_at_the_right_range() {
        let scene = Scene::new(&[ObstacleSpec {
            min: [2.0, -5.0, 0.0],
            max: [3.0, 5.0, 4.0],
            yaw_deg: 0.0,
        }]);
        let out = scan(&scene, &[]);
        // Beam 342 of scanner 1 points along +x: first = −120°, step 240°/684.
        let straight = out[0][342];
        assert!((straight - 1.9).abs() < 1e-4, "{straight}"); // 2.0 − 0.1 offset
        // Scanner 2's middle beam points backwards: nothing there.
        assert_eq!(out[1][342], 4.0);
    }

    /// A random scene around the origin: yawed boxes of any height and
    /// vehicles near the scan plane (some cut it, some do not).
    fn random_scene(rng: &mut impl rand::Rng) -> (Scene, Vec<Vector3<f64>>) {
        let boxes: Vec<ObstacleSpec> = (0..rng.random_range(0..6))
            .map(|_| {
                let (x, y) = (rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0));
                let (w, d) = (rng.random_range(0.1..2.0), rng.random_range(0.1..2.0));
                ObstacleSpec {
                    min: [x - w, y - d, 0.0],
                    max: [x + w, y + d, rng.random_range(1.0..4.0)],
                    yaw_deg: rng.random_range(-180.0..180.0),
                }
            })
            .collect();
        let others = (0..rng.random_range(0..10))
            .map(|_| {
                Vector3::new(
                    rng.random_range(-4.0..4.0),
                    rng.random_range(-4.0..4.0),
                    2.0 + rng.random_range(-0.25..0.25),
                )
            })
            .collect();
        (Scene::new(&boxes), others)
    }

    /// The planar scan gives parry3d's 3-D answer beam for beam: the same
    /// hits, and the same ranges to 0.1 mm but for the odd beam grazing a
    /// disc, where parry3d's f32 direction moves the range (never by 1 cm).
    #[test]
    fn planar_scan_matches_parry3d_ray_casts() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let lidar = lidar();
        let (mut fast, mut reference) = (scan(&Scene::new(&[]), &[]), scan(&Scene::new(&[]), &[]));
        let (mut beams, mut hits, mut off, mut worst) = (0, 0, 0, 0.0f32);
        for case in 0..300 {
            let (scene, others) = random_scene(&mut rng);
            let p = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                2.0,
            );
            let yaw = rng.random_range(-PI..PI);
            let view = View {
                scene: &scene,
                position: p,
                yaw,
                others: &others,
                radius: 0.15,
            };
            lidar.scan(&view, &mut fast);
            lidar.scan_3d(&view, &mut reference);
            for s in 0..SCANNERS {
                for k in 0..lidar.beams() {
                    let (a, b) = (fast[s][k], reference[s][k]);
                    assert_eq!(
                        a < 4.0,
                        b < 4.0,
                        "case {case} scanner {s} beam {k}: {a} vs {b}"
                    );
                    beams += 1;
                    hits += (b < 4.0) as usize;
                    off += ((a - b).abs() > 1e-4) as usize;
                    worst = worst.max((a - b).abs());
                }
            }
        }
        eprintln!("{beams} beams, {hits} hits, {off} off by > 0.1 mm, worst {worst} m");
        // Only beams grazing a disc may differ by more than 0.1 mm: there the
        // range is sensitive to parry3d's f32 rounding of the direction.
        assert!(
            off * 10_000 < beams,
            "{off} of {beams} beams off by > 0.1 mm"
        );
        assert!(worst < 0.01, "{worst} m");
        // The cases really exercise hits, misses and both kinds of shape.
        assert!(
            hits > beams / 5 && hits < beams * 4 / 5,
            "{hits} of {beams}"
        );
    }

    #[test]
    fn a_neighbour_in_the_scan_plane_is_seen_and_one_above_it_is_not() {
        let beside = scan(&Scene::new(&[]), &[Vector3::new(0.0, 1.0, 2.0)]);
        assert!(beside[0][..684].iter().any(|&r| r < 1.0));
        let above = scan(&Scene::new(&[]), &[Vector3::new(0.0, 1.0, 2.3)]);
        assert!(above.iter().all(|s| s[..684].iter().all(|&r| r == 4.0)));
    }
}
