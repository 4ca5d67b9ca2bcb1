//! The soak's scenarios: a bundled one varied in its vehicle count (LOS),
//! its chokepoint's width and its heading. Everything is turned about the
//! origin, boxes too (their centres turned, their yaw added), so the flight
//! is the bundled one's, only the other way round.

use anyhow::{Context, Result};
use toml::{Table, Value};

/// The swarm a soak run flies: a bundled scenario, or one `orchestrator
/// gen` writes.
#[derive(Debug, Clone, PartialEq)]
pub enum SoakSwarm {
    Bundled(&'static str),
    /// `gen grid N`: an LOS leader and N − 1 followers.
    Grid(usize),
    /// `gen containment`: leaders round followers, through the gap sized
    /// for them, with a turn at the first goal if given (degrees).
    Containment {
        leaders: u16,
        followers: u16,
        turn_deg: Option<f64>,
    },
}

impl SoakSwarm {
    /// The name the table and the run directory use.
    pub fn name(&self) -> String {
        match self {
            Self::Bundled(b) => (*b).to_string(),
            Self::Grid(n) => format!("grid-{n}"),
            Self::Containment {
                leaders,
                followers,
                turn_deg,
            } => {
                let turn = turn_deg.map_or(String::new(), |t| format!("-turn{t:.0}"));
                format!("gen-{leaders}l{followers}f{turn}")
            }
        }
    }
}

/// What a soak run changes in its scenario.
#[derive(Debug, Clone)]
pub struct Variant {
    pub swarm: SoakSwarm,
    /// Bundled LOS: the first this many vehicles fly (the others keep
    /// their own).
    pub vehicles: usize,
    /// Bundled: the chokepoint's width, m (none: the scenario's own).
    pub gap_m: Option<f64>,
    pub heading_deg: f64,
}

/// Vehicles flown on a second host, `b`.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// Indices (in `[[vehicles]]` order) of the vehicles on host b.
    pub on_b: Vec<usize>,
    /// The bad radio between the hosts (`[network] radio`), if any.
    pub radio: Option<RadioDraw>,
}

/// `[network] radio`'s fields, as drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadioDraw {
    pub delay_ms: f64,
    pub jitter_ms: f64,
    pub loss: f64,
    pub seed: u64,
}

/// `text` with the vehicles `split.on_b` flying on host b, over its radio.
pub fn split(text: &str, split: &Split) -> Result<String> {
    let mut t: Table = toml::from_str(text).context("the soak's scenario parses")?;
    if let Some(Value::Array(vs)) = t.get_mut("vehicles") {
        for i in &split.on_b {
            if let Some(Value::Table(v)) = vs.get_mut(*i) {
                v.insert("host".into(), "b".into());
            }
        }
    }
    if let Some(r) = split.radio {
        let radio = Table::from_iter([
            ("delay_ms".to_string(), r.delay_ms.into()),
            ("jitter_ms".to_string(), r.jitter_ms.into()),
            ("loss".to_string(), r.loss.into()),
            ("seed".to_string(), (r.seed as i64).into()),
        ]);
        let network = Table::from_iter([("radio".to_string(), radio.into())]);
        t.insert("network".into(), network.into());
    }
    Ok(toml::to_string(&t)?)
}

fn bundled(base: &str) -> Option<&'static str> {
    Some(match base {
        "los-follow" => include_str!("../../../scenarios/los-follow.toml"),
        "los-chokepoint" => include_str!("../../../scenarios/los-chokepoint.toml"),
        "containment" => include_str!("../../../scenarios/containment.toml"),
        "containment-hexagon" => include_str!("../../../scenarios/containment-hexagon.toml"),
        "containment-turn" => include_str!("../../../scenarios/containment-turn.toml"),
        _ => return None,
    })
}

/// The scenario's TOML before it is varied.
fn source(swarm: &SoakSwarm) -> Result<String> {
    Ok(match swarm {
        SoakSwarm::Bundled(b) => bundled(b)
            .with_context(|| format!("no bundled scenario {b}"))?
            .to_string(),
        SoakSwarm::Grid(n) => crate::generate::grid::scenario(*n),
        SoakSwarm::Containment {
            leaders,
            followers,
            turn_deg,
        } => crate::generate::containment::scenario(&crate::generate::containment::Request {
            leaders: *leaders,
            followers: *followers,
            gap: Some(None),
            turn_deg: *turn_deg,
        }),
    })
}

