//! `gen containment`: L leaders on a regular polygon around F followers,
//! the polygon sized so that `edges = "auto"` (`model::containment::spec::
//! derive`) lays the followers out through the gap, and the derived edges
//! written out for the reader (the loader derives the same numbers from
//! `edges = "auto"`; a test holds them equal).

use std::fmt::Write as _;

use model::containment::attribute::Roster;
use model::containment::derive::{DESIGN_SHARE, DerivedTopology, LayoutNeeds, derive};
use model::containment::polygon::Polygon;

/// Collision radius of the generated vehicles, m.
const RADIUS_M: f64 = 0.15;
/// The spacing margin the generated `clearance` asks for, m.
const SEPARATION_MARGIN_M: f64 = 0.1;
const WALL_MARGIN_M: f64 = 0.35;
/// Width lost per blocked step, m (the listing's).
const WIDTH_STEP_M: f64 = 0.05;
/// V this far ahead of the front edge, m.
const LEAD_M: f64 = 0.8;
/// The swarm narrows to this share of its width for the default gap.
const DEFAULT_SQUEEZE: f64 = 0.6;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub leaders: u16,
    pub followers: u16,
    /// `None`: no chokepoint; `Some(None)`: one the swarm must narrow to
    /// `DEFAULT_SQUEEZE` (0.6) of its width to pass; `Some(Some(w))`: `w` m.
    pub gap: Option<Option<f64>>,
    /// Turn at the first goal towards a second one, degrees.
    pub turn_deg: Option<f64>,
}

/// The derived plan: the polygon, its size, and the derived topology.
struct PolygonPlan {
    polygon: Polygon,
    circumradius: f64,
    derived: DerivedTopology,
}

/// What the generated scenario's layout must keep, through a gap of `gap_m`.
fn needs(gap_m: Option<f64>) -> LayoutNeeds {
    LayoutNeeds {
        pair_m: 2.0 * RADIUS_M + SEPARATION_MARGIN_M,
        wall_distance_m: RADIUS_M + WALL_MARGIN_M,
        width_step_m: WIDTH_STEP_M,
        gap_m,
    }
}

/// The gap `r` asks for, for a polygon `width` m wide (leaders' centres),
/// as the file will write it (half-widths to 0.1 mm).
fn gap_width(r: &Request, width: f64) -> Option<f64> {
    let w = r
        .gap
        .map(|g| g.unwrap_or(DEFAULT_SQUEEZE * width + 2.0 * (RADIUS_M + WALL_MARGIN_M) + 0.1))?;
    Some(2.0 * ((w / 2.0) * 1e4).round() / 1e4)
}

/// The smallest regular polygon (in 0.05 m steps of circumradius, at least
/// 1.5 m) for which `edges = "auto"` lays out `r.followers` followers
/// through the gap `r` asks for, with the margin of [`DESIGN_SHARE`]: a
/// generated swarm is never one that holds only down to exactly its gap.
fn formation(r: &Request) -> PolygonPlan {
    let roster = Roster::new(r.followers, r.leaders).expect("at least 3 leaders");
    // In whole 0.05 m steps, so that the file's two decimals are exact.
    for step in 0u32.. {
        let circumradius = f64::from(150 + 5 * step) / 100.0;
        let polygon = Polygon::regular(usize::from(r.leaders), circumradius, LEAD_M)
            .expect("a regular polygon of >= 3 sides and positive size");
        let (lo, hi) = polygon.lateral_range();
        let derived = derive(roster, &polygon, &needs(gap_width(r, hi - lo)));
        if let Some(derived) = derived.ok().filter(|d| d.share <= DESIGN_SHARE) {
            return PolygonPlan {
                polygon,
                circumradius,
                derived,
            };
        }
    }
    unreachable!("a large enough polygon holds any number of followers")
}

/// The derived edges as a file lists them (weights to six decimals, as
/// `derive` rounds them).
fn edge_lines(out: &mut String, f: &PolygonPlan, r: &Request) {
    let roster = Roster::new(r.followers, r.leaders).expect("at least 3 leaders");
    for e in &f.derived.edges {
        let _ = writeln!(
            out,
            "  {{ to = \"{}\", from = \"{}\", weight = {} }},",
            roster.label(e.to),
            roster.label(e.from),
            e.weight
        );
    }
}

/// Two boxes x in [2, 4] leaving a gap `width` wide centred on y = 0.
fn gap_boxes(width: f64) -> String {
    let h = width / 2.0;
    format!(
        "[[obstacles]]\nmin = [2.0, {h:.4}, 0.0]\nmax = [4.0, {:.4}, 4.0]\n\
         [[obstacles]]\nmin = [2.0, {:.4}, 0.0]\nmax = [4.0, {:.4}, 4.0]\n\n",
        h + 4.0,
        -h - 4.0,
        -h
    )
}

/// The full width of the leaders' polygon, m.
fn full_width(f: &PolygonPlan) -> f64 {
    let (lo, hi) = f.polygon.lateral_range();
    hi - lo
}

