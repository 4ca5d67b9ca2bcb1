//! Tolerances that grow with how well this vehicle flies its commands
//! (beyond the thesis, docs/algorithms.md §5 "in the air"): the listing's
//! 0.2 m formation test (B.3) and 0.3 m "that return is a known vehicle"
//! radius (B.2) assume vehicles that land where they were sent and
//! positions known exactly. In wind, with lag and with noisy positions the
//! formation test flickers (V stops and starts) and a neighbour's body,
//! seen a few centimetres from where its beacon puts it, reads as an
//! obstacle in the gap. Both are widened by the vehicle's own measured
//! tracking spread, which is exactly zero for a vehicle that flies its
//! commands exactly (the `kinematic` model in still air), so there the
//! thesis's numbers hold to the bit.

use nalgebra::Vector3;

/// How much of each new residual enters the running mean square: about
/// ten steps (2 s at the thesis's 0.2 s period) of memory.
const SPREAD_WEIGHT: f64 = 0.1;

/// A spread below this is rounding, not flight, m.
const SPREAD_FLOOR_M: f64 = 1e-6;

/// The formation test's tolerance grows by this many spreads: a
/// constraint error is the difference of two noisy positions.
pub(crate) const CONSTRAINT_SPREADS: f64 = 2.0;

/// Once complete, the formation stays complete until its error exceeds
/// the tolerance by this many spreads more (hysteresis), so noise around
/// the threshold does not start and stop V.
pub(crate) const RELEASE_SPREADS: f64 = 1.0;

/// The known-vehicle radius grows by this many spreads: a neighbour's
/// body is placed from its noisy beacon and seen from a noisy own
/// position.
pub(crate) const IGNORE_SPREADS: f64 = 2.0;

/// How much of the measured position enters the estimate each step: the
/// rest is the last estimate carried by the measured velocity. 0.4 about
/// minimises the estimate's error with the environment's noise ratio
/// (velocity noise × dt half the position noise).
const POSITION_GAIN: f64 = 0.4;

/// This vehicle's own position, filtered: the last estimate carried
/// forward by the velocity measured at the end of the step, corrected
/// towards the measured position by `POSITION_GAIN` of the difference (a
/// fixed-gain estimator, as a flight computer fuses a noisy fix with its
/// velocity). For a vehicle that flies its commands exactly (its velocity
/// the command, its position moved by it) the difference is exactly 0,
/// and the estimate is the measurement to the bit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct PositionEstimate {
    estimate: Option<Vector3<f64>>,
}

impl PositionEstimate {
    /// The estimate after this step's `measured` position and `velocity`,
    /// `dt` after the last one.
    pub(crate) fn update(
        &mut self,
        measured: &Vector3<f64>,
        velocity: &Vector3<f64>,
        dt: f64,
    ) -> Vector3<f64> {
        let p = match self.estimate {
            Some(e) => {
                let predicted = e + dt * velocity;
                let innovation = measured - predicted;
                let exact = innovation == Vector3::zeros();
                if exact || !innovation.iter().all(|x| x.is_finite()) {
                    *measured
                } else {
                    predicted + POSITION_GAIN * innovation
                }
            }
            None => *measured,
        };
        self.estimate = Some(p);
        p
    }
}

/// This vehicle's tracking spread: the root mean square, over the last
/// steps, of how far it lands from where its previous position and command
/// put it, `p_k − (p_{k−1} + dt · u_{k−1})` (lag, wind drift and position
/// noise alike).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct TrackingSpread {
    /// Position and command of the last step, once there is one.
    sent: Option<(Vector3<f64>, Vector3<f64>)>,
    mean_square_m2: f64,
    /// The residual's running mean: what noise leaves of a steady drift.
    mean_residual_m: Vector3<f64>,
}

impl TrackingSpread {
    /// Takes in the position measured this step, `dt` after the last one.
    pub(crate) fn observe(&mut self, position: &Vector3<f64>, dt: f64) {
        let Some((before, command)) = self.sent else {
            return;
        };
        let residual = position - (before + dt * command);
        let sq = residual.norm_squared();
        if sq.is_finite() {
            self.mean_square_m2 += SPREAD_WEIGHT * (sq - self.mean_square_m2);
            self.mean_residual_m += SPREAD_WEIGHT * (residual - self.mean_residual_m);
        }
    }

    /// Notes the command flown from `position` this step.
    pub(crate) fn sent(&mut self, position: &Vector3<f64>, command: &Vector3<f64>) {
        self.sent = Some((*position, *command));
    }

    /// The spread, m; exactly 0 below `SPREAD_FLOOR_M`.
    pub(crate) fn spread_m(&self) -> f64 {
        let s = self.mean_square_m2.sqrt();
        if s < SPREAD_FLOOR_M { 0.0 } else { s }
    }

    /// How far a steady drift holds the vehicle off its place, m: a mean
    /// residual `r` a step against eq. 5.5's position feedback (gain `kp`
    /// per second, step `dt`) settles `|r| / (kp dt)` off.
    pub(crate) fn track_offset_m(&self, kp: f64, dt: f64) -> f64 {
        let drift = self.mean_residual_m.norm();
        let per_step = kp * dt;
        if drift >= SPREAD_FLOOR_M && per_step > 0.0 {
            drift / per_step
        } else {
            0.0
        }
    }

