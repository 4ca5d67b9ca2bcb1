//! Formation-containment acceptance (thesis ch. 5-6; docs/algorithms.md §5-6): the
//! bundled containment scenarios flown as real processes, lock-step, and
//! judged from `summary.json` and `trace.csv` alone.

use crate::harness::{Run, finish, spawn_up, up};
use model::hull::ConvexHull;
use nalgebra::Vector2;
use orchestrator::trace::TraceRow;
use shared::outcome::Outcome;

const RADIUS: f64 = 0.15;
/// A leader is on its constraints within this (listing B.3).
const CONSTRAINT_TOLERANCE: f64 = 0.2;

/// What a scenario is, as far as the checks need it.
struct Case {
    file: &'static str,
    /// M: attributes 1..=M are followers, the rest leaders.
    followers: u32,
    goals: &'static [[f64; 2]],
    /// The leaders' default extent across the heading, m.
    default_width: f64,
}

const CONTAINMENT: Case = Case {
    file: "scenarios/containment.toml",
    followers: 4,
    goals: &[[9.5, 0.0]],
    default_width: 3.0,
};

const TURN: Case = Case {
    file: "scenarios/containment-turn.toml",
    followers: 4,
    goals: &[[9.5, 0.0], [8.0, 7.224]],
    default_width: 3.0,
};

const HEXAGON: Case = Case {
    file: "scenarios/containment-hexagon.toml",
    followers: 6,
    goals: &[[14.0, 0.0], [5.593, 6.782]],
    default_width: 3.0,
};

/// A chokepoint: its boxes span `along` on the heading's axis; the gap is
/// `gap` wide across it.
struct Gap {
    /// Heading axis: 0 = x, 1 = y.
    axis: usize,
    along: (f64, f64),
    gap: f64,
}

const GAP_1: Gap = Gap {
    axis: 0,
    along: (2.0, 4.0),
    gap: 2.0,
};

const GAP_2: Gap = Gap {
    axis: 1,
    along: (4.5, 5.5),
    gap: 2.4,
};

type P = (f64, f64);

fn unit(from: P, to: P) -> P {
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let n = dx.hypot(dy);
    (dx / n, dy / n)
}

fn centroid(rows: &[&TraceRow]) -> P {
    let n = rows.len() as f64;
    (
        rows.iter().map(|r| r.x).sum::<f64>() / n,
        rows.iter().map(|r| r.y).sum::<f64>() / n,
    )
}

/// One step of a run, split by role.
struct Step<'a> {
    leaders: Vec<&'a TraceRow>,
    followers: Vec<&'a TraceRow>,
}

impl<'a> Step<'a> {
    fn of(run: &'a Run, case: &Case, k: u64) -> Self {
        let (followers, leaders) = run
            .at(k)
            .into_iter()
            .partition(|r| r.attribute <= case.followers);
        Self { leaders, followers }
    }

    /// The smallest distance of a follower inside the leaders' hull.
    fn containment(&self) -> f64 {
        let leaders: Vec<Vector2<f64>> = self
            .leaders
            .iter()
            .map(|r| Vector2::new(r.x, r.y))
            .collect();
        let h = ConvexHull::new(&leaders).expect("the leaders span an area");
        self.followers
            .iter()
            .map(|r| h.signed_clearance(&Vector2::new(r.x, r.y)))
            .fold(f64::INFINITY, f64::min)
    }

    /// Listing B.3 as the trace shows it.
    fn complete(&self) -> bool {
        let on_constraints = self
            .leaders
            .iter()
            .all(|r| r.tracking_error <= CONSTRAINT_TOLERANCE);
        on_constraints && self.containment() > 0.0
    }

    /// Extent across `heading` of the leaders' centres.
    fn leader_width(&self, heading: P) -> f64 {
        extent(&self.leaders, heading)
    }

    /// Extent across `heading` of every body, radius included.
    fn body_width(&self, heading: P) -> f64 {
        let all: Vec<&TraceRow> = self
            .leaders
            .iter()
            .chain(&self.followers)
            .copied()
            .collect();
        extent(&all, heading) + 2.0 * RADIUS
    }

    fn front(&self, case: &Case) -> Vec<&'a TraceRow> {
        let front = [case.followers + 1, case.followers + 2];
        let rows = self.leaders.iter().filter(|r| front.contains(&r.attribute));
        rows.copied().collect()
    }
}

fn extent(rows: &[&TraceRow], heading: P) -> f64 {
    let lateral = rows.iter().map(|r| -r.x * heading.1 + r.y * heading.0);
    let (lo, hi) = lateral.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
        (lo.min(y), hi.max(y))
    });
    hi - lo
}

fn last_step(run: &Run) -> u64 {
    run.summary["steps"].as_u64().unwrap()
}

fn goal_steps(run: &Run) -> Vec<u64> {
    let e = run.events("goal_reached");
    e.iter().map(|e| e["step"].as_u64().unwrap()).collect()
}

