//! Rows grouped by step and by vehicle, shared by every figure.

use crate::plot::{PlotInput, Role, Sample};
use plotters::style::RGBColor;
use std::collections::BTreeMap;
use std::ops::Range;

/// One real vehicle (never the virtual leader) and its rows in step order.
pub(crate) struct Agent<'a> {
    pub id: u32,
    pub rows: Vec<&'a Sample>,
    leader_rank: Option<usize>,
    follower_rank: Option<usize>,
}

impl Agent<'_> {
    pub(super) fn ever(&self, role: Role) -> bool {
        match role {
            Role::Leader => self.leader_rank.is_some(),
            Role::Follower => self.follower_rank.is_some(),
            Role::VirtualLeader => false,
        }
    }

    /// The agent's colour while it has `role`.
    pub(super) fn colour(&self, role: Role) -> RGBColor {
        let rank = match role {
            Role::Leader => self.leader_rank,
            Role::Follower => self.follower_rank,
            Role::VirtualLeader => None,
        };
        crate::plot::style::vehicle_colour(role, rank.unwrap_or(0))
    }
}

/// The input, sorted and indexed.
pub(crate) struct Prepared<'a> {
    pub input: &'a PlotInput,
    sorted: Vec<&'a Sample>,
    groups: Vec<(u64, Range<usize>)>,
    pub agents: Vec<Agent<'a>>,
    pub virtual_track: Vec<&'a Sample>,
}

impl<'a> Prepared<'a> {
    pub(super) fn new(input: &'a PlotInput) -> Self {
        let mut sorted: Vec<&Sample> = input.rows.iter().collect();
        sorted.sort_by_key(|r| (r.step, r.id));
        let groups = group_by_step(&sorted);
        let virtual_track = sorted
            .iter()
            .copied()
            .filter(|r| r.role == Role::VirtualLeader)
            .collect();
        let agents = collect_agents(&sorted);
        Prepared {
            input,
            sorted,
            groups,
            agents,
            virtual_track,
        }
    }