/// The varied scenario's TOML; `cap` bounds its `max_steps`.
pub fn build(v: &Variant, cap: Option<u64>) -> Result<String> {
    let text = source(&v.swarm)?;
    let mut t: Table = toml::from_str(&text).context("the soak's scenario parses")?;
    if let SoakSwarm::Bundled(base) = v.swarm {
        if base.starts_with("los") {
            keep_vehicles(&mut t, v.vehicles);
        }
        if let Some(w) = v.gap_m {
            widen_gap(&mut t, w);
        }
    }
    turn(&mut t, v.heading_deg.to_radians());
    if let (Some(cap), Some(Value::Integer(steps))) = (cap, t.get_mut("max_steps")) {
        *steps = (*steps).min(cap as i64);
    }
    t.insert("name".into(), format!("{}-soak", v.swarm.name()).into());
    Ok(toml::to_string(&t)?)
}

/// The first `n` vehicles, and only their followers' slots.
fn keep_vehicles(t: &mut Table, n: usize) {
    if let Some(Value::Array(vs)) = t.get_mut("vehicles") {
        vs.truncate(n);
    }
    if let Some(Value::Array(fs)) = t.get_mut("formations") {
        for f in fs.iter_mut() {
            if let Some(Value::Array(slots)) = f.get_mut("slots") {
                slots.retain(|s| {
                    s.get("attribute")
                        .and_then(Value::as_integer)
                        .is_some_and(|a| a as usize <= n)
                });
            }
        }
    }
}

/// The two boxes either side of y = 0 nearest it get their inner faces at
/// ±w/2.
fn widen_gap(t: &mut Table, w: f64) {
    let Some(Value::Array(obs)) = t.get_mut("obstacles") else {
        return;
    };
    for o in obs.iter_mut() {
        let (Some(lo), Some(hi)) = (corner(o, "min"), corner(o, "max")) else {
            continue;
        };
        if lo[1] > 0.0 && lo[1] < 2.0 {
            set_corner(o, "min", [lo[0], 0.5 * w, lo[2]]);
        } else if hi[1] < 0.0 && hi[1] > -2.0 {
            set_corner(o, "max", [hi[0], -0.5 * w, hi[2]]);
        }
    }
}

fn corner(v: &Value, key: &str) -> Option<[f64; 3]> {
    let a = v.get(key)?.as_array()?;
    let x = |i: usize| {
        a.get(i)
            .and_then(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
    };
    Some([x(0)?, x(1)?, x(2)?])
}

fn set_corner(v: &mut Value, key: &str, p: [f64; 3]) {
    if let Value::Table(t) = v {
        t.insert(
            key.into(),
            Value::Array(p.iter().map(|x| (*x).into()).collect()),
        );
    }
}

fn rotate(p: [f64; 3], a: f64) -> [f64; 3] {
    let (s, c) = a.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
}

/// Everything turned by `a` rad about the vertical through the origin.
fn turn(t: &mut Table, a: f64) {
    if let Some(Value::Array(vs)) = t.get_mut("vehicles") {
        for v in vs.iter_mut() {
            if let Some(p) = corner(v, "position") {
                set_corner(v, "position", rotate(p, a));
            }
        }
    }
    if let Some(Value::Array(gs)) = t.get_mut("goals") {
        for g in gs.iter_mut() {
            let mut wrapper = Value::Table(Table::from_iter([("p".to_string(), g.clone())]));
            if let Some(p) = corner(&wrapper, "p") {
                set_corner(&mut wrapper, "p", rotate(p, a));
                *g = wrapper.get("p").cloned().unwrap_or(g.clone());
            }
        }
    }
    if let Some(Value::Table(c)) = t.get_mut("containment") {
        let mut v = Value::Table(std::mem::take(c));
        if let Some(p) = corner(&v, "virtual_start") {
            set_corner(&mut v, "virtual_start", rotate(p, a));
        }
        if let Value::Table(back) = v {
            *c = back;
        }
    }
    if let Some(Value::Array(obs)) = t.get_mut("obstacles") {
        obs.iter_mut().for_each(|o| turn_box(o, a));
    }
}

fn turn_box(o: &mut Value, a: f64) {
    let (Some(lo), Some(hi)) = (corner(o, "min"), corner(o, "max")) else {
        return;
    };
    let c = rotate(std::array::from_fn(|i| 0.5 * (lo[i] + hi[i])), a);
    let h: [f64; 3] = std::array::from_fn(|i| 0.5 * (hi[i] - lo[i]));
    set_corner(o, "min", std::array::from_fn(|i| c[i] - h[i]));
    set_corner(o, "max", std::array::from_fn(|i| c[i] + h[i]));
    let yaw = o.get("yaw_deg").and_then(Value::as_float).unwrap_or(0.0);
    if let Value::Table(t) = o {
        t.insert("yaw_deg".into(), (yaw + a.to_degrees()).into());
    }
}
