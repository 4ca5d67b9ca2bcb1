use super::validate::finding;
use super::*;

/// The smallest flyable scenario: two LOS vehicles, one goal (also the
/// base of the host tests).
pub(super) const MINIMAL: &str = r#"
name = "t"
method = "los"
dt = 0.05
speed = 1.0
goals = [[5.0, 0.0, 2.0]]

[[formations]]
name = "spread"
slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]

[[vehicles]]
position = [0.0, 0.0, 2.0]

[[vehicles]]
position = [-1.0, 0.0, 2.0]
"#;

fn err(text: &str) -> String {
    Scenario::parse(text, "s.toml").unwrap_err().to_string()
}

#[test]
fn minimal_scenario_loads() {
    let s = Scenario::parse(MINIMAL, "s.toml").unwrap();
    assert_eq!(s.vehicles.len(), 2);
    assert_eq!(s.neighbours(0), vec![1]);
    assert!(s.has_lidar(1));
}

#[test]
fn fixed_attributes_are_all_or_none_and_each_once() {
    let with = |a: &str, b: &str| {
        MINIMAL
            .replacen(
                "position = [0.0, 0.0, 2.0]",
                &format!("position = [0.0, 0.0, 2.0]\n{a}"),
                1,
            )
            .replacen(
                "position = [-1.0, 0.0, 2.0]",
                &format!("position = [-1.0, 0.0, 2.0]\n{b}"),
                1,
            )
    };
    let s = Scenario::parse(&with("attribute = 2", "attribute = 1"), "s.toml").unwrap();
    assert_eq!(s.fixed_attributes(), Some(vec![2, 1]));
    assert_eq!(
        Scenario::parse(MINIMAL, "s.toml")
            .unwrap()
            .fixed_attributes(),
        None
    );
    let e = err(&with("attribute = 1", ""));
    assert!(
        e.contains("vehicles[1].attribute")
            && e.contains("s.toml:16:")
            && e.contains("every vehicle or to none"),
        "{e}"
    );
    let e = err(&with("attribute = 1", "attribute = 1"));
    assert!(
        e.contains("vehicles[1].attribute") && e.contains("already vehicles[0]"),
        "{e}"
    );
    let e = err(&with("attribute = 1", "attribute = 3"));
    assert!(e.contains("3 is not one of 1..=2"), "{e}");
}

#[test]
fn unknown_field_is_named_with_its_line() {
    let e = err(&MINIMAL.replace("speed = 1.0", "speed = 1.0\nsped = 2.0"));
    assert!(
        e.contains("s.toml") && e.contains("sped") && e.contains("line 6"),
        "{e}"
    );
}

#[test]
fn wrong_type_is_named() {
    let e = err(&MINIMAL.replace("dt = 0.05", "dt = \"fast\""));
    assert!(e.contains("dt") && e.contains("line 4"), "{e}");
}

#[test]
fn nan_position_names_vehicle_and_line() {
    let e = err(&MINIMAL.replace("[-1.0, 0.0, 2.0]", "[nan, 0.0, 2.0]"));
    assert!(
        e.contains("vehicles[1].position") && e.contains("s.toml:16"),
        "{e}"
    );
}

#[test]
fn empty_goal_list_is_refused() {
    let e = err(&MINIMAL.replace("[[5.0, 0.0, 2.0]]", "[]"));
    assert!(
        e.contains("`goals`") && e.contains("at least one goal"),
        "{e}"
    );
}

#[test]
fn two_vehicles_at_one_spot_are_refused() {
    let e = err(&MINIMAL.replace("[-1.0, 0.0, 2.0]", "[0.1, 0.0, 2.0]"));
    assert!(
        e.contains("vehicles[1].position") && e.contains("closer"),
        "{e}"
    );
}

#[test]
fn missing_vehicles_are_named() {
    let text: String = MINIMAL.split("[[vehicles]]").next().unwrap().into();
    let e = err(&text);
    assert!(e.contains("vehicles"), "{e}");
}

#[test]
fn formation_without_a_slot_for_a_follower_is_refused() {
    let text = format!("{MINIMAL}\n[[vehicles]]\nposition = [-2.0, 0.0, 2.0]\n");
    let e = err(&text);
    assert!(e.contains("attribute 3"), "{e}");
}

#[test]
fn a_vehicles_quadrotor_table_is_merged_over_the_scenarios() {
    let text = MINIMAL.replace(
        "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]",
        "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]\n\
         quadrotor = { mass = 0.6, controller = { max_tilt_deg = 30.0 } }",
    ) + "\n[quadrotor]\nmass = 0.55\narm_length = 0.2\n\
         [quadrotor.controller]\nmax_tilt_deg = 40.0\nvelocity_p_gain_xy = 3.0\n";
    let s = Scenario::parse(&text, "s.toml").unwrap();
    let own = s.quadrotor_table(1).unwrap();
    assert_eq!(own["mass"].as_float(), Some(0.6));
    assert_eq!(own["arm_length"].as_float(), Some(0.2));
    let c = own["controller"].as_table().unwrap();
    assert_eq!(c["max_tilt_deg"].as_float(), Some(30.0));
    assert_eq!(c["velocity_p_gain_xy"].as_float(), Some(3.0));
    // Vehicle 0 has none of its own: the scenario's table.
    assert_eq!(
        s.quadrotor_table(0).as_ref(),
        s.quadrotor.as_ref().map(|t| t.get_ref())
    );
    // Neither: the defaults.
    let plain = Scenario::parse(MINIMAL, "s.toml").unwrap();
    assert!(plain.quadrotor_table(0).is_none());
}