    /// `(step, rows at that step)` in step order, rows in id order.
    pub(super) fn steps(&self) -> impl Iterator<Item = (u64, &[&'a Sample])> + '_ {
        self.groups
            .iter()
            .map(|(step, range)| (*step, &self.sorted[range.clone()]))
    }

    pub(super) fn step_count(&self) -> usize {
        self.groups.len()
    }

    /// Rows at `step`, if that step was recorded.
    pub(super) fn rows_at(&self, step: u64) -> Option<&[&'a Sample]> {
        let i = self.groups.binary_search_by_key(&step, |g| g.0).ok()?;
        Some(&self.sorted[self.groups[i].1.clone()])
    }

    /// The recorded step closest to `step`.
    pub(super) fn nearest_step(&self, step: u64) -> u64 {
        let i = self.groups.partition_point(|g| g.0 < step);
        let after = self.groups.get(i).map(|g| g.0);
        let before = i.checked_sub(1).map(|j| self.groups[j].0);
        match (before, after) {
            (Some(b), Some(a)) if step - b <= a - step => b,
            (_, Some(a)) => a,
            (Some(b), None) => b,
            (None, None) => step,
        }
    }

    /// First and last step as an x range that is never empty.
    pub(super) fn step_range(&self) -> (f64, f64) {
        let first = self.groups.first().map_or(0, |g| g.0) as f64;
        let last = self.groups.last().map_or(0, |g| g.0) as f64;
        if last > first {
            (first, last)
        } else {
            (first - 0.5, first + 0.5)
        }
    }

    /// "8 vehicles · steps 0–5000 (5001 recorded) · Δt = 0.02 s · 3 events".
    pub(super) fn subtitle(&self) -> String {
        let (a, b) = match (self.groups.first(), self.groups.last()) {
            (Some(a), Some(b)) => (a.0, b.0),
            _ => (0, 0),
        };
        let plural = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
        let mut s = format!(
            "{} · steps {a}–{b} ({} recorded)",
            plural(self.agents.len(), "vehicle"),
            self.groups.len()
        );
        if !self.virtual_track.is_empty() {
            s.push_str(" · virtual leader");
        }
        if self.input.dt.is_finite() && self.input.dt > 0.0 {
            s.push_str(&format!(" · Δt = {} s", self.input.dt));
        }
        s.push_str(&format!(" · {}", plural(self.input.events.len(), "event")));
        s
    }

    /// Figure title: the run title and what the figure shows.
    pub(super) fn title(&self, what: &str) -> String {
        if self.input.title.trim().is_empty() {
            what.to_string()
        } else {
            format!("{} — {what}", self.input.title.trim())
        }
    }

    /// "Δt = 0.02 s" when the time step is known.
    pub(super) fn step_axis_desc(&self) -> String {
        if self.input.dt.is_finite() && self.input.dt > 0.0 {
            format!("step  (Δt = {} s)", self.input.dt)
        } else {
            "step".to_string()
        }
    }
}

fn group_by_step(sorted: &[&Sample]) -> Vec<(u64, Range<usize>)> {
    let mut groups: Vec<(u64, Range<usize>)> = Vec::new();
    for (i, row) in sorted.iter().enumerate() {
        match groups.last_mut() {
            Some((step, range)) if *step == row.step => range.end = i + 1,
            _ => groups.push((row.step, i..i + 1)),
        }
    }
    groups
}

fn collect_agents<'a>(sorted: &[&'a Sample]) -> Vec<Agent<'a>> {
    let mut by_id: BTreeMap<u32, Vec<&'a Sample>> = BTreeMap::new();
    for row in sorted.iter().filter(|r| r.role != Role::VirtualLeader) {
        by_id.entry(row.id).or_default().push(row);
    }
    let (mut leaders, mut followers) = (0, 0);
    let rank = |rows: &[&Sample], role: Role, counter: &mut usize| {
        rows.iter().any(|r| r.role == role).then(|| {
            *counter += 1;
            *counter - 1
        })
    };
    by_id
        .into_iter()
        .map(|(id, rows)| Agent {
            id,
            leader_rank: rank(&rows, Role::Leader, &mut leaders),
            follower_rank: rank(&rows, Role::Follower, &mut followers),
            rows,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::TraceRow;

    fn row(step: u64, id: u32, role: Role) -> Sample {
        Sample {
            row: TraceRow {
                step,
                t: step as f64 * 0.1,
                id,
                ..TraceRow::default()
            },
            role,
        }
    }

    fn input(rows: Vec<Sample>) -> PlotInput {
        PlotInput {
            title: String::new(),
            obstacles: vec![],
            goals: vec![],
            collision_radius: 0.2,
            rows,
            events: vec![],
            dt: 0.1,
            gone: Default::default(),
        }
    }

    #[test]
    fn groups_unsorted_rows_by_step_and_agent() {
        let rows = vec![
            row(2, 1, Role::Follower),
            row(0, 1, Role::Follower),
            row(0, 0, Role::Leader),
            row(2, 0, Role::Leader),
            row(2, u32::MAX, Role::VirtualLeader),
        ];
        let input = input(rows);
        let p = Prepared::new(&input);
        let steps: Vec<u64> = p.steps().map(|(s, _)| s).collect();
        assert_eq!(steps, vec![0, 2]);
        assert_eq!(p.rows_at(2).unwrap().len(), 3);
        assert!(p.rows_at(1).is_none());
        assert_eq!(p.agents.len(), 2);
        assert_eq!(p.virtual_track.len(), 1);
        assert!(p.agents[0].ever(Role::Leader) && !p.agents[0].ever(Role::Follower));
        assert_eq!(p.nearest_step(1), 0);
        assert_eq!(p.nearest_step(9), 2);
    }
}
