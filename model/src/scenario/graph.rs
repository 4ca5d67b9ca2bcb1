//! Who hears whom: the communication graph of a scenario, computed once.
//!
//! `k-nearest` is decided on the start positions, so every process that
//! computes it gets the same graph. Computing one vehicle's row needs every
//! other vehicle's k nearest, so the orchestrator computes the whole graph
//! once and hands each agent its row (`agent --neighbours`): N agents each
//! computing the graph made start-up grow with N³.

use super::{Graph, Scenario, distance};

/// The symmetric neighbour lists of a swarm, each sorted by id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NeighbourGraph {
    rows: Vec<Vec<u32>>,
}

impl NeighbourGraph {
    /// The graph `scenario`'s `[comms] graph` describes.
    pub fn of(scenario: &Scenario) -> Self {
        let n = scenario.vehicles.len();
        let positions: Vec<[f64; 3]> = scenario
            .vehicles
            .iter()
            .map(|v| v.get_ref().position)
            .collect();
        let mut rows: Vec<Vec<u32>> = match &scenario.comms.graph {
            Graph::All => (0..n as u32)
                .map(|i| (0..n as u32).filter(|&j| j != i).collect())
                .collect(),
            Graph::Links(links) => {
                let mut rows = vec![Vec::new(); n];
                for &[a, b] in links {
                    rows[a as usize].push(b);
                    rows[b as usize].push(a);
                }
                rows
            }
            Graph::KNearest(k) => {
                let mut rows = vec![Vec::new(); n];
                for i in 0..n {
                    // Each hears its k nearest and is heard by them.
                    for j in nearest(&positions, i, *k) {
                        rows[i].push(j);
                        rows[j as usize].push(i as u32);
                    }
                }
                rows
            }
        };
        for r in &mut rows {
            r.sort_unstable();
            r.dedup();
        }
        Self { rows }
    }

    /// The vehicles `id` hears.
    pub fn neighbours(&self, id: u32) -> &[u32] {
        &self.rows[id as usize]
    }

    /// The most neighbours any vehicle has: what the per-vehicle topics are
    /// sized for.
    /// Every vehicle's row, by id.
    pub fn rows(&self) -> &[Vec<u32>] {
        &self.rows
    }

    pub fn max_degree(&self) -> usize {
        self.rows.iter().map(Vec::len).max().unwrap_or(0)
    }
}

/// The `k` vehicles nearest to `id` at the start, ties by id.
fn nearest(positions: &[[f64; 3]], id: usize, k: usize) -> Vec<u32> {
    let p = positions[id];
    let mut others: Vec<(f64, u32)> = positions
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != id)
        .map(|(j, q)| (distance(&p, q), j as u32))
        .collect();
    let by_distance_then_id =
        |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    if k < others.len() {
        // Linear selection, then order only the k kept.
        others.select_nth_unstable_by(k, by_distance_then_id);
        others.truncate(k);
    }
    others.sort_by(by_distance_then_id);
    others.into_iter().map(|(_, j)| j).collect()
}
