//! Chokepoint detection and scaling (thesis §5.1-5.2, listings B.5, B.7 and
//! B.1 lines 336-368), plus scaling from a measured gap (beyond the thesis; docs/algorithms.md §5).
//!
//! Two things scale the constraints:
//! * the **geometry** in force ([`Scaling`]): while the path ahead of a front
//!   leader is blocked the lateral factor shrinks (the listing's
//!   `y1 −= 0.05, y2 −= 0.025` per step is the rectangle's instance of
//!   "the swarm's width −= 0.05 m"), or is set at once from a measured gap;
//!   with no detection by any leader it returns to 1;
//! * the eq. 5.7 **gain** ([`SpacingGain`], listing B.7), recomputed every
//!   step from measured-minus-desired spacing, which speeds leaders towards
//!   the geometry and is 1 once they are within 0.2 m of it.

use nalgebra::Vector2;

use super::attribute::{Attribute, LeaderIndex};
use super::formation::Formation;
use super::law::KinematicsTable;
use super::polygon::{Constraints, Heading, ScaleVector};

/// Returns this close to a front leader's half-line block it (listing B.5).
pub const PATH_HALF_WIDTH_M: f64 = 0.2;

pub use crate::containment::spec::{ClearanceSpec, SpacingGain, THESIS_WIDTH_STEP_M};

/// Listing B.5 on the half-line ahead: is any unexplained return within
/// `half_width` of the ray from `front_leader` along `heading`?
pub fn path_blocked(
    front_leader: &Vector2<f64>,
    heading: Heading,
    obstacle_points: &[Vector2<f64>],
    half_width: f64,
) -> bool {
    obstacle_points.iter().any(|p| {
        let local = heading.to_local(&(p - front_leader));
        // Distance to the half-line: lateral ahead, to its origin behind.
        let distance = if local.x >= 0.0 {
            local.y.abs()
        } else {
            local.norm()
        };
        distance <= half_width
    })
}

/// The free corridor ahead, as lateral offsets from V's path (left > 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corridor {
    /// Nearest return on the left (metres, ≥ 0).
    pub left_m: f64,
    /// Nearest return on the right (metres, < 0).
    pub right_m: f64,
}

impl Corridor {
    pub fn width_m(&self) -> f64 {
        self.left_m - self.right_m
    }

    /// Lateral offset of the corridor's centre from V's path.
    pub fn centre_m(&self) -> f64 {
        (self.left_m + self.right_m) / 2.0
    }
}

/// Measures the corridor from returns ahead of the front edge: points whose
/// local forward coordinate (from V) is at least `ahead_of_m` (use
/// [`Polygon::front_forward`](super::polygon::Polygon::front_forward)).
/// `None` unless there are returns on both sides; a return dead ahead
/// counts as left, closing the corridor.
pub fn measure_corridor(
    v_pos: &Vector2<f64>,
    heading: Heading,
    obstacle_points: &[Vector2<f64>],
    ahead_of_m: f64,
) -> Option<Corridor> {
    let lateral = obstacle_points
        .iter()
        .map(|p| heading.to_local(&(p - v_pos)))
        .filter(|l| l.x >= ahead_of_m)
        .map(|l| l.y);
    let left = lateral.clone().filter(|y| *y >= 0.0).reduce(f64::min)?;
    let right = lateral.filter(|y| *y < 0.0).reduce(f64::max)?;
    Some(Corridor {
        left_m: left,
        right_m: right,
    })
}

/// How far apart bodies must stay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearance {
    /// Vehicle collision radius (0.15 m, the thesis's vehicles).
    pub radius_m: f64,
    /// Pairs stay ≥ 2·radius + this apart.
    pub separation_margin_m: f64,
    /// Vehicle centres stay ≥ radius + this from a wall.
    pub wall_margin_m: f64,
}

impl Default for Clearance {
    fn default() -> Self {
        Self {
            radius_m: 0.15,
            separation_margin_m: 0.1,
            wall_margin_m: 0.1,
        }
    }
}

impl Clearance {
    /// The scenario's collision radius with the `[containment]` margins.
    pub fn new(radius_m: f64, spec: &ClearanceSpec) -> Self {
        Self {
            radius_m,
            separation_margin_m: spec.separation_margin_m,
            wall_margin_m: spec.wall_margin_m,
        }
    }

    /// How far apart two vehicle centres stay: two radii + the margin.
    pub fn spacing_m(&self) -> f64 {
        2.0 * self.radius_m + self.separation_margin_m
    }

    /// How close a vehicle's centre may come to a wall: radius + margin.
    pub fn wall_distance_m(&self) -> f64 {
        self.radius_m + self.wall_margin_m
    }

