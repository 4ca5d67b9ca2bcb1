//! The scenario file's `[containment]` table (thesis ch. 5-6)
//! and the checks that make a containment scenario flyable before any
//! process starts.
//!
//! The attribute numbering ([`attribute`](crate::containment_spec::attribute)), the interaction topology
//! ([`topology`](crate::containment_spec::topology)) and the leader polygon ([`polygon`](crate::containment_spec::polygon)) live here because
//! validating a scenario needs them; the agents' control laws build on the
//! same types (`agent::containment` re-exports them).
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
//! edges = [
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

pub mod attribute;
pub mod polygon;
pub mod topology;

use std::fmt;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use toml::Spanned;

use crate::scenario::{Finding, MethodKind, Scenario, VehicleRole};
use attribute::{Attribute, Post, Roster};
use polygon::{Polygon, PolygonError, Slot};
use topology::{Edge, EdgeProblem, Topology, TopologyError};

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
    pub edges: Vec<Spanned<EdgeSpec>>,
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
        let edges = self
            .edges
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
            edges,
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
    fn validate_edges(&self, roster: Roster) -> Result<(), Finding> {
        let mut edges = Vec::with_capacity(self.edges.len());
        for (k, e) in self.edges.iter().enumerate() {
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
        let e = self.edges[k].get_ref();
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
                let at = self.edges.get(k).map(|s| s.span().start);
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
mod tests {
    use super::*;

    const THESIS_TOML: &str = r#"
        [containment]
        followers = 4
        leaders = 4
        edges = [
          { to = "F1", from = "F2", weight = 0.1 }, { to = "F1", from = "F3", weight = 0.1 },
          { to = "F1", from = "L5", weight = 0.3 }, { to = "F1", from = "L7", weight = 0.1 },
          { to = "F2", from = "F1", weight = 0.1 }, { to = "F2", from = "F4", weight = 0.1 },
          { to = "F2", from = "L6", weight = 0.3 }, { to = "F2", from = "L8", weight = 0.1 },
          { to = "F3", from = "F1", weight = 0.1 }, { to = "F3", from = "F2", weight = 0.1 },
          { to = "F3", from = "L5", weight = 0.1 }, { to = "F3", from = "L7", weight = 0.2 },
          { to = "F4", from = "F1", weight = 0.1 }, { to = "F4", from = "F2", weight = 0.1 },
          { to = "F4", from = "L6", weight = 0.1 }, { to = "F4", from = "L8", weight = 0.2 },
          { to = "L5", from = "L6", weight = 0.1 }, { to = "L5", from = "L7", weight = 0.2 },
          { to = "L5", from = "V", weight = 0.2 },
          { to = "L6", from = "L5", weight = 0.1 }, { to = "L6", from = "L8", weight = 0.2 },
          { to = 6, from = 9, weight = 0.2 },
          { to = "L7", from = "L5", weight = 0.2 }, { to = "L7", from = "L8", weight = 0.1 },
          { to = "L8", from = "L6", weight = 0.2 }, { to = "L8", from = "L7", weight = 0.1 },
        ]

        [containment.polygon]
        shape = "thesis-rectangle"
        x1 = 2.0
        y1 = 3.0
        x2 = 0.8
    "#;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        containment: ContainmentSpec,
    }

    #[derive(Serialize)]
    struct FileOut {
        containment: ContainmentSpec,
    }

    fn parse(text: &str) -> Result<ContainmentSpec, toml::de::Error> {
        toml::from_str::<File>(text).map(|f| f.containment)
    }

    fn roles() -> Vec<VehicleRole> {
        [VehicleRole::Leader; 4]
            .into_iter()
            .chain([VehicleRole::Follower; 4])
            .collect()
    }

    fn finding_of(text: &str) -> Finding {
        parse(text).unwrap().validate(&roles()).unwrap_err()
    }

    /// The finding for the thesis table with `from` written as `to`.
    fn finding_with(from: &str, to: &str) -> Finding {
        finding_of(&THESIS_TOML.replace(from, to))
    }

    /// That finding is `message` at `field`.
    fn assert_refused(from: &str, to: &str, field: &str, message: &str) {
        let f = finding_with(from, to);
        assert_eq!((f.field.as_str(), f.message.as_str()), (field, message));
    }

    #[test]
    fn thesis_toml_is_the_thesis_set_up() {
        let spec = parse(THESIS_TOML).unwrap();
        assert_eq!(spec.topology().unwrap(), Topology::thesis());
        assert_eq!(spec.polygon().unwrap(), Polygon::thesis());
        assert_eq!(spec.validate(&roles()), Ok(()));
    }

    #[test]
    fn thesis_spec_round_trips_through_toml() {
        let text = toml::to_string(&FileOut {
            containment: ContainmentSpec::thesis(),
        })
        .unwrap();
        assert_eq!(parse(&text).unwrap(), ContainmentSpec::thesis());
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let text = THESIS_TOML.replace("x2 = 0.8", "x2 = 0.8\nz = 1.0");
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains("unknown field `z`"), "{e}");
        let text = THESIS_TOML.replace("weight = 0.3 }", "weight = 0.3, colour = 1 }");
        assert!(parse(&text).is_err());
    }

    #[test]
    fn bad_label_names_the_edge() {
        let f = finding_with(r#"{ to = "F1", from = "L7""#, r#"{ to = "F1", from = "F7""#);
        assert_eq!(f.field, "containment.edges[3] (F1 <- F7)");
        assert_eq!(f.message, r#""F7" names L7, not what its letter says"#);
        assert!(f.at.is_some());
    }

    #[test]
    fn out_of_range_attribute_names_the_edge() {
        assert_refused(
            r#"{ to = "F2", from = "L6", weight = 0.3 }"#,
            r#"{ to = "F2", from = "L10", weight = 0.3 }"#,
            "containment.edges[6] (F2 <- L10)",
            "10 is not an attribute of this swarm",
        );
    }

    #[test]
    fn bad_weight_names_the_edge() {
        for w in ["-1.0", "0.0", "nan", "inf"] {
            let f = finding_with(
                r#"{ to = "F1", from = "F2", weight = 0.1 }"#,
                &format!(r#"{{ to = "F1", from = "F2", weight = {w} }}"#),
            );
            assert_eq!(f.field, "containment.edges[0] (F1 <- F2)", "{w}");
            assert!(f.message.starts_with("weight "), "{}", f.message);
        }
    }

    #[test]
    fn role_rules_name_the_edge() {
        assert_refused(
            r#"{ to = "L7", from = "L8", weight = 0.1 }"#,
            r#"{ to = "L7", from = "F3", weight = 0.1 }"#,
            "containment.edges[23] (L7 <- F3)",
            "a leader's neighbours must be V or leaders",
        );
        let f = finding_with(
            r#"{ to = "F1", from = "F2", weight = 0.1 }"#,
            r#"{ to = "F1", from = "V", weight = 0.1 }"#,
        );
        assert_eq!(f.field, "containment.edges[0] (F1 <- V)");
        assert!(f.message.starts_with("a follower's neighbours"), "{f:?}");
    }

    #[test]
    fn duplicate_edge_names_both() {
        assert_refused(
            r#"{ to = "F1", from = "F3", weight = 0.1 }"#,
            r#"{ to = "F1", from = "F2", weight = 0.2 }"#,
            "containment.edges[1] (F1 <- F2)",
            "repeats containment.edges[0]",
        );
    }

    #[test]
    fn unreachable_follower_is_named() {
        let mut spec = parse(THESIS_TOML).unwrap();
        spec.edges
            .retain(|e| !matches!(&e.get_ref().to, AttrRef::Label(s) if s == "F3"));
        let f = spec.validate(&roles()).unwrap_err();
        assert_eq!(f.field, "containment.edges");
        assert_eq!(
            f.message,
            "follower F3 has no directed path from any leader"
        );
    }

    #[test]
    fn counts_must_match_roles() {
        let spec = parse(THESIS_TOML).unwrap();
        let mut r = roles();
        r[7] = VehicleRole::Leader;
        let f = spec.validate(&r).unwrap_err();
        assert_eq!(f.field, "containment.followers");
        assert!(
            f.message.contains("3 vehicle(s) with role = \"follower\""),
            "{f:?}"
        );
    }

    #[test]
    fn polygon_must_be_sane_and_match_leaders() {
        let f = finding_with("y1 = 3.0", "y1 = -3.0");
        assert_eq!(f.field, "containment.polygon");
        assert!(f.message.contains("y1"), "{f:?}");
        let f = finding_with(
            "shape = \"thesis-rectangle\"\n        x1 = 2.0\n        y1 = 3.0\n        x2 = 0.8",
            "shape = \"regular\"\n        sides = 5\n        circumradius = 1.5\n        lead = 0.8",
        );
        assert!(
            f.message.contains("5 vertices but there are 4 leaders"),
            "{f:?}"
        );
    }

    #[test]
    fn vertices_and_regular_shapes() {
        let text = THESIS_TOML.replace(
            "shape = \"thesis-rectangle\"\n        x1 = 2.0\n        y1 = 3.0\n        x2 = 0.8",
            r#"shape = "vertices"
        vertices = [
          { leader = "L5", x = -0.8, y = -1.5 }, { leader = "L6", x = -0.8, y = 1.5 },
          { leader = "L8", x = -2.8, y = 1.5 }, { leader = 7, x = -2.8, y = -1.5 },
        ]"#,
        );
        assert_eq!(parse(&text).unwrap().polygon().unwrap(), Polygon::thesis());
        let hex = PolygonSpec::Regular {
            sides: 6,
            circumradius: 1.5,
            lead: 0.8,
        };
        assert_eq!(hex.build(Roster::new(3, 6).unwrap()).unwrap().len(), 6);
        let wrong = PolygonSpec::Vertices {
            vertices: vec![VertexSpec {
                leader: AttrRef::Number(1),
                x: 0.0,
                y: 0.0,
            }],
        };
        assert_eq!(
            wrong.build(Roster::THESIS).unwrap_err().to_string(),
            "polygon vertex 1: F1 is not a leader"
        );
    }

    #[test]
    fn gains_and_margins_are_checked() {
        let field =
            |extra: &str| finding_with("leaders = 4", &format!("leaders = 4\n{extra}")).field;
        assert_eq!(field("kp = 0.0"), "containment.kp");
        assert_eq!(
            field("clearance = { wall_margin_m = -0.1 }"),
            "containment.clearance.wall_margin_m"
        );
        assert_eq!(
            field("virtual_start = [nan, 0.0, 2.0]"),
            "containment.virtual_start"
        );
    }
}
