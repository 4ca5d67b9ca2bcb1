//! Property tests: every bundled scenario, mutated in structured ways (wrong
//! types, NaN and ±inf, negative/zero/huge numbers, huge counts, missing and
//! duplicated tables and lines, unknown keys, out-of-range attributes and
//! ids, obstacles over vehicles), is either refused with the file, the field
//! and the line, or is a scenario the processes can fly. Loading never
//! panics and never hangs.
//!
//! CI runs `DEFAULT_CASES` cases per scenario; a longer run is
//! `PROPTEST_CASES=10000 cargo test --release -p swarmpass-shared --lib fuzz`
//! (README, "Robustness"). `PROPTEST_RNG_SEED` picks another fixed seed.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

use super::{MAX_DT, MAX_SPEED, MIN_DT, Scenario, ScenarioError};

const DEFAULT_CASES: u32 = 300;
/// Far beyond any parse (milliseconds); only a hang reaches it.
const HANG: Duration = Duration::from_secs(60);

/// A value put where another was.
#[derive(Debug, Clone)]
enum Junk {
    Float(f64),
    Int(i64),
    Str,
    Bool,
    EmptyArray,
    EmptyTable,
}

/// One structural change to the document; `at` picks a node among all of
/// them (tables, arrays, leaves, in document order).
#[derive(Debug, Clone)]
enum Mutation {
    Replace {
        at: usize,
        with: Junk,
    },
    Remove {
        at: usize,
    },
    /// Clones an array's element `times` times (huge counts of vehicles,
    /// goals, edges, slots, obstacles).
    Repeat {
        at: usize,
        times: usize,
    },
    UnknownKey {
        at: usize,
    },
    /// A box around vehicle `vehicle`'s start.
    ObstacleOnVehicle {
        vehicle: usize,
    },
    /// Text-level: a line dropped, a line doubled (a key or a `[table]`
    /// header twice), a whole `[table]` section appended again.
    DropLine {
        line: usize,
    },
    DoubleLine {
        line: usize,
    },
    DuplicateSection {
        line: usize,
    },
}

fn junk() -> impl Strategy<Value = Junk> {
    let floats = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e308),
        Just(-1e308),
        Just(1e-300),
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(1e6),
        any::<f64>(),
    ];
    let ints = prop_oneof![
        Just(i64::MAX),
        Just(i64::MIN),
        Just(u32::MAX as i64),
        Just(-1),
        Just(0),
        0i64..64,
    ];
    prop_oneof![
        4 => floats.prop_map(Junk::Float),
        3 => ints.prop_map(Junk::Int),
        1 => Just(Junk::Str),
        1 => Just(Junk::Bool),
        1 => Just(Junk::EmptyArray),
        1 => Just(Junk::EmptyTable),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = any::<usize>();
    prop_oneof![
        6 => (at, junk()).prop_map(|(at, with)| Mutation::Replace { at, with }),
        2 => at.prop_map(|at| Mutation::Remove { at }),
        1 => (at, prop_oneof![1usize..4, Just(300), Just(2000)])
            .prop_map(|(at, times)| Mutation::Repeat { at, times }),
        1 => at.prop_map(|at| Mutation::UnknownKey { at }),
        1 => any::<usize>().prop_map(|vehicle| Mutation::ObstacleOnVehicle { vehicle }),
        1 => at.prop_map(|line| Mutation::DropLine { line }),
        1 => at.prop_map(|line| Mutation::DoubleLine { line }),
        1 => at.prop_map(|line| Mutation::DuplicateSection { line }),
    ]
}

impl Junk {
    fn value(&self) -> toml::Value {
        match self {
            Junk::Float(x) => toml::Value::Float(*x),
            Junk::Int(i) => toml::Value::Integer(*i),
            Junk::Str => toml::Value::String("fuzz".into()),
            Junk::Bool => toml::Value::Boolean(true),
            Junk::EmptyArray => toml::Value::Array(vec![]),
            Junk::EmptyTable => toml::Value::Table(toml::Table::new()),
        }
    }
}