    /// Half-width of the path a front leader keeps free (listing B.5's
    /// 0.2 m, or more if the wall margin asks for more): a leader whose
    /// half-line is clear by this passes at least its wall distance away.
    pub fn path_half_width_m(&self) -> f64 {
        PATH_HALF_WIDTH_M.max(self.wall_distance_m())
    }
}

/// The smallest lateral factor that keeps every pair apart, and what it
/// means for a gap. Pairs are checked at their rest positions
/// ([`Formation::rest_positions`]); followers away from rest are not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalingLimits {
    min_lateral: f64,
    lateral_range: (f64, f64),
    clearance: Clearance,
}

impl ScalingLimits {
    pub fn new(formation: &Formation, clearance: Clearance) -> Self {
        let d = 2.0 * clearance.radius_m + clearance.separation_margin_m;
        let lateral_range = formation.polygon().lateral_range();
        Self {
            min_lateral: narrowest_lateral(formation, d).min(1.0),
            lateral_range,
            clearance,
        }
    }

    /// Never shrink below this lateral factor (≤ 1).
    pub fn min_lateral(&self) -> f64 {
        self.min_lateral
    }

    /// Narrowest gap the swarm passes at its smallest safe width.
    pub fn needed_width_m(&self) -> f64 {
        let (lo, hi) = self.lateral_range;
        self.min_lateral * (hi - lo) + 2.0 * self.wall_distance_m()
    }

    fn wall_distance_m(&self) -> f64 {
        self.clearance.wall_distance_m()
    }

    /// The largest lateral factor (≤ 1) that keeps every leader at least
    /// radius + wall margin inside `c`, flying straight along V's path.
    pub fn fit(&self, c: &Corridor) -> f64 {
        let (lo, hi) = self.lateral_range;
        let w = self.wall_distance_m();
        let left = if hi > 0.0 {
            (c.left_m - w) / hi
        } else {
            f64::INFINITY
        };
        let right = if lo < 0.0 {
            (c.right_m + w) / lo
        } else {
            f64::INFINITY
        };
        left.min(right).min(1.0)
    }
}

/// The smallest lateral factor that keeps every pair of `formation`'s
/// rest positions `spacing_m` apart (> 1 if even full width does not).
pub fn narrowest_lateral(formation: &Formation, spacing_m: f64) -> f64 {
    let rest = formation.rest_positions(&ScaleVector::ONE);
    let bodies = &rest[..formation.roster().vehicles()];
    let mut min_lateral: f64 = 0.0;
    for (k, a) in bodies.iter().enumerate() {
        for b in &bodies[k + 1..] {
            min_lateral = min_lateral.max(pair_min_lateral(&(a - b), spacing_m));
        }
    }
    min_lateral
}

/// Smallest s with `‖(dx, s·dy)‖ ≥ d`; > 1 when even s = 1 is too close.
/// A pair `d` apart along the heading needs no lateral room, whatever the
/// rounding of its rest positions.
fn pair_min_lateral(delta: &Vector2<f64>, d: f64) -> f64 {
    if delta.x.abs() >= d - 1e-9 {
        0.0
    } else if delta.y.abs() > 1e-12 {
        (d * d - delta.x * delta.x).sqrt() / delta.y.abs()
    } else {
        f64::INFINITY
    }
}

/// What the leaders' scans say this step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScanSummary {
    /// [`path_blocked`] for some front (V-adjacent) leader.
    pub front_blocked: bool,
    /// Some leader, front or rear, has an unexplained return (listing B.2).
    pub any_detection: bool,
    /// [`measure_corridor`] over the front leaders' returns.
    pub corridor: Option<Corridor>,
}

/// The outcome of one [`Scaling::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScalingDecision {
    /// Path clear, something still in view: V moves, geometry unchanged.
    Proceed,
    /// No leader detects anything: geometry back to default, V moves.
    Restored,
    /// Blocked: V holds while the lateral factor drops one step.
    Shrink { lateral: f64 },
    /// Blocked: V holds; the lateral factor is chosen from the measured gap.
    FitGap { lateral: f64, gap_m: f64 },
    /// The gap is wide enough but its centre is `offset_m` off V's path
    /// (left > 0): narrowing alone cannot get through; V holds.
    Misaligned { gap_m: f64, offset_m: f64 },
    /// Blocked at the smallest safe width and no gap measured; V holds.
    Stuck { lateral: f64, needed_m: f64 },
    /// The measured gap is narrower than the swarm can safely become.
    Impassable { gap_m: f64, needed_m: f64 },
}