/// The outcome, the goals, no contact, and the clearances.
fn check_mission(run: &Run, case: &Case) {
    check_flown(run, case);
    assert_eq!(run.summary["assignment_disagreements"], 0);
}

/// [`check_mission`] but for the agreement of every step, which real time
/// gives up for the step or two in which agents apply a re-label at
/// different steps.
fn check_flown(run: &Run, case: &Case) {
    assert_eq!(run.outcome(), Outcome::Completed, "{}", run.stderr());
    assert_eq!(run.summary["goals_reached"], case.goals.len());
    assert!(run.summary["collisions"].as_array().unwrap().is_empty());
    let separation = run.summary["min_separation_m"].as_f64().unwrap();
    assert!(separation > 2.0 * RADIUS, "closest pair {separation:.3} m");
    // Surfaces, not centres: every body stays 0.30 m clear of the boxes.
    let clearance = run.summary["min_obstacle_clearance_m"].as_f64().unwrap();
    assert!(
        clearance >= 0.30,
        "a vehicle came {clearance:.3} m from a box"
    );
}

/// Followers inside the leaders' hull at every step once the formation is
/// first complete; returns that step.
fn check_contained(run: &Run, case: &Case) -> u64 {
    let last = last_step(run);
    let first = (0..=last)
        .find(|&k| Step::of(run, case, k).complete())
        .expect("the formation completes");
    for k in first..=last {
        let m = Step::of(run, case, k).containment();
        assert!(
            m > 0.0,
            "a follower is {:.3} m outside the hull at step {k}",
            -m
        );
    }
    first
}

/// Narrower than the gap before the front leaders reach the boxes, back
/// within 5% of the default width after the rear leaders leave them.
fn check_scaling(run: &Run, case: &Case, gap: &Gap, leg: (u64, u64), heading: P) {
    let coord = |r: &TraceRow| if gap.axis == 0 { r.x } else { r.y };
    let enters = (leg.0..=leg.1)
        .find(|&k| {
            let s = Step::of(run, case, k);
            s.front(case)
                .iter()
                .any(|r| coord(r) >= gap.along.0 - RADIUS)
        })
        .expect("the front leaders reach the gap");
    let width = Step::of(run, case, enters).body_width(heading);
    let narrowest = (leg.0..=leg.1)
        .map(|k| Step::of(run, case, k).body_width(heading))
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "{}: {:.2} m wide (bodies) entering the {:.1} m gap at step {enters}, narrowest {narrowest:.2} m",
        case.file, width, gap.gap
    );
    assert!(
        width < gap.gap,
        "swarm {width:.2} m wide (bodies) as it enters a {:.1} m gap at step {enters}",
        gap.gap
    );
    let Some(left) = (enters..=leg.1).find(|&k| {
        let s = Step::of(run, case, k);
        s.leaders.iter().all(|r| coord(r) > gap.along.1 + RADIUS)
    }) else {
        return; // the mission ends with the rear still in the gap
    };
    let restored = (left..=leg.1).any(|k| {
        let w = Step::of(run, case, k).leader_width(heading);
        (w - case.default_width).abs() <= 0.05 * case.default_width
    });
    assert!(
        restored,
        "width not restored after the rear left the gap at step {left}"
    );
}

/// Leader ids in counter-clockwise order around their centroid, starting
/// from the smallest id.
fn cyclic_order(s: &Step) -> Vec<u32> {
    let c = centroid(&s.leaders);
    let mut by_angle: Vec<(f64, u32)> = s
        .leaders
        .iter()
        .map(|r| ((r.y - c.1).atan2(r.x - c.0), r.id))
        .collect();
    by_angle.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ids: Vec<u32> = by_angle.into_iter().map(|(_, id)| id).collect();
    let start = ids.iter().enumerate().min_by_key(|(_, id)| **id).unwrap().0;
    ids[start..].iter().chain(&ids[..start]).copied().collect()
}

/// Displacements of the leaders relative to their centroid between two
/// steps, by id.
fn relative(s: &Step) -> Vec<(u32, P)> {
    let c = centroid(&s.leaders);
    let mut v: Vec<(u32, P)> = s
        .leaders
        .iter()
        .map(|r| (r.id, (r.x - c.0, r.y - c.1)))
        .collect();
    v.sort_by_key(|(id, _)| *id);
    v
}