/// Every node's path from the root, in document order.
#[derive(Debug, Clone)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn paths(v: &toml::Value, here: &mut Vec<PathStep>, out: &mut Vec<Vec<PathStep>>) {
    out.push(here.clone());
    match v {
        toml::Value::Table(t) => {
            for (k, child) in t {
                here.push(PathStep::Key(k.clone()));
                paths(child, here, out);
                here.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                here.push(PathStep::Index(i));
                paths(child, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

fn node<'a>(root: &'a mut toml::Value, path: &[PathStep]) -> &'a mut toml::Value {
    path.iter().fold(root, |v, s| match (s, v) {
        (PathStep::Key(k), toml::Value::Table(t)) => t.get_mut(k).expect("path exists"),
        (PathStep::Index(i), toml::Value::Array(a)) => &mut a[*i],
        _ => unreachable!("paths follow the document"),
    })
}

/// The parent of the node at `path` and the step into it.
fn parent<'a>(
    root: &'a mut toml::Value,
    path: &'a [PathStep],
) -> Option<(&'a mut toml::Value, &'a PathStep)> {
    let (last, up) = path.split_last()?;
    Some((node(root, up), last))
}

fn mutate_tree(text: &str, m: &Mutation) -> String {
    // A text mutation before may have broken the TOML: nothing to walk then.
    let Ok(table) = toml::from_str::<toml::Table>(text) else {
        return text.to_string();
    };
    let mut root = toml::Value::Table(table);
    let mut all = Vec::new();
    paths(&root, &mut Vec::new(), &mut all);
    // Never the root itself: a document is a table.
    let pick = |at: usize| all[1 + at % (all.len() - 1)].clone();
    match m {
        Mutation::Replace { at, with } => {
            let p = pick(*at);
            *node(&mut root, &p) = with.value();
        }
        Mutation::Remove { at } => {
            let p = pick(*at);
            match parent(&mut root, &p) {
                Some((toml::Value::Table(t), PathStep::Key(k))) => drop(t.remove(k)),
                Some((toml::Value::Array(a), PathStep::Index(i))) => drop(a.remove(*i)),
                _ => {}
            }
        }
        Mutation::Repeat { at, times } => {
            let p = pick(*at);
            if let toml::Value::Array(a) = node(&mut root, &p)
                && let Some(first) = a.first().cloned()
            {
                a.extend(std::iter::repeat_n(first, *times));
            }
        }
        Mutation::UnknownKey { at } => {
            let p = pick(*at);
            if let toml::Value::Table(t) = node(&mut root, &p) {
                t.insert("fuzz_unknown_key".into(), toml::Value::Integer(1));
            }
        }
        Mutation::ObstacleOnVehicle { vehicle } => obstacle_on_vehicle(&mut root, *vehicle),
        _ => unreachable!("text mutations are applied to the text"),
    }
    toml::to_string(&root).expect("a toml::Value serializes")
}

fn obstacle_on_vehicle(root: &mut toml::Value, vehicle: usize) {
    let toml::Value::Table(t) = root else { return };
    let Some(p) = t
        .get("vehicles")
        .and_then(|v| v.as_array())
        .and_then(|a| a.get(vehicle % a.len().max(1)))
        .and_then(|v| v.get("position"))
        .and_then(|p| p.as_array())
        .map(|p| {
            p.iter()
                .filter_map(toml::Value::as_float)
                .collect::<Vec<_>>()
        })
        .filter(|p| p.len() == 3)
    else {
        return;
    };
    let corner = |d: f64| toml::Value::Array(p.iter().map(|x| (x + d).into()).collect());
    let mut obstacle = toml::Table::new();
    obstacle.insert("min".into(), corner(-0.5));
    obstacle.insert("max".into(), corner(0.5));
    let list = t
        .entry("obstacles")
        .or_insert_with(|| toml::Value::Array(vec![]));
    if let toml::Value::Array(a) = list {
        a.push(toml::Value::Table(obstacle));
    }
}

fn mutate_text(text: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = lines.clone();
    match m {
        Mutation::DropLine { line } => drop(out.remove(line % lines.len())),
        Mutation::DoubleLine { line } => out.insert(line % lines.len(), lines[line % lines.len()]),
        Mutation::DuplicateSection { line } => {
            let headers: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].trim_start().starts_with('['))
                .collect();
            if let Some(&start) = headers.get(line % headers.len().max(1)) {
                let end = headers
                    .iter()
                    .find(|&&h| h > start)
                    .copied()
                    .unwrap_or(lines.len());
                out.extend_from_slice(&lines[start..end]);
            }
        }
        _ => return mutate_tree(text, m),
    }
    out.join("\n")
}

/// Parses on a thread of its own: a panic or a hang is reported as such.
fn parse_guarded(
    text: String,
    file: &'static str,
) -> Result<Result<Scenario, ScenarioError>, String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(Scenario::parse(&text, file));
    });
    match rx.recv_timeout(HANG) {
        Ok(r) => Ok(r),
        Err(mpsc::RecvTimeoutError::Disconnected) => Err("loading panicked".into()),
        Err(mpsc::RecvTimeoutError::Timeout) => Err(format!("loading hung for {HANG:?}")),
    }
}