impl ScalingDecision {
    /// The `may_move` of [`VirtualMotion`](super::virtual_leader::VirtualMotion), with the formation complete.
    pub fn virtual_may_move(&self) -> bool {
        matches!(self, Self::Proceed | Self::Restored)
    }
}

/// The geometry's lateral factor and how it changes (see module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    lateral: f64,
    step: f64,
    limits: ScalingLimits,
}

impl Scaling {
    /// `width_step_m` is the width lost per blocked step without a gap
    /// measurement, as a factor of the polygon's nominal width.
    pub fn new(formation: &Formation, clearance: Clearance, width_step_m: f64) -> Self {
        let (lo, hi) = formation.polygon().lateral_range();
        let limits = ScalingLimits::new(formation, clearance);
        Self {
            lateral: 1.0,
            step: width_step_m / (hi - lo),
            limits,
        }
    }

    /// The listing's 0.05 m per step, the vehicles' radius 0.15 m.
    pub fn thesis(formation: &Formation) -> Self {
        Self::new(formation, Clearance::default(), THESIS_WIDTH_STEP_M)
    }

    pub fn lateral(&self) -> f64 {
        self.lateral
    }

    /// Takes over a lateral factor decided elsewhere (another agent's
    /// broadcast, or the state before a loss rebuilt the formation),
    /// kept within the safe range.
    pub fn set_lateral(&mut self, lateral: f64) {
        if lateral.is_finite() {
            self.lateral = lateral.clamp(self.limits.min_lateral, 1.0);
        }
    }

    /// The geometry in force, for [`Constraints::new`].
    pub fn scale(&self) -> ScaleVector {
        ScaleVector::lateral(self.lateral)
    }

    pub fn limits(&self) -> &ScalingLimits {
        &self.limits
    }

    /// One control step. The listing acts only while the formation is
    /// complete (B.1 line 336); call it then, so that each shrink step is
    /// followed before the next.
    pub fn update(&mut self, scan: &ScanSummary) -> ScalingDecision {
        match (scan.front_blocked, scan.corridor) {
            (true, Some(c)) => self.fit_gap(&c),
            (true, None) => self.shrink_step(),
            (false, _) if scan.any_detection => ScalingDecision::Proceed,
            (false, _) => {
                self.lateral = 1.0;
                ScalingDecision::Restored
            }
        }
    }

    fn fit_gap(&mut self, c: &Corridor) -> ScalingDecision {
        let (gap_m, needed_m) = (c.width_m(), self.limits.needed_width_m());
        if gap_m < needed_m {
            return ScalingDecision::Impassable { gap_m, needed_m };
        }
        let lateral = self.limits.fit(c);
        if lateral < self.limits.min_lateral {
            return ScalingDecision::Misaligned {
                gap_m,
                offset_m: c.centre_m(),
            };
        }
        if self.lateral <= lateral + 1e-9 {
            // Already fitted and still blocked: the gap reads wider than it
            // is (beams miss its edge), so narrow on in the listing's steps.
            return self.shrink_step();
        }
        self.lateral = lateral;
        ScalingDecision::FitGap { lateral, gap_m }
    }

    fn shrink_step(&mut self) -> ScalingDecision {
        let floor = self.limits.min_lateral;
        if self.lateral <= floor + 1e-12 {
            let needed_m = self.limits.needed_width_m();
            return ScalingDecision::Stuck {
                lateral: self.lateral,
                needed_m,
            };
        }
        self.lateral = (self.lateral - self.step).max(floor);
        ScalingDecision::Shrink {
            lateral: self.lateral,
        }
    }
}

/// Listing B.7: measured-minus-desired spacing (m) to a gain; negative
/// (too close) widens, positive (too far) narrows, 1 within ±0.2 m.
pub fn thesis_spacing_gain(excess_m: f64) -> f64 {
    match excess_m {
        e if e <= -1.8 => 2.0,
        e if e < -1.0 => 1.8,
        e if e < -0.2 => 1.6,
        e if e < 0.2 => 1.0,
        e if e < 1.0 => 0.7,
        e if e < 1.8 => 0.5,
        _ => 0.3,
    }
}