#[test]
fn a_check_from_elsewhere_gets_the_vehicles_line() {
    let text = MINIMAL.replace(
        "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]",
        "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]\nquadrotor = { mass = -0.6 }",
    );
    let e = Scenario::parse_with(&text, "s.toml", |s| {
        let at = s.vehicles[1].span().start;
        Err(finding(
            "vehicles[1].quadrotor.mass",
            Some(at),
            "must be positive",
        ))
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("s.toml:17: `vehicles[1].quadrotor.mass`: must be positive"),
        "{e}"
    );
}

#[test]
fn braking_defaults_follow_the_dynamics_and_are_checked() {
    let s = Scenario::parse(MINIMAL, "s.toml").unwrap();
    assert_eq!(s.los.braking(DynamicsKind::Kinematic), None);
    assert_eq!(
        s.los.braking(DynamicsKind::Quadrotor),
        Some((QUADROTOR_BRAKE_ACCEL, QUADROTOR_RESPONSE_TIME))
    );
    let set = format!("{MINIMAL}\n[los]\nbrake_accel = 5.0\n");
    let s = Scenario::parse(&set, "s.toml").unwrap();
    assert_eq!(s.los.braking(DynamicsKind::Kinematic), Some((5.0, 0.0)));
    let off = format!("{MINIMAL}\n[los]\nbrake_accel = inf\nresponse_time = 0.0\n");
    let s = Scenario::parse(&off, "s.toml").unwrap();
    assert_eq!(s.los.braking(DynamicsKind::Quadrotor), None);
    let e = err(&format!("{MINIMAL}\n[los]\nbrake_accel = 0.0\n"));
    assert!(e.contains("los.brake_accel"), "{e}");
    let e = err(&format!("{MINIMAL}\n[los]\nresponse_time = -1.0\n"));
    assert!(e.contains("los.response_time"), "{e}");
}

#[test]
fn k_nearest_graph_is_symmetric() {
    let mut text = MINIMAL.to_string();
    for x in 2..6 {
        text.push_str(&format!(
            "\n[[vehicles]]\nposition = [{}.0, 3.0, 2.0]\n",
            -x
        ));
    }
    let slots: Vec<String> = (2..=6)
        .map(|a| format!("{{ attribute = {a}, distance = {a}.0, yaw_deg = 180.0 }}"))
        .collect();
    text = text.replace(
        "slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]",
        &format!("slots = [{}]", slots.join(", ")),
    );
    text.push_str("\n[comms]\ngraph = { k-nearest = 2 }\n");
    let s = Scenario::parse(&text, "s.toml").unwrap();
    for i in 0..6 {
        for j in s.neighbours(i) {
            assert!(s.neighbours(j).contains(&i), "{i} hears {j} but not back");
        }
    }
}

#[test]
fn the_leader_is_attribute_one_in_los_and_the_scenario_s_leaders_in_containment() {
    let los = Scenario::parse(include_str!("../../../scenarios/los-follow.toml"), "s").unwrap();
    let l = los.leadership();
    assert!(l.leads(3, 1) && !l.leads(0, 2));
    assert_eq!(
        (l.label(3, 1), l.label(0, 2)),
        ("3 leader".into(), "0 F2".into())
    );
    let c = include_str!("../../../scenarios/containment.toml");
    let c = Scenario::parse(c, "s").unwrap();
    let l = c.leadership();
    for (id, v) in c.vehicles.iter().enumerate() {
        let leader = v.get_ref().role == VehicleRole::Leader;
        // Whatever the attribute: containment's leaders do not change hands.
        assert_eq!(l.leads(id as u32, 1), leader);
        assert_eq!(l.label(id as u32, 2).contains(" L2"), leader);
    }
}

#[test]
fn real_time_bounds_are_whole_steps_within_them() {
    let rt = RealtimeSpec::default();
    // 0.5 s at dt = 0.2 s: an age of 3 steps is 0.6 s, past the bound.
    assert_eq!(rt.command_timeout_steps(0.2), 2);
    assert_eq!(rt.stale_after_steps(0.2), 2);
    assert_eq!(rt.command_timeout_steps(0.05), 10);
    let tenths = RealtimeSpec {
        command_timeout_s: 0.3,
        stale_after_s: 0.05,
    };
    assert_eq!(tenths.command_timeout_steps(0.1), 3, "not 2.999...");
    assert_eq!(tenths.stale_after_steps(0.1), 1, "at least one step");
}
