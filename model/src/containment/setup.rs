//! Everything a containment agent builds from the scenario's
//! `[containment]` table ([`ContainmentSpec`], checked by the scenario
//! loader with the same rules).

use crate::containment::spec::{ContainmentSpec, SpecError};
use nalgebra::Vector3;
use thiserror::Error;

use super::formation::{Formation, FormationError};
use super::law::Gains;
use super::scaling::{Clearance, Scaling, SpacingGain};

#[derive(Debug, Error, PartialEq)]
pub enum SetupError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Formation(#[from] FormationError),
}

/// The formation and its parameters, as every agent of the swarm holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct ContainmentSetup {
    pub formation: Formation,
    pub gains: Gains,
    pub spacing_gain: SpacingGain,
    pub clearance: Clearance,
    pub scaling: Scaling,
    /// Width lost per blocked step, m (rebuilding [`Scaling`] after a loss).
    pub width_step_m: f64,
    /// A return this close to a known vehicle is that vehicle (listing B.2).
    pub ignore_radius_m: f64,
    /// V's initial position, if the scenario gives one.
    pub virtual_start: Option<Vector3<f64>>,
}

impl ContainmentSetup {
    /// `radius_m` is the scenario's collision radius.
    pub fn new(spec: &ContainmentSpec, radius_m: f64) -> Result<Self, SetupError> {
        let formation = Formation::new(spec.topology()?, spec.polygon()?)?;
        let clearance = Clearance::new(radius_m, &spec.clearance);
        let width_step_m = spec.width_step()?;
        let scaling = Scaling::new(&formation, clearance, width_step_m);
        Ok(Self {
            formation,
            gains: Gains { kp: spec.kp()? },
            spacing_gain: spec.spacing_gain,
            clearance,
            scaling,
            width_step_m,
            ignore_radius_m: spec.ignore_radius_m,
            virtual_start: spec.virtual_start.map(shared::msg::v3),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_spec_builds_the_thesis_formation() {
        let setup = ContainmentSetup::new(&ContainmentSpec::thesis(), 0.15).unwrap();
        assert_eq!(setup.formation, Formation::thesis());
        assert_eq!(setup.gains, Gains::default());
        assert_eq!(setup.spacing_gain, SpacingGain::ThesisTable);
        assert_eq!(setup.scaling, Scaling::thesis(&Formation::thesis()));
    }

    #[test]
    fn bad_gain_is_refused() {
        let mut spec = ContainmentSpec::thesis();
        spec.kp = -1.0;
        let e = ContainmentSetup::new(&spec, 0.15).unwrap_err();
        assert_eq!(e.to_string(), "kp must be finite and > 0, got -1");
    }
}