/// The s of eq. 5.7 this step under `gain` (1 when a needed position is
/// unknown): listing B.7's lateral gain from the front pair's lateral
/// spacing, longitudinal gain from the front-right leader and the next
/// vertex clockwise (L5-L7 in the thesis), in the local frame.
pub fn spacing_vector(
    gain: SpacingGain,
    c: &Constraints<'_>,
    nbrs: &(impl KinematicsTable + ?Sized),
) -> ScaleVector {
    if gain == SpacingGain::Off {
        return ScaleVector::ONE;
    }
    let r = c.roster();
    let rear = c
        .polygon()
        .slots()
        .last()
        .map_or(LeaderIndex(2), |s| s.leader);
    let [fr, fl, rr] =
        [LeaderIndex::FRONT_RIGHT, LeaderIndex::FRONT_LEFT, rear].map(|l| r.leader(l));
    let lateral = excess(c, nbrs, fl, fr).map(|e| e.y); // listing B.1 preDistance1(2)
    let longitudinal = excess(c, nbrs, fr, rr).map(|e| e.x); // preDistance2(1)
    ScaleVector {
        longitudinal: longitudinal.map_or(1.0, thesis_spacing_gain),
        lateral: lateral.map_or(1.0, thesis_spacing_gain),
    }
}

