//! The `[containment]` table as a file writes it, and the findings that
//! name its fields.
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
    let EdgeList::Listed(edges) = &mut spec.edges else {
        panic!("the thesis table lists its edges")
    };
    edges.retain(|e| !matches!(&e.get_ref().to, AttrRef::Label(s) if s == "F3"));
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
    let field = |extra: &str| finding_with("leaders = 4", &format!("leaders = 4\n{extra}")).field;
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
