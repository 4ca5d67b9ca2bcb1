//! The registry of swarm methods: the scenario's `method` names one, and
//! this builds it for one vehicle. It sits above the methods (they know only
//! the [`Method`] trait), so the trait and its implementations do not import
//! one another.

use shared::clock::ClockMode;

use crate::containment::method::{Containment, VirtualRule};
use crate::failsafe::Staleness;
use crate::los::method::LeaderFollower;
use crate::method::Method;
use crate::scenario::{MethodKind, Scenario};

/// Why a method could not be built from the scenario.
pub type MethodError = Box<dyn std::error::Error + Send + Sync>;

/// The registry of swarm methods: the one vehicle `id` flies, as the
/// scenario's `method` (or the vehicle's own) names it, on `clock`. A new method gets a
/// [`MethodKind`] variant and an arm here (docs/adding-a-method.md).
pub fn build(
    scenario: &Scenario,
    id: u32,
    clock: ClockMode,
) -> Result<Box<dyn Method>, MethodError> {
    Ok(match scenario.method_of(id) {
        MethodKind::Los => Box::new(LeaderFollower::new(scenario, id)),
        // A process of its own, which this pure crate does not start: the
        // agent does (`agent::python`, docs/adding-a-method.md §5).
        MethodKind::Python => return Err("a Python method is started by its agent".into()),
        MethodKind::Containment => {
            let c = Containment::new(scenario, id)?;
            Box::new(match clock {
                ClockMode::Lockstep => c,
                ClockMode::Realtime => c
                    .with_rule(VirtualRule::Keeper)
                    .with_staleness(Staleness::of(scenario)),
            })
        }
    })
}
