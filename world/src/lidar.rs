//! Two planar scanners per vehicle, cast with parry3d against the obstacles
//! and the other vehicles (a real LiDAR sees its neighbours), SPEC §1.

use nalgebra::Vector3;
use parry3d::math::{Pose, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::Ball;
use shared::msg::{MAX_BEAMS, SCANNERS};
use shared::scenario::LidarSpec;
use std::f64::consts::PI;

use crate::scene::{Scene, vec};

/// Scanner geometry.
#[derive(Debug, Clone)]
pub struct Lidar {
    beams: usize,
    fov: f64,
    max_range: f32,
    offset: f64,
}

impl Lidar {
    pub fn new(spec: &LidarSpec) -> Self {
        Self {
            beams: spec.beams as usize,
            fov: spec.fov_deg.to_radians(),
            max_range: spec.max_range as f32,
            offset: spec.offset,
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

    /// Scans from a body at `p` with yaw `yaw` into `out` (max range = no hit).
    /// `others` are the other vehicles' centres, spheres of `radius`.
    pub fn scan(
        &self,
        scene: &Scene,
        p: &Vector3<f64>,
        yaw: f64,
        others: &[Vector3<f64>],
        radius: f64,
        out: &mut [[f32; MAX_BEAMS]; SCANNERS],
    ) {
        let ball = Ball::new(radius as f32);
        for (s, ranges) in out.iter_mut().enumerate() {
            let (origin, first) = self.mount(s, p, yaw);
            // Only vehicles that can be in range and cut the scan plane.
            let near: Vec<Pose> = others
                .iter()
                .filter(|q| {
                    (q.z - origin.z).abs() < radius
                        && (*q - origin).norm() < self.max_range as f64 + radius
                })
                .map(|q| Pose::from_translation(vec(q)))
                .collect();
            let o = vec(&origin);
            let step = self.fov / self.beams as f64;
            for (k, r) in ranges.iter_mut().take(self.beams).enumerate() {
                let a = first + k as f64 * step; // SPEC §1: beam k at first + k·fov/beams
                let ray = Ray::new(o, Vector::new(a.cos() as f32, a.sin() as f32, 0.0));
                let hit = near
                    .iter()
                    .filter_map(|pose| ball.cast_ray(pose, &ray, self.max_range, true))
                    .chain(scene.cast(&ray, self.max_range))
                    .fold(self.max_range, f32::min);
                *r = hit;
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
    use shared::scenario::ObstacleSpec;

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
        lidar().scan(
            scene,
            &Vector3::new(0.0, 0.0, 2.0),
            0.0,
            others,
            0.15,
            &mut out,
        );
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

    #[test]
    fn a_neighbour_in_the_scan_plane_is_seen_and_one_above_it_is_not() {
        let beside = scan(&Scene::new(&[]), &[Vector3::new(0.0, 1.0, 2.0)]);
        assert!(beside[0][..684].iter().any(|&r| r < 1.0));
        let above = scan(&Scene::new(&[]), &[Vector3::new(0.0, 1.0, 2.3)]);
        assert!(above.iter().all(|s| s[..684].iter().all(|&r| r == 4.0)));
    }
}