/// Followers at their rest points, then leaders at their vertices, with V
/// starting at (`x0`, 0).
fn vehicles(out: &mut String, f: &PolygonPlan, x0: f64) {
    for p in &f.derived.rest {
        let _ = write!(
            out,
            "[[vehicles]]\nposition = [{:.4}, {:.4}, 2.5]\nrole = \"follower\"\n",
            x0 + p.x,
            p.y
        );
    }
    for s in f.polygon.slots() {
        let _ = write!(
            out,
            "[[vehicles]]\nposition = [{:.4}, {:.4}, 2.5]\n",
            x0 + s.at.x,
            s.at.y
        );
    }
}

/// The scenario `r` describes, as TOML.
pub fn scenario(r: &Request) -> String {
    let f = formation(r);
    let (l, m) = (r.leaders, r.followers);
    let start = [-3.0, 0.0, 2.5];
    let depth = LEAD_M + 2.0 * f.circumradius;
    let goal1 = [6.0 + depth, 0.0, 2.5];
    let mut goals = format!("[{:.3}, 0.0, 2.5]", goal1[0]);
    let mut length = goal1[0] - start[0];
    if let Some(t) = r.turn_deg {
        let (s, c) = t.to_radians().sin_cos();
        let _ = write!(goals, ", [{:.3}, {:.3}, 2.5]", goal1[0] + 8.0 * c, 8.0 * s);
        length += 8.0 + depth;
    }
    let gap = gap_width(r, full_width(&f));
    let max_steps = (length / 0.1 * 3.0).ceil() as u64 + 200;
    let mut out = format!(
        "# Generated by `orchestrator gen containment --leaders {l} --followers {m}`:\n\
         # a regular {l}-gon of leaders (circumradius {:.2} m) around {m} followers,\n\
         # the topology and weights derived as `edges = \"auto\"` derives them\n\
         # (model::containment::derive), written out.\n\
         name = \"containment-{l}x{m}\"\n\
         description = \"{l} leaders and {m} followers{}.\"\n\
         method = \"containment\"\ndt = 0.2\nspeed = 0.5\nmax_steps = {max_steps}\n\
         dynamics = \"kinematic\"\ncollision_radius = {RADIUS_M}\n\ngoals = [{goals}]\n\n",
        f.circumradius,
        gap.map_or(String::new(), |w| format!(" through a {w:.2} m gap"))
    );
    if let Some(w) = gap {
        out.push_str(&gap_boxes(w));
    }
    let _ = write!(
        out,
        "[containment]\nfollowers = {m}\nleaders = {l}\nkp = 0.5\nspacing_gain = \"thesis-table\"\n\
         width_step_m = 0.05\nvirtual_start = [{}, {}, {}]\n\
         clearance = {{ separation_margin_m = {SEPARATION_MARGIN_M}, wall_margin_m = {WALL_MARGIN_M} }}\n\
         edges = [\n",
        start[0], start[1], start[2]
    );
    edge_lines(&mut out, &f, r);
    let _ = write!(
        out,
        "]\n\n[containment.polygon]\nshape = \"regular\"\nsides = {l}\ncircumradius = {:.2}\nlead = {LEAD_M}\n\n",
        f.circumradius
    );
    vehicles(&mut out, &f, start[0]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::scenario::Scenario;

    fn parse(text: &str) -> Scenario {
        Scenario::parse_with(text, "gen", world::validate).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn generated_swarms_pass_check_with_their_counts() {
        for (leaders, followers, gap, turn_deg) in [
            (3, 1, Some(None), None),
            (4, 4, None, Some(90.0)),
            (6, 26, Some(None), None),
            (8, 56, Some(Some(5.0)), Some(-45.0)),
        ] {
            let r = Request {
                leaders,
                followers,
                gap,
                turn_deg,
            };
            let s = parse(&scenario(&r));
            assert_eq!(s.vehicles.len(), usize::from(leaders + followers));
            assert_eq!(s.obstacles.len(), if gap.is_some() { 2 } else { 0 });
            assert_eq!(s.goal_list().len(), if turn_deg.is_some() { 2 } else { 1 });
        }
    }

    /// The edges `gen` writes out are the ones `edges = "auto"` derives
    /// from the same file, weight for weight.
    #[test]
    fn written_edges_are_what_auto_derives() {
        for (leaders, followers, gap) in [
            (3, 2, Some(None)),
            (6, 26, Some(None)),
            (8, 56, None),
            (6, 12, Some(Some(2.3))),
            (5, 9, Some(Some(1.6))),
        ] {
            let r = Request {
                leaders,
                followers,
                gap,
                turn_deg: None,
            };
            let text = scenario(&r);
            let start = text.find("edges = [").expect("edges are written out");
            let end = start + text[start..].find("\n]\n").expect("the list ends") + 3;
            let auto = format!("{}edges = \"auto\"\n{}", &text[..start], &text[end..]);
            let spec = |t: &str| parse(t).containment.expect("a containment table");
            let (listed, derived) = (spec(&text), spec(&auto));
            assert_eq!(
                listed.topology().unwrap(),
                derived.topology().unwrap(),
                "{r:?}"
            );
        }
    }
}
