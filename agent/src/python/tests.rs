//! The Python path against the real runner and `python3`: the LOS port
//! (`examples/python/los_follower.py`) decides bit for bit as
//! `agent::los` on the same inputs, and a method that raises fails in
//! the words the run ends with.

use std::path::PathBuf;

use model::scenario::Scenario;
use nalgebra::Vector3;
use shared::clock::ClockMode;
use shared::msg::{Beacon, BeaconFlags, Failure, Stamp};

use super::{PythonMethod, PythonSetup};
use model::los::method::LeaderFollower;
use model::method::{Method, Own};
use model::neighbours::Neighbours;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// los-follow flown by `class` of `file`, and the setup of vehicle `id`.
fn python_los_follow(file: &str, class: &str, settings: &str) -> (Scenario, PythonSetup) {
    let text = std::fs::read_to_string(root().join("scenarios/los-follow.toml")).unwrap();
    let text = format!(
        "{}\n[python]\nfile = {:?}\nclass = {class:?}\nsettings = {settings}\n",
        text.replace("method = \"los\"", "method = \"python\""),
        root().join(file).display().to_string()
    );
    let s = Scenario::parse(&text, "los-follow-python.toml").unwrap();
    let setup = PythonSetup {
        source: root().join(file),
        scenario_file: PathBuf::from("los-follow-python.toml"),
        scenario_text: text,
        last_words: None,
        neighbours: vec![0, 2, 3, 4],
    };
    (s, setup)
}

fn beacon(id: u32, step: u64, p: [f64; 3], v: [f64; 3]) -> Beacon {
    Beacon {
        id,
        stamp: Stamp { step, sent_ns: 0 },
        attribute: if id == 0 { 1 } else { 0 },
        position: p,
        velocity: v,
        gap_m: f64::INFINITY,
        reference_step: u64::MAX,
        ..Default::default()
    }
}

fn own(step: u64, p: [f64; 3], v: [f64; 3]) -> Own {
    Own {
        id: 1,
        step,
        position: shared::msg::v3(p),
        velocity: shared::msg::v3(v),
        yaw: 0.3,
    }
}

/// The leader (0) flies +x and turns; the others fly along.
fn heard(n: &mut Neighbours, step: u64) {
    let t = step as f64 * 0.05;
    let leader = [-4.0 + t, 0.3 * t * t, 2.2];
    n.accept(0, beacon(0, step, leader, [1.0, 0.6 * t, 0.0]), step);
    n.accept(
        2,
        beacon(2, step, [-5.0 + t, -0.6, 2.5], [1.0, 0.0, 0.0]),
        step,
    );
    n.accept(
        3,
        beacon(3, step, [-5.2 + t, 0.45, 2.5], [0.9, 0.1, 0.0]),
        step,
    );
    n.accept(
        4,
        beacon(4, step, [-6.0 + t, -1.3, 2.5], [0.5, 0.2, 0.0]),
        step,
    );
}

#[test]
fn the_python_los_port_decides_bit_for_bit_as_the_rust_method() {
    let (s, setup) = python_los_follow("examples/python/los_follower.py", "LosFollower", "{}");
    let mut py = PythonMethod::start(&s, 1, ClockMode::Lockstep, &setup).unwrap();
    let mut rust = LeaderFollower::new(&s, 1);
    let goals = [Vector3::new(5.0, -0.15, 2.5)];
    let mut n = Neighbours::new([0, 2, 3, 4], 5);
    let mut avoided = false;
    for step in 0..10u64 {
        let t = step as f64 * 0.05;
        // From step 6 within the avoidance radius of the leader.
        let y = if step >= 6 { -0.4 } else { -1.1 };
        let me = own(step, [-4.2 + 0.9 * t, y, 2.5], [0.9, 0.05, 0.0]);
        py.observe(&me, None, &n, &goals);
        rust.observe(&me, None, &n, &goals);
        let (a, b) = (py.beacon(&me), rust.beacon(&me));
        assert_eq!(
            (a.attribute, a.formation, a.flags, a.assignment_hash),
            (b.attribute, b.formation, b.flags, b.assignment_hash),
            "step {step}"
        );
        assert_eq!(a.tracking_error, b.tracking_error, "step {step}");
        assert_eq!(
            (a.reference, a.reference_step),
            (b.reference, b.reference_step)
        );
        heard(&mut n, step);
        let (vp, vr) = (py.decide(&me, &n, &goals), rust.decide(&me, &n, &goals));
        assert_eq!(vp, vr, "step {step}: Python {vp:?}, Rust {vr:?}");
        avoided |= rust.beacon(&me).flags.contains(BeaconFlags::AVOIDING);
    }
    assert!(avoided, "no step tried eq. 3.15-3.16");
    assert_eq!(py.failure(), None);
}

#[test]
fn a_method_that_raises_fails_naming_the_exception_and_its_line() {
    let (s, mut setup) = python_los_follow(
        "tests/fixtures/python/failing.py",
        "Failing",
        "{ fail = \"raise\", agent = 1, at_step = 2 }",
    );
    let words = tempfile_path("agent-1.why");
    setup.last_words = Some(words.clone());
    let mut m = PythonMethod::start(&s, 1, ClockMode::Lockstep, &setup).unwrap();
    let goals = [Vector3::new(5.0, -0.15, 2.5)];
    let mut n = Neighbours::new([0, 2, 3, 4], 5);
    for step in 0..4u64 {
        let me = own(step, [-4.2, -1.1, 2.5], [0.0; 3]);
        m.observe(&me, None, &n, &goals);
        let b = m.beacon(&me);
        assert_eq!(
            b.flags.contains(BeaconFlags::FAILED),
            step > 2,
            "step {step}"
        );
        heard(&mut n, step);
        let v = m.decide(&me, &n, &goals);
        assert!(v.iter().all(|c| c.is_finite()));
    }
    let line = std::fs::read_to_string(root().join("tests/fixtures/python/failing.py"))
        .unwrap()
        .lines()
        .position(|l| l.contains("# fails:raise"))
        .unwrap()
        + 1;
    let why = format!("raised ZeroDivisionError at failing.py:{line}");
    assert_eq!(m.failure(), Some(why.as_str()));
    assert_eq!(std::fs::read_to_string(&words).unwrap(), why);
    let b = m.beacon(&own(4, [0.0; 3], [0.0; 3]));
    assert_eq!(Failure::from_code(b.failure), Some(Failure::Method));
}

/// A fresh path under the target folder.
fn tempfile_path(name: &str) -> PathBuf {
    let dir = root()
        .join("target/test-runs")
        .join(format!("python-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}
