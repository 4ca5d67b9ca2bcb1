//! The scenario file's `[containment]` table (thesis ch. 5-6)
//! and the checks that make a containment scenario flyable before any
//! process starts.
//!
//! It is checked with the laws' own types: the attribute numbering
//! ([`attribute`](super::attribute)), the interaction topology
//! (`topology`; written out, or derived by
//! [`derive`](super::derive)) and the leader polygon
//! ([`polygon`](super::polygon)).
//!
//! Attributes are written as the thesis labels them, `"F1"`..`"F4"`,
//! `"L5"`..`"L8"`, `"V"`, or as bare attribute numbers:
//!
//! ```toml
//! [containment]
//! followers = 4
//! leaders = 4
//! kp = 0.5                      # optional, eq. 5.1
//! spacing_gain = "thesis-table" # optional: "off" | "thesis-table" (listing B.7)
//! width_step_m = 0.05           # optional: width lost per blocked step
//! ignore_radius_m = 0.3         # optional: a return this close to a known vehicle is that vehicle
//! virtual_start = [-4.1, 0.0, 2.5] # optional: V's initial position
//! clearance = { separation_margin_m = 0.1, wall_margin_m = 0.1 } # optional
//! edges = [                    # optional: "auto" or left out derives them (`derive`)
//!   { to = "F1", from = "F2", weight = 0.1 },
//!   { to = "L5", from = "V", weight = 0.2 },
//!   # ...
//! ]
//!
//! [containment.polygon]         # vertices relative to V: x forward, y left
//! shape = "thesis-rectangle"
//! x1 = 2.0
//! y1 = 3.0
//! x2 = 0.8
//! # or: shape = "regular", sides = 6, circumradius = 1.5, lead = 0.8
//! # or: shape = "vertices", counter-clockwise from the front-right leader:
//! #     vertices = [{ leader = "L5", x = -0.8, y = -1.5 }, { leader = "L6", x = -0.8, y = 1.5 }, ...]
//! ```
//!
//! V's speed and the control period are the scenario's `speed` and `dt`;
//! the vehicles' collision radius is its `collision_radius`.

use std::fmt;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use toml::Spanned;

use super::attribute::{Attribute, Post, Roster};
use super::edge_list::EdgeList;
use super::polygon::{Polygon, PolygonError, Slot};
use super::topology::{Edge, EdgeProblem, Topology, TopologyError};
use crate::scenario::{Finding, MethodKind, Scenario, VehicleRole};

/// k_p of eq. 5.1 in listing B.1.
pub const THESIS_KP: f64 = 0.5;
/// Width lost per blocked step (listing B.1: `y1 −= weight_loss`, 0.05 m).
pub const THESIS_WIDTH_STEP_M: f64 = 0.05;
/// Listing B.2: a return within 0.3 m of another vehicle is that vehicle.
pub const LISTING_IGNORE_RADIUS_M: f64 = 0.3;

/// An attribute as written: `"F3"`, `"L5"`, `"V"` or `3`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AttrRef {
    Number(u16),
    Label(String),
}

impl fmt::Display for AttrRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Number(n) => write!(f, "{n}"),
            Self::Label(s) => write!(f, "{s:?}"),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeSpec {
    pub to: AttrRef,
    pub from: AttrRef,
    pub weight: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VertexSpec {
    pub leader: AttrRef,
    pub x: f64,
    pub y: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PolygonSpec {
    ThesisRectangle {
        x1: f64,
        y1: f64,
        x2: f64,
    },
    Regular {
        sides: usize,
        circumradius: f64,
        lead: f64,
    },
    Vertices {
        vertices: Vec<VertexSpec>,
    },
}

/// Whether leaders use the eq. 5.7 gain of listing B.7.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpacingGain {
    /// s = 1: the plain eq. 5.1 law on the geometry in force.
    Off,
    /// Listing B.7's table: lateral gain from the front pair's lateral
    /// spacing, longitudinal gain from the front-right leader and the next
    /// vertex clockwise (L5-L7 in the thesis), in the local frame.
    #[default]
    ThesisTable,
}

/// How far apart bodies must stay, beyond touching (the radius is the
/// scenario's `collision_radius`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClearanceSpec {
    /// Pairs stay ≥ 2·radius + this apart when the swarm narrows.
    pub separation_margin_m: f64,
    /// Vehicle surfaces stay ≥ this from a wall in a chokepoint.
    pub wall_margin_m: f64,
}

