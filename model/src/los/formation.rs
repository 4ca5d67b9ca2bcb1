//! Named formations: one slot (D, ψ, φ) per follower attribute (eq. 3.4).

use std::collections::BTreeMap;

use crate::scenario::Scenario;

use crate::los::attribute::LosAttribute;

/// Where a follower flies, seen from the leader.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LosSlot {
    /// D, m.
    pub distance: f64,
    /// ψ, rad, about the leader's local z.
    pub yaw: f64,
    /// φ, rad, about the leader's local x.
    pub pitch: f64,
}

/// A formation: slots tied to attribute numbers (thesis 4.1), so re-assigning
/// attributes re-assigns slots.
#[derive(Debug, Clone)]
pub struct LosFormation {
    pub name: String,
    slots: BTreeMap<LosAttribute, LosSlot>,
}

impl LosFormation {
    pub fn slot(&self, a: LosAttribute) -> Option<LosSlot> {
        self.slots.get(&a).copied()
    }
}

/// The scenario's formations, by index (the index travels in beacons).
#[derive(Debug, Clone, Default)]
pub struct Formations(Vec<LosFormation>);

/// The index of a formation in [`Formations`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FormationId(pub u32);

impl Formations {
    pub fn from_scenario(s: &Scenario) -> Self {
        Self(
            s.formations
                .iter()
                .map(|f| {
                    let f = f.get_ref();
                    let slots = f
                        .slots
                        .iter()
                        .filter_map(|s| {
                            let slot = LosSlot {
                                distance: s.distance,
                                yaw: s.yaw_deg.to_radians(),
                                pitch: s.pitch_deg.to_radians(),
                            };
                            LosAttribute::new(s.attribute).map(|a| (a, slot))
                        })
                        .collect();
                    LosFormation {
                        name: f.name.clone(),
                        slots,
                    }
                })
                .collect(),
        )
    }

    pub fn get(&self, id: FormationId) -> Option<&LosFormation> {
        self.0.get(id.0 as usize)
    }

    pub fn id_of(&self, name: &str) -> Option<FormationId> {
        self.0
            .iter()
            .position(|f| f.name == name)
            .map(|i| FormationId(i as u32))
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
name = "t"
method = "los"
dt = 0.05
speed = 1.0
goals = [[5.0, 0.0, 2.0]]
[[formations]]
name = "spread"
slots = [{ attribute = 2, distance = 2.0, yaw_deg = -140.0 }, { attribute = 3, distance = 1.0, yaw_deg = 140.0 }]
[[formations]]
name = "line"
slots = [{ attribute = 2, distance = 1.6, yaw_deg = 180.0 }, { attribute = 3, distance = 0.8, yaw_deg = 180.0 }]
[[vehicles]]
position = [0.0, 0.0, 2.0]
[[vehicles]]
position = [-1.0, 0.0, 2.0]
[[vehicles]]
position = [-2.0, 0.0, 2.0]
"#;

    #[test]
    fn slots_are_looked_up_by_formation_and_attribute() {
        let s = Scenario::parse(TEXT, "t.toml").unwrap();
        let f = Formations::from_scenario(&s);
        let line = f.get(f.id_of("line").unwrap()).unwrap();
        let two = line.slot(LosAttribute::new(2).unwrap()).unwrap();
        assert_eq!(two.distance, 1.6);
        assert!((two.yaw - std::f64::consts::PI).abs() < 1e-12);
        let spread = f.get(FormationId(0)).unwrap();
        assert_eq!(
            spread.slot(LosAttribute::new(3).unwrap()).unwrap().distance,
            1.0
        );
        assert!(spread.slot(LosAttribute::LEADER).is_none());
        assert!(spread.slot(LosAttribute::new(4).unwrap()).is_none());
        assert!(f.get(FormationId(2)).is_none());
    }
}
