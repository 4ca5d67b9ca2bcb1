//! Liveness of this host's own agents: who is gone, and whom to tell.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use iceoryx2::prelude::Config;
use model::scenario::MAIN_HOST;
use runtime::ipc::Obituaries;
use shared::topic::node_name;

use crate::placement::VehiclePlacement;

/// Liveness of this host's own agents, announced to the hosts that hear
/// them when they go.
pub(super) struct Watch {
    alive: BTreeSet<u32>,
    obituaries: Obituaries,
    last: Instant,
}

/// How often the bridge lists its host's nodes when nothing rang.
const WATCH_EVERY: Duration = Duration::from_millis(100);

impl Watch {
    pub(super) fn new(plan: &VehiclePlacement) -> Self {
        Self {
            alive: plan.local().into_iter().collect(),
            // On the main host the world removes what the dead left; on a
            // joined one nobody else would.
            obituaries: if plan.is_main() {
                Obituaries::default()
            } else {
                Obituaries::removing_the_dead()
            },
            last: Instant::now(),
        }
    }

    pub(super) fn due(&self) -> bool {
        self.last.elapsed() >= WATCH_EVERY
    }

    /// Local agents confirmed gone since the last look, each with the
    /// hosts to tell.
    pub(super) fn gone(
        &mut self,
        cfg: &Config,
        plan: &VehiclePlacement,
    ) -> Vec<(u32, Vec<String>)> {
        self.last = Instant::now();
        let ids: Vec<u32> = self.alive.iter().copied().collect();
        let names: Vec<String> = ids.iter().map(|&i| node_name::agent(i)).collect();
        let gone = self.obituaries.confirm(cfg, &names);
        ids.into_iter()
            .filter(|&i| gone.contains(&node_name::agent(i)))
            .map(|i| {
                self.alive.remove(&i);
                let to = if plan.is_main() {
                    plan.neighbour_hosts(i, &[MAIN_HOST])
                } else {
                    vec![MAIN_HOST.to_string()]
                };
                tracing::info!(agent = i, "local agent gone; telling {to:?}");
                (i, to)
            })
            .collect()
    }
}