    /// The formation test's tolerance, from listing B.3's `base_m`: wider
    /// by [`CONSTRAINT_SPREADS`], and by [`RELEASE_SPREADS`] more while
    /// the formation `was_complete`.
    pub(crate) fn constraint_tolerance_m(&self, base_m: f64, was_complete: bool) -> f64 {
        let spreads = if was_complete {
            CONSTRAINT_SPREADS + RELEASE_SPREADS
        } else {
            CONSTRAINT_SPREADS
        };
        widen(base_m, spreads, self.spread_m())
    }

    /// The known-vehicle radius, from listing B.2's `base_m`.
    pub(crate) fn ignore_radius_m(&self, base_m: f64) -> f64 {
        widen(base_m, IGNORE_SPREADS, self.spread_m())
    }
}

/// `base + k · spread`, and `base` itself (bit for bit) at no spread.
fn widen(base_m: f64, k: f64, spread_m: f64) -> f64 {
    if spread_m == 0.0 {
        base_m
    } else {
        base_m + k * spread_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.2;

    /// Flies one command for `steps` steps, measured `off(k)` from where
    /// the commands put the vehicle at step k.
    fn flown(steps: usize, off: impl Fn(usize) -> Vector3<f64>) -> TrackingSpread {
        let mut t = TrackingSpread::default();
        let command = Vector3::new(0.5, -0.1, 0.0);
        let start = Vector3::new(-4.1, 0.3, 2.5);
        for k in 0..steps {
            let p = start + k as f64 * DT * command + off(k);
            t.observe(&p, DT);
            t.sent(&p, &command);
        }
        t
    }

    #[test]
    fn an_exact_vehicle_keeps_the_thesis_numbers_to_the_bit() {
        // p + dt·u exactly, as the kinematic world integrates it.
        let mut t = TrackingSpread::default();
        let (mut p, u) = (Vector3::new(-4.1, 0.3, 2.5), Vector3::new(0.37, -0.11, 0.0));
        for _ in 0..200 {
            t.observe(&p, DT);
            t.sent(&p, &u);
            p += DT * u;
        }
        assert_eq!(t.spread_m(), 0.0);
        assert_eq!(
            t.constraint_tolerance_m(0.2, true).to_bits(),
            0.2f64.to_bits()
        );
        assert_eq!(t.ignore_radius_m(0.3).to_bits(), 0.3f64.to_bits());
    }

    #[test]
    fn a_steady_drift_is_measured() {
        // Blown 3 cm further off every step: the spread settles at 3 cm.
        let t = flown(200, |k| Vector3::new(0.0, 0.03 * k as f64, 0.0));
        assert!((t.spread_m() - 0.03).abs() < 1e-6, "{}", t.spread_m());
        assert!((t.ignore_radius_m(0.3) - 0.36).abs() < 1e-6);
        // At k_p = 0.5 and 0.2 s that drift holds it 0.3 m off its place.
        assert!((t.track_offset_m(0.5, DT) - 0.3).abs() < 1e-6);
    }

    #[test]
    fn noise_widens_the_test_and_holds_it_once_complete() {
        // ±2 cm on each axis, alternating: residuals of 4 cm per axis.
        let t = flown(
            200,
            |k| if k % 2 == 0 { 0.02 } else { -0.02 } * Vector3::repeat(1.0),
        );
        let s = t.spread_m();
        assert!((s - 0.04 * 3f64.sqrt()).abs() < 1e-3, "{s}");
        let forming = t.constraint_tolerance_m(0.2, false);
        let holding = t.constraint_tolerance_m(0.2, true);
        assert!((forming - (0.2 + 2.0 * s)).abs() < 1e-12);
        assert!((holding - forming - s).abs() < 1e-12);
        // Noise alone is no drift.
        assert!(
            t.track_offset_m(0.5, DT) < 0.05,
            "{}",
            t.track_offset_m(0.5, DT)
        );
    }

    #[test]
    fn the_estimate_is_the_measurement_for_an_exact_vehicle_and_quieter_in_noise() {
        let (mut p, u) = (Vector3::new(-4.1, 0.3, 2.5), Vector3::new(0.37, -0.11, 0.0));
        let (mut exact, mut noisy) = (PositionEstimate::default(), PositionEstimate::default());
        let (mut raw_sq, mut est_sq) = (0.0, 0.0);
        for k in 0..400 {
            p += DT * u;
            assert_eq!(exact.update(&p, &u, DT), p);
            // A deterministic ±2 cm zig-zag on x.
            let n = Vector3::new(if k % 3 == 0 { 0.02 } else { -0.01 }, 0.0, 0.0);
            let e = noisy.update(&(p + n), &u, DT) - p;
            if k > 50 {
                raw_sq += n.norm_squared();
                est_sq += e.norm_squared();
            }
        }
        assert!(est_sq < 0.5 * raw_sq, "{est_sq} vs {raw_sq}");
    }

    #[test]
    fn nothing_is_measured_before_a_command_went_out() {
        let mut t = TrackingSpread::default();
        t.observe(&Vector3::new(1.0, 2.0, 3.0), DT);
        assert_eq!(t.spread_m(), 0.0);
    }
}