/// A refusal names the file, a field and a line of the text.
fn names_file_field_line(e: &ScenarioError, file: &str, text: &str) -> Result<(), String> {
    let lines = text.lines().count().max(1);
    let ok = match e {
        ScenarioError::Invalid {
            file: f,
            line,
            field,
            ..
        } => f == file && (1..=lines).contains(line) && !field.is_empty(),
        ScenarioError::Parse { file: f, message } => {
            // toml's message: "TOML parse error at line L, column C", the
            // line itself with the key, and what is wrong (`name`).
            let line = message
                .split("at line ")
                .nth(1)
                .and_then(|r| r.split(',').next())
                .and_then(|l| l.parse::<usize>().ok());
            f == file
                && line.is_some_and(|l| (1..=lines + 1).contains(&l))
                && (message.contains('`') || message.contains(" | "))
        }
        ScenarioError::Read { .. } => false,
    };
    if ok {
        Ok(())
    } else {
        Err(format!("refusal lacks file/field/line: {e}"))
    }
}

/// What the processes do with an accepted scenario's times and rates must
/// not overflow, and its speeds must be a vehicle's.
fn flyable(s: &Scenario) -> Result<(), String> {
    let period = Duration::try_from_secs_f64(s.dt).map_err(|e| format!("dt {}: {e}", s.dt))?;
    if !(MIN_DT..=MAX_DT).contains(&s.dt) || period.is_zero() {
        return Err(format!("dt {} accepted", s.dt));
    }
    if !(s.speed.is_finite() && s.speed <= MAX_SPEED) {
        return Err(format!("speed {} accepted", s.speed));
    }
    Ok(())
}

fn bundled() -> Vec<(&'static str, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut out: Vec<(&'static str, String)> = std::fs::read_dir(&dir)
        .expect("scenarios/ is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let name: &'static str = Box::leak(
                p.file_name()
                    .expect("a file")
                    .to_string_lossy()
                    .into_owned()
                    .into_boxed_str(),
            );
            (name, std::fs::read_to_string(&p).expect("readable"))
        })
        .collect();
    out.sort();
    out
}

fn config() -> Config {
    fn env<T: std::str::FromStr>(k: &str) -> Option<T> {
        std::env::var(k).ok().and_then(|v| v.parse().ok())
    }
    Config {
        cases: env("PROPTEST_CASES").unwrap_or(DEFAULT_CASES),
        rng_seed: RngSeed::Fixed(env("PROPTEST_RNG_SEED").unwrap_or(18)),
        failure_persistence: None,
        ..Config::default()
    }
}

#[test]
fn bundled_scenarios_load_unmutated() {
    let all = bundled();
    assert!(all.len() >= 5, "found {} bundled scenarios", all.len());
    for (file, text) in &all {
        let s = Scenario::parse(text, file).unwrap_or_else(|e| panic!("{e}"));
        flyable(&s).unwrap();
    }
}

#[test]
fn mutated_scenarios_are_refused_with_file_field_line_or_flyable() {
    let all = bundled();
    let mut runner = proptest::test_runner::TestRunner::new(config());
    let strategy = (0..all.len(), proptest::collection::vec(mutation(), 1..4));
    let result = runner.run(&strategy, |(which, mutations)| {
        let (file, text) = &all[which];
        let text = mutations
            .iter()
            .fold(text.clone(), |t, m| mutate_text(&t, m));
        let loaded = parse_guarded(text.clone(), file).map_err(TestCaseError::fail)?;
        let verdict = match &loaded {
            Ok(s) => flyable(s),
            Err(e) => names_file_field_line(e, file, &text),
        };
        verdict.map_err(|why| TestCaseError::fail(format!("{why}\n--- {file} ---\n{text}")))
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// The two the fuzzing of `orchestrator check` found accepted: an agent
/// panicked on `dt = 1e308`, and `speed = 1e6` flew to a timeout.
#[test]
fn unflyable_times_and_speeds_are_refused_saying_why() {
    let (file, text) = bundled()
        .into_iter()
        .find(|(f, _)| *f == "los-follow.toml")
        .expect("los-follow is bundled");
    let with = |from: &str, to: &str| {
        assert!(text.contains(from), "{file} has `{from}`");
        Scenario::parse(&text.replacen(from, to, 1), file)
            .unwrap_err()
            .to_string()
    };
    let e = with("dt = 0.05", "dt = 1e308");
    assert!(e.contains("`dt`") && e.contains("no control period"), "{e}");
    let e = with("speed = 1.0", "speed = 1e6");
    assert!(
        e.contains("`speed`") && e.contains("beyond any vehicle"),
        "{e}"
    );
    let e = with("speed = 1.0", "speed = 20.0");
    assert!(
        e.contains("`speed`") && e.contains("step over every goal"),
        "{e}"
    );
}