/// `|p_i − p_j| − |δ_ij|` per local component (listing B.1 `preDistance`).
fn excess(
    c: &Constraints<'_>,
    nbrs: &(impl KinematicsTable + ?Sized),
    i: Attribute,
    j: Attribute,
) -> Option<Vector2<f64>> {
    let h = c.heading();
    let measured = h.to_local(&(nbrs.kinematics(i)?.position - nbrs.kinematics(j)?.position).xy());
    let desired = h.to_local(&c.delta(i, j)?.xy());
    Some(measured.abs() - desired.abs())
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::containment::formation::rest_world_positions;
    use crate::containment::law::Kinematics;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    /// Front faces and inner faces of the thesis chokepoint (x ∈ [2, 4],
    /// gap `gap` centred on y = 0), sampled every 5 cm.
    fn chokepoint(gap: f64) -> Vec<Vector2<f64>> {
        let half = gap / 2.0;
        let mut pts = Vec::new();
        for k in 0..=60 {
            let y = half + 0.05 * k as f64;
            pts.extend([v(2.0, y), v(2.0, -y)]);
        }
        for k in 0..=40 {
            let x = 2.0 + 0.05 * k as f64;
            pts.extend([v(x, half), v(x, -half)]);
        }
        pts
    }

    #[test]
    fn half_line_ahead_is_blocked_behind_is_not() {
        let h = Heading::from_angle(0.0);
        let pts = chokepoint(2.0);
        assert!(path_blocked(&v(0.0, -1.5), h, &pts, PATH_HALF_WIDTH_M));
        assert!(!path_blocked(&v(0.0, -0.75), h, &pts, PATH_HALF_WIDTH_M));
        // The same wall behind the leader does not block it.
        assert!(!path_blocked(&v(5.0, -1.5), h, &pts, PATH_HALF_WIDTH_M));
        assert!(!path_blocked(&v(0.0, -1.5), h, &[], PATH_HALF_WIDTH_M));
    }

    #[test]
    fn corridor_measures_the_gap() {
        let c = measure_corridor(
            &v(-1.0, 0.0),
            Heading::from_angle(0.0),
            &chokepoint(2.0),
            -0.8,
        )
        .unwrap();
        assert!((c.width_m() - 2.0).abs() < 1e-9 && c.centre_m().abs() < 1e-9);
        let one_sided: Vec<_> = chokepoint(2.0).into_iter().filter(|p| p.y > 0.0).collect();
        assert_eq!(
            measure_corridor(&v(-1.0, 0.0), Heading::from_angle(0.0), &one_sided, -0.8),
            None
        );
    }

    #[test]
    fn thesis_limits() {
        let lim = ScalingLimits::new(&Formation::thesis(), Clearance::default());
        // A 2.0 m gap fits the rectangle at half width (leaders 0.25 m off the walls).
        let c = Corridor {
            left_m: 1.0,
            right_m: -1.0,
        };
        assert!((lim.fit(&c) - 0.5).abs() < 1e-12);
        assert!(lim.min_lateral() < 0.5, "{lim:?}");
        assert!(lim.needed_width_m() < 2.0);
    }

    fn blocked(corridor: Option<Corridor>) -> ScanSummary {
        ScanSummary {
            front_blocked: true,
            any_detection: true,
            corridor,
        }
    }

    #[test]
    fn blocked_shrinks_like_the_listing() {
        let mut s = Scaling::thesis(&Formation::thesis());
        let d = s.update(&blocked(None));
        // y1: 3.0 -> 2.95 and y2: 1.5 -> 1.475 are both a factor 59/60.
        let ScalingDecision::Shrink { lateral } = d else {
            panic!("{d:?}")
        };
        assert!((lateral * 3.0 - 2.95).abs() < 1e-12 && (lateral * 1.5 - 1.475).abs() < 1e-12);
        assert!(!d.virtual_may_move());
    }

    #[test]
    fn shrinking_stops_at_the_safe_minimum() {
        let mut s = Scaling::thesis(&Formation::thesis());
        let mut last = s.update(&blocked(None));
        for _ in 0..100 {
            last = s.update(&blocked(None));
        }
        assert!(matches!(last, ScalingDecision::Stuck { .. }), "{last:?}");
        assert!((s.lateral() - s.limits().min_lateral()).abs() < 1e-12);
    }

    #[test]
    fn clear_then_nothing_in_view_restores() {
        let mut s = Scaling::thesis(&Formation::thesis());
        s.update(&blocked(None));
        let clear = ScanSummary {
            front_blocked: false,
            any_detection: true,
            corridor: None,
        };
        assert_eq!(s.update(&clear), ScalingDecision::Proceed);
        assert!(s.lateral() < 1.0);
        assert_eq!(s.update(&ScanSummary::default()), ScalingDecision::Restored);
        assert_eq!(s.lateral(), 1.0);
    }

    #[test]
    fn measured_gap_sets_scale_directly() {
        let mut s = Scaling::thesis(&Formation::thesis());
        let d = s.update(&blocked(Some(Corridor {
            left_m: 1.0,
            right_m: -1.0,
        })));
        assert_eq!(
            d,
            ScalingDecision::FitGap {
                lateral: 0.5,
                gap_m: 2.0
            }
        );
        assert_eq!(s.scale(), ScaleVector::lateral(0.5));
    }

    #[test]
    fn still_blocked_after_fitting_narrows_in_steps() {
        let mut s = Scaling::thesis(&Formation::thesis());
        let wide = blocked(Some(Corridor {
            left_m: 1.0,
            right_m: -1.0,
        }));
        s.update(&wide);
        assert!(matches!(s.update(&wide), ScalingDecision::Shrink { lateral } if lateral < 0.5));
    }

    #[test]
    fn narrow_gap_is_impassable() {
        let mut s = Scaling::thesis(&Formation::thesis());
        let d = s.update(&blocked(Some(Corridor {
            left_m: 0.3,
            right_m: -0.3,
        })));
        let ScalingDecision::Impassable { gap_m, needed_m } = d else {
            panic!("{d:?}")
        };
        assert!((gap_m - 0.6).abs() < 1e-12 && needed_m > gap_m);
        assert_eq!(s.lateral(), 1.0);
    }

    #[test]
    fn off_centre_gap_is_misaligned() {
        let mut s = Scaling::thesis(&Formation::thesis());
        let d = s.update(&blocked(Some(Corridor {
            left_m: 3.0,
            right_m: 0.5,
        })));
        assert!(matches!(d, ScalingDecision::Misaligned { .. }), "{d:?}");
    }

    #[test]
    fn rest_positions_respect_min_separation() {
        let f = Formation::thesis();
        let s = Scaling::thesis(&f);
        let rest = f.rest_positions(&ScaleVector::lateral(s.limits().min_lateral()));
        for (k, a) in rest[..8].iter().enumerate() {
            for b in &rest[k + 1..8] {
                assert!((a - b).norm() >= 0.4 - 1e-9, "{a} {b}");
            }
        }
    }

    #[test]
    fn spacing_gain_table_matches_listing_b7() {
        let table = [
            (-2.0, 2.0),
            (-1.5, 1.8),
            (-0.5, 1.6),
            (0.0, 1.0),
            (0.5, 0.7),
            (1.5, 0.5),
            (2.0, 0.3),
        ];
        for (e, g) in table {
            assert_eq!(thesis_spacing_gain(e), g, "{e}");
        }
    }

    #[test]
    fn spacing_gain_widens_a_cramped_front_pair() {
        let f = Formation::thesis();
        let h = Heading::from_angle(0.0);
        let c = f.constraints(h, ScaleVector::ONE);
        let mut t: Vec<Kinematics> =
            rest_world_positions(&f, &Vector3::zeros(), h, &ScaleVector::ONE)
                .into_iter()
                .map(|position| Kinematics {
                    position,
                    velocity: Vector3::zeros(),
                })
                .collect();
        assert_eq!(
            spacing_vector(SpacingGain::ThesisTable, &c, &t),
            ScaleVector::ONE
        );
        t[5].position.y -= 2.0; // L6 only 1 m left of L5
        let s = spacing_vector(SpacingGain::ThesisTable, &c, &t);
        assert_eq!(
            s,
            ScaleVector {
                longitudinal: 1.0,
                lateral: 2.0
            }
        );
        assert_eq!(spacing_vector(SpacingGain::Off, &c, &t), ScaleVector::ONE);
    }
}