/// At the turn: same cyclic order before and after, and less travel
/// relative to the centroid while re-forming than rotating would take.
fn check_turn(run: &Run, case: &Case) {
    let goal1 = goal_steps(run)[0];
    let before = Step::of(run, case, goal1);
    let after = Step::of(run, case, last_step(run));
    assert_eq!(
        cyclic_order(&before),
        cyclic_order(&after),
        "the leaders re-ordered"
    );
    let reformed = (goal1 + 1..=last_step(run))
        .find(|&k| Step::of(run, case, k).complete())
        .expect("the formation completes after the turn");
    let h1 = unit(
        centroid(&before.leaders),
        (case.goals[0][0], case.goals[0][1]),
    );
    let end = Step::of(run, case, reformed);
    let g2 = (case.goals[1][0], case.goals[1][1]);
    let h2 = unit(centroid(&end.leaders), g2);
    let turn = (h1.0 * h2.1 - h1.1 * h2.0).atan2(h1.0 * h2.0 + h1.1 * h2.1);
    let (r0, r1) = (relative(&before), relative(&end));
    let ours: f64 = r0
        .iter()
        .zip(&r1)
        .map(|((_, a), (_, b))| (b.0 - a.0).hypot(b.1 - a.1))
        .sum();
    let rotating: f64 = r0
        .iter()
        .map(|(_, a)| 2.0 * a.0.hypot(a.1) * (turn / 2.0).sin().abs())
        .sum();
    assert!(
        ours < rotating,
        "leaders moved {ours:.2} m relative to the centroid re-forming (steps {goal1}-{reformed}); \
         rotating by {:.0}° would take {rotating:.2} m",
        turn.to_degrees()
    );
    eprintln!(
        "turn {:.0}°: re-formed at step {reformed}, leaders moved {ours:.2} m vs {rotating:.2} m rotating",
        turn.to_degrees()
    );
}

fn report(run: &Run, case: &Case) {
    let leaders = run.summary["agents"].as_array().unwrap().iter();
    let leaders =
        leaders.filter(|a| a["final_attribute"].as_u64().unwrap() as u32 > case.followers);
    let worst = leaders
        .map(|a| a["max_tracking_error_m"].as_f64().unwrap())
        .fold(0.0, f64::max);
    eprintln!(
        "{}: {} steps, min separation {:.3} m, min obstacle clearance {:.3} m, max leader tracking error {worst:.3} m",
        case.file,
        last_step(run),
        run.summary["min_separation_m"].as_f64().unwrap(),
        run.summary["min_obstacle_clearance_m"].as_f64().unwrap()
    );
}

#[test]
fn containment_shrinks_through_the_gap_and_restores() {
    let case = &CONTAINMENT;
    let run = up(case.file, "containment", &[]);
    report(&run, case);
    check_mission(&run, case);
    check_contained(&run, case);
    check_scaling(&run, case, &GAP_1, (0, last_step(&run)), (1.0, 0.0));
}

#[test]
fn containment_turn_changes_heading_without_rotating() {
    let case = &TURN;
    let run = up(case.file, "containment-turn", &[]);
    report(&run, case);
    check_mission(&run, case);
    check_contained(&run, case);
    let goal1 = goal_steps(&run)[0];
    check_scaling(&run, case, &GAP_1, (0, goal1), (1.0, 0.0));
    let h2 = unit(case.goals[0].into(), case.goals[1].into());
    check_scaling(&run, case, &GAP_2, (goal1, last_step(&run)), h2);
    check_turn(&run, case);
}

#[test]
fn containment_hexagon_passes_and_turns() {
    let case = &HEXAGON;
    let run = up(case.file, "containment-hexagon", &[]);
    report(&run, case);
    check_mission(&run, case);
    check_contained(&run, case);
    let goal1 = goal_steps(&run)[0];
    check_scaling(&run, case, &GAP_1, (0, goal1), (1.0, 0.0));
    check_turn(&run, case);
}

/// Every bundled containment scenario on the wall clock, all three
/// at once, at 4x real time (50 ms ticks, as tight as LOS's at 1x, and a
/// quarter of the wait): the virtual leader's keeper moves V and everyone
/// follows it. The
/// mission completes, without contact, with the followers contained from the
/// formation's first completion on, in a step count within 15 % of the
/// lock-step flight.
#[test]
fn containment_flies_in_real_time() {
    let cases = [
        (&CONTAINMENT, "containment"),
        (&TURN, "containment-turn"),
        (&HEXAGON, "containment-hexagon"),
    ];
    let flying: Vec<_> = cases
        .iter()
        .map(|(case, name)| {
            let rt = format!("{name}-realtime");
            spawn_up(
                case.file,
                &rt,
                &["--clock", "realtime", "--time-scale", "4"],
            )
        })
        .collect();
    for ((case, name), flying) in cases.iter().zip(flying) {
        let run = finish(flying);
        report(&run, case);
        check_flown(&run, case);
        check_contained(&run, case);
        let lockstep = last_step(&up(case.file, &format!("{name}-lockstep"), &[]));
        let steps = last_step(&run);
        eprintln!("{name}: {steps} steps in real time, {lockstep} in lock-step");
        assert!(
            (steps as f64) <= 1.15 * lockstep as f64,
            "{name}: {steps} steps in real time against {lockstep} in lock-step"
        );
    }
}