impl Default for ClearanceSpec {
    fn default() -> Self {
        Self {
            separation_margin_m: 0.1,
            wall_margin_m: 0.1,
        }
    }
}

fn default_kp() -> f64 {
    THESIS_KP
}

fn default_width_step() -> f64 {
    THESIS_WIDTH_STEP_M
}

fn default_ignore_radius() -> f64 {
    LISTING_IGNORE_RADIUS_M
}

/// The `[containment]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainmentSpec {
    pub followers: u16,
    pub leaders: u16,
    /// Written out, or `"auto"` / left out: derived by the loader.
    #[serde(default)]
    pub edges: EdgeList,
    pub polygon: PolygonSpec,
    #[serde(default = "default_kp")]
    pub kp: f64,
    #[serde(default)]
    pub spacing_gain: SpacingGain,
    #[serde(default = "default_width_step")]
    pub width_step_m: f64,
    #[serde(default = "default_ignore_radius")]
    pub ignore_radius_m: f64,
    /// V's initial position; none: where the front pair's constraints hold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub virtual_start: Option<[f64; 3]>,
    #[serde(default)]
    pub clearance: ClearanceSpec,
}

/// Why a `[containment]` table does not describe a formation.
#[derive(Debug, Error, PartialEq)]
pub enum SpecError {
    #[error("edge {index}: {problem}")]
    Edge { index: usize, problem: String },
    #[error("polygon vertex {index}: {problem}")]
    Vertex { index: usize, problem: String },
    #[error("{what} must be finite and > 0, got {value}")]
    NotPositive { what: &'static str, value: f64 },
    #[error(transparent)]
    Topology(#[from] TopologyError),
    #[error(transparent)]
    Polygon(#[from] PolygonError),
    #[error("edges = \"auto\" is derived when the scenario is loaded (Scenario::parse)")]
    NotDerived,
}

impl AttrRef {
    pub fn label(a: Attribute, roster: Roster) -> Self {
        Self::Label(roster.label(a))
    }

    /// Resolves against the roster; a label's letter must match the role.
    pub fn resolve(&self, roster: Roster) -> Result<Attribute, String> {
        let (number, letter) = match self {
            Self::Number(n) => (*n, None),
            Self::Label(s) if s == "V" => return Ok(roster.virtual_leader()),
            Self::Label(s) => parse_label(s)?,
        };
        let a = Attribute::new(number).ok_or("attribute numbers start at 1")?;
        let role = roster
            .post(a)
            .ok_or_else(|| format!("{number} is not an attribute of this swarm"))?;
        match (letter, role) {
            (Some('F'), Post::Follower) | (Some('L'), Post::Leader(_)) | (None, _) => Ok(a),
            _ => Err(format!(
                "{self} names {}, not what its letter says",
                roster.label(a)
            )),
        }
    }

    /// As written, for error messages: `L9`, or a number's label.
    fn written(&self, roster: Roster) -> String {
        match self {
            Self::Label(s) => s.clone(),
            Self::Number(n) => Attribute::new(*n).map_or(n.to_string(), |a| roster.label(a)),
        }
    }
}

fn parse_label(s: &str) -> Result<(u16, Option<char>), String> {
    let mut chars = s.chars();
    let letter = chars.next().filter(|c| matches!(c, 'F' | 'L'));
    let number = chars.as_str().parse::<u16>().ok();
    match (letter, number) {
        (Some(l), Some(n)) => Ok((n, Some(l))),
        _ => Err(format!("{s:?} is not F<n>, L<n>, V or a number")),
    }
}

fn positive(what: &'static str, value: f64) -> Result<f64, SpecError> {
    if is_positive(value) {
        Ok(value)
    } else {
        Err(SpecError::NotPositive { what, value })
    }
}

impl ContainmentSpec {
    pub fn roster(&self) -> Result<Roster, SpecError> {
        Roster::new(self.followers, self.leaders).map_err(|e| TopologyError::from(e).into())
    }

    /// The validated interaction topology (fig. 5.3 rules).
    pub fn topology(&self) -> Result<Topology, SpecError> {
        let roster = self.roster()?;
        let EdgeList::Listed(listed) = &self.edges else {
            return Err(SpecError::NotDerived);
        };
        let edges = listed
            .iter()
            .enumerate()
            .map(|(k, e)| edge(roster, k, e.get_ref()))
            .collect::<Result<_, _>>()?;
        Ok(Topology::new(self.followers, self.leaders, edges)?)
    }

    /// The validated leader polygon.
    pub fn polygon(&self) -> Result<Polygon, SpecError> {
        self.polygon.build(self.roster()?)
    }

    /// The gains and steps that must be positive, checked.
    pub fn kp(&self) -> Result<f64, SpecError> {
        positive("kp", self.kp)
    }

    pub fn width_step(&self) -> Result<f64, SpecError> {
        positive("width_step_m", self.width_step_m)
    }

    /// The thesis set-up (fig. 5.3, listing B.4) as a scenario would write it.
    pub fn thesis() -> Self {
        let t = Topology::thesis();
        let r = t.roster();
        let edges = t
            .edges()
            .iter()
            .map(|e| {
                Spanned::new(
                    0..0,
                    EdgeSpec {
                        to: AttrRef::label(e.to, r),
                        from: AttrRef::label(e.from, r),
                        weight: e.weight,
                    },
                )
            })
            .collect();
        Self {
            followers: 4,
            leaders: 4,
            edges: EdgeList::Listed(edges),
            polygon: PolygonSpec::ThesisRectangle {
                x1: 2.0,
                y1: 3.0,
                x2: 0.8,
            },
            kp: THESIS_KP,
            spacing_gain: SpacingGain::ThesisTable,
            width_step_m: THESIS_WIDTH_STEP_M,
            ignore_radius_m: LISTING_IGNORE_RADIUS_M,
            virtual_start: None,
            clearance: ClearanceSpec::default(),
        }
    }
}

fn edge(roster: Roster, k: usize, e: &EdgeSpec) -> Result<Edge, SpecError> {
    let problem = |p: String| SpecError::Edge {
        index: k + 1,
        problem: p,
    };
    let to = e.to.resolve(roster).map_err(problem)?;
    let from = e.from.resolve(roster).map_err(problem)?;
    Ok(Edge {
        to,
        from,
        weight: e.weight,
    })
}

impl PolygonSpec {
    pub fn build(&self, roster: Roster) -> Result<Polygon, SpecError> {
        Ok(match self {
            Self::ThesisRectangle { x1, y1, x2 } => Polygon::thesis_rectangle(*x1, *y1, *x2)?,
            Self::Regular {
                sides,
                circumradius,
                lead,
            } => Polygon::regular(*sides, *circumradius, *lead)?,
            Self::Vertices { vertices } => {
                let slots = vertices.iter().enumerate().map(|(k, v)| slot(roster, k, v));
                Polygon::new(slots.collect::<Result<_, _>>()?)?
            }
        })
    }
}

fn slot(roster: Roster, k: usize, v: &VertexSpec) -> Result<Slot, SpecError> {
    let problem = |p: String| SpecError::Vertex {
        index: k + 1,
        problem: p,
    };
    let a = v.leader.resolve(roster).map_err(problem)?;
    match roster.post(a) {
        Some(Post::Leader(leader)) => Ok(Slot {
            leader,
            at: Vector2::new(v.x, v.y),
        }),
        _ => Err(problem(format!("{} is not a leader", roster.label(a)))),
    }
}

fn finding(field: impl Into<String>, at: Option<usize>, message: impl Into<String>) -> Finding {
    Finding {
        field: field.into(),
        at,
        message: message.into(),
    }
}

/// `Scenario::validate`'s containment check: a containment scenario needs
/// a valid `[containment]` table that matches its vehicles.
pub fn validate_scenario(s: &Scenario) -> Result<(), Finding> {
    if s.method != MethodKind::Containment {
        return Ok(());
    }
    let Some(spec) = &s.containment else {
        return Err(finding(
            "containment",
            None,
            "method = \"containment\" needs a [containment] table (followers, leaders, edges, polygon)",
        ));
    };
    let roles: Vec<VehicleRole> = s.vehicles.iter().map(|v| v.get_ref().role).collect();
    spec.validate(&roles)
}

impl ContainmentSpec {
    /// What makes the table flyable with vehicles of `roles` (file order):
    /// counts that match the roles, the topology rules of fig. 5.3, a sane
    /// polygon with one vertex per leader, positive gains and margins.
    pub fn validate(&self, roles: &[VehicleRole]) -> Result<(), Finding> {
        self.validate_counts(roles)?;
        let roster = self
            .roster()
            .map_err(|e| finding("containment.leaders", None, e.to_string()))?;
        self.validate_edges(roster)?;
        self.validate_polygon()?;
        self.validate_numbers()
    }

    fn validate_counts(&self, roles: &[VehicleRole]) -> Result<(), Finding> {
        let count = |r| roles.iter().filter(|x| **x == r).count();
        for (field, written, role) in [
            (
                "containment.followers",
                self.followers,
                VehicleRole::Follower,
            ),
            ("containment.leaders", self.leaders, VehicleRole::Leader),
        ] {
            let found = count(role);
            if usize::from(written) != found {
                return Err(finding(
                    field,
                    None,
                    format!(
                        "says {written} but the scenario has {found} vehicle(s) with role = \"{}\"",
                        if role == VehicleRole::Follower {
                            "follower"
                        } else {
                            "leader"
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Each edge on its own, then the whole graph (paths from V and leaders).
    /// `"auto"` edges are checked as they are derived (`derive`).
    fn validate_edges(&self, roster: Roster) -> Result<(), Finding> {
        let EdgeList::Listed(listed) = &self.edges else {
            return Ok(());
        };
        let mut edges = Vec::with_capacity(listed.len());
        for (k, e) in listed.iter().enumerate() {
            let at = Some(e.span().start);
            let field = self.edge_field(roster, k);
            let resolved = edge(roster, k, e.get_ref()).map_err(|err| match err {
                SpecError::Edge { problem, .. } => finding(&field, at, problem),
                other => finding(&field, at, other.to_string()),
            })?;
            edges.push(resolved);
        }
        Topology::new(self.followers, self.leaders, edges)
            .map(|_| ())
            .map_err(|e| self.topology_finding(roster, e))
    }

    /// `containment.edges[3] (F2 <- L9)`, 0-based as the other fields.
    fn edge_field(&self, roster: Roster, k: usize) -> String {
        let e = self.edges.listed()[k].get_ref();
        format!(
            "containment.edges[{k}] ({} <- {})",
            e.to.written(roster),
            e.from.written(roster)
        )
    }

    fn topology_finding(&self, roster: Roster, e: TopologyError) -> Finding {
        match e {
            TopologyError::Edge { index, problem, .. } => {
                let k = index - 1;
                let message = match problem {
                    EdgeProblem::Duplicate { first } => {
                        format!("repeats containment.edges[{}]", first - 1)
                    }
                    p => p.to_string(),
                };
                let at = self.edges.listed().get(k).map(|s| s.span().start);
                finding(self.edge_field(roster, k), at, message)
            }
            other => finding("containment.edges", None, other.to_string()),
        }
    }

    fn validate_polygon(&self) -> Result<(), Finding> {
        let polygon = self
            .polygon()
            .map_err(|e| finding("containment.polygon", None, e.to_string()))?;
        if polygon.len() != usize::from(self.leaders) {
            return Err(finding(
                "containment.polygon",
                None,
                format!(
                    "has {} vertices but there are {} leaders: one vertex per leader",
                    polygon.len(),
                    self.leaders
                ),
            ));
        }
        Ok(())
    }

    fn validate_numbers(&self) -> Result<(), Finding> {
        let gains = [
            ("containment.kp", self.kp),
            ("containment.width_step_m", self.width_step_m),
            ("containment.ignore_radius_m", self.ignore_radius_m),
        ];
        first_breaking(&gains, is_positive, "a positive number")?;
        let c = &self.clearance;
        let margins = [
            (
                "containment.clearance.separation_margin_m",
                c.separation_margin_m,
            ),
            ("containment.clearance.wall_margin_m", c.wall_margin_m),
        ];
        first_breaking(&margins, |v| v.is_finite() && v >= 0.0, "finite and >= 0")?;
        match self.virtual_start {
            Some(p) if !p.iter().all(|x| x.is_finite()) => Err(finding(
                "containment.virtual_start",
                None,
                "must be finite numbers",
            )),
            _ => Ok(()),
        }
    }
}

fn is_positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// The first of `fields` whose value is not `ok`, as "must be `rule`".
fn first_breaking(fields: &[(&str, f64)], ok: fn(f64) -> bool, rule: &str) -> Result<(), Finding> {
    match fields.iter().find(|(_, v)| !ok(*v)) {
        Some((field, v)) => Err(finding(*field, None, format!("must be {rule}, got {v}"))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;
