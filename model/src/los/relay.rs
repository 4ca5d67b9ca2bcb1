//! The leader's state relayed hop by hop (beyond the thesis, whose
//! followers all hear their leader): each LOS agent's beacon carries the
//! freshest sighting of the leader it has, so a follower outside the
//! leader's radio range still flies eq. 3.14 against it — one step older
//! per hop, brought forward at the leader's velocity.

use nalgebra::Vector3;
use shared::msg::{Beacon, v3};

/// What an agent knows of the leader: where it was, how fast it flew, when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sighting {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub step: u64,
}

impl Sighting {
    /// The sighting a beacon relays, if it carries one.
    pub(crate) fn relayed_by(b: &Beacon) -> Option<Self> {
        (b.reference_step != u64::MAX).then(|| Self {
            position: v3(b.reference),
            velocity: v3(b.reference_velocity),
            step: b.reference_step,
        })
    }

    /// Writes this sighting (or "none") into the reference fields of `b`.
    pub(crate) fn relay(sighting: Option<&Self>, b: &mut Beacon) {
        b.reference_step = sighting.map_or(u64::MAX, |s| s.step);
        if let Some(s) = sighting {
            b.reference = shared::msg::a3(&s.position);
            b.reference_velocity = shared::msg::a3(&s.velocity);
        }
    }

    /// Where the leader is at step `now` had it flown on at the sighted
    /// velocity, and that velocity (steps of `dt` seconds).
    pub(crate) fn at(&self, now: u64, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
        let age = now.saturating_sub(self.step) as f64 * dt;
        (self.position + age * self.velocity, self.velocity)
    }
}

/// The freshest sighting among `beacons`; ties go to the first (beacons come
/// in id order, so every run picks the same one).
pub(crate) fn freshest<'a>(beacons: impl IntoIterator<Item = &'a Beacon>) -> Option<Sighting> {
    beacons
        .into_iter()
        .filter_map(Sighting::relayed_by)
        .fold(None, |best: Option<Sighting>, s| match best {
            Some(b) if b.step >= s.step => Some(b),
            _ => Some(s),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn relaying(step: u64, x: f64) -> Beacon {
        let mut b = Beacon::default();
        let s = Sighting {
            position: Vector3::new(x, 0.0, 2.0),
            velocity: Vector3::new(1.0, 0.0, 0.0),
            step,
        };
        Sighting::relay(Some(&s), &mut b);
        b
    }

    #[test]
    fn the_freshest_sighting_wins_and_ties_keep_the_first() {
        let mut none = Beacon::default();
        Sighting::relay(None, &mut none);
        let beacons = [relaying(7, 1.0), none, relaying(9, 2.0), relaying(9, 3.0)];
        let s = freshest(&beacons).unwrap();
        assert_eq!((s.step, s.position.x), (9, 2.0));
        assert_eq!(freshest(&[none]), None);
    }

    #[test]
    fn an_old_sighting_is_brought_forward_at_its_velocity() {
        let s = Sighting::relayed_by(&relaying(10, 1.0)).unwrap();
        let (p, v) = s.at(14, 0.05);
        assert!((p.x - 1.2).abs() < 1e-12 && v.x == 1.0);
        assert_eq!(s.at(10, 0.05).0, s.position);
    }
}
