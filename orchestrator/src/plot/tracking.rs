//! `tracking_error.png`: tracking error vs step, one panel per follower.
//!
//! Containment followers have no slot (their beacons carry 0); there the
//! leaders' formation error (largest `‖p_i − p_j − δ_ij‖`) is what the
//! beacons carry, so a run whose followers never report an error but whose
//! leaders do gets one panel per leader instead.

use crate::plot::data::{Agent, Prepared};
use crate::plot::frame::{self, LegendItem, Marker, PanelSpec};
use crate::plot::style;
use crate::plot::{FIGURE_WIDTH, PlotError, Role};
use std::path::Path;

const PANEL_MIN_PX: u32 = 174;
const CHROME_PX: u32 = 84 + 44;
const MARKED: [&str; 2] = ["formation_change", "attribute_change"];

/// (columns, rows) of the panel grid.
fn grid(n: usize) -> (usize, usize) {
    let cols = match n {
        0..=5 => 1,
        6..=12 => 2,
        13..=24 => 3,
        _ => 4,
    };
    (cols, n.div_ceil(cols).max(1))
}

pub(crate) fn canvas_size(followers: usize) -> (u32, u32) {
    let rows = grid(followers).1 as u32;
    (FIGURE_WIDTH, (CHROME_PX + rows * PANEL_MIN_PX).max(1000))
}

/// Whose error the figure shows: followers, unless only leaders report one.
pub(crate) fn tracked_role(p: &Prepared) -> Role {
    let reports = |role: Role| {
        p.input
            .rows
            .iter()
            .any(|r| r.role == role && r.tracking_error.is_finite() && r.tracking_error != 0.0)
    };
    if !reports(Role::Follower) && reports(Role::Leader) {
        Role::Leader
    } else {
        Role::Follower
    }
}

fn who(role: Role) -> &'static str {
    if role == Role::Leader {
        "Leader"
    } else {
        "Follower"
    }
}

pub(crate) fn draw(p: &Prepared, path: &Path) -> Result<(), PlotError> {
    let role = tracked_role(p);
    let followers: Vec<&Agent> = p.agents.iter().filter(|a| a.ever(role)).collect();
    frame::render(path, canvas_size(followers.len()), |root| {
        let title = if role == Role::Leader {
            "leader formation error (followers report none)"
        } else {
            "follower tracking error"
        };
        let body = frame::header(root, &p.title(title), &p.subtitle())?;
        let (legend, panels) = body.split_vertically(44);
        frame::legend_row(&legend, &legend_items(p, role))?;
        if followers.is_empty() {
            frame::empty_panel(&panels, "no follower rows in this run")?;
            return Ok(());
        }
        let (cols, rows) = grid(followers.len());
        let marks = frame::event_markers(&p.input.events, &MARKED, style::event_label);
        let areas = panels.split_evenly((rows, cols));
        for (i, (agent, area)) in followers.iter().zip(&areas).enumerate() {
            let place = Place {
                top: i < cols,
                bottom: i + cols >= followers.len(),
            };
            panel(p, agent, role, area, &marks, place)?;
        }
        Ok(())
    })
}

#[derive(Clone, Copy)]
struct Place {
    top: bool,
    bottom: bool,
}

fn panel(
    p: &Prepared,
    agent: &Agent,
    role: Role,
    area: &frame::Area,
    marks: &[Marker],
    place: Place,
) -> Result<(), PlotError> {
    let pts: Vec<(f64, f64)> = agent
        .rows
        .iter()
        .map(|r| {
            let e = if r.role == role {
                r.tracking_error
            } else {
                f64::NAN
            };
            (r.step as f64, e)
        })
        .collect();
    let stats = ErrorStats::of(&pts);
    let captions = stats.captions(who(role), agent.id);
    let x_desc = p.step_axis_desc();
    let spec = PanelSpec {
        captions: &captions,
        x: p.step_range(),
        y: stats.y_range(),
        y_desc: "error (m)",
        x_desc: place.bottom.then_some(x_desc.as_str()),
        headroom: place.top && !marks.is_empty(),
    };
    let mut chart = frame::time_panel(area, &spec)?;
    frame::markers(&mut chart, marks, place.top)?;
    frame::series(&mut chart, &pts, agent.colour(role), 2)
}

struct ErrorStats {
    min: f64,
    max: f64,
    max_step: f64,
    rms: f64,
    n: usize,
}

impl ErrorStats {
    fn of(pts: &[(f64, f64)]) -> ErrorStats {
        let mut s = ErrorStats {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            max_step: 0.0,
            rms: 0.0,
            n: 0,
        };
        for &(x, e) in pts.iter().filter(|p| p.1.is_finite()) {
            if e > s.max {
                (s.max, s.max_step) = (e, x);
            }
            s.min = s.min.min(e);
            s.rms += e * e;
            s.n += 1;
        }
        s.rms = (s.rms / s.n.max(1) as f64).sqrt();
        s
    }

    fn captions(&self, who: &str, id: u32) -> Vec<String> {
        if self.n == 0 {
            return vec![
                format!("{who} {id} — no tracking error recorded"),
                format!("{who} {id} — no data"),
            ];
        }
        vec![
            format!(
                "{who} {id} — RMS {:.3} m, max {:.3} m at step {:.0}",
                self.rms, self.max, self.max_step
            ),
            format!("{who} {id} — RMS {:.2} m, max {:.2} m", self.rms, self.max),
            format!("{who} {id} — RMS {:.2} m", self.rms),
            format!("{who} {id}"),
        ]
    }

    fn y_range(&self) -> (f64, f64) {
        if self.n == 0 {
            return (0.0, 1.0);
        }
        let lo = self.min.min(0.0);
        let hi = if self.max > lo { self.max } else { lo + 1.0 };
        (lo, hi + 0.08 * (hi - lo))
    }
}

fn legend_items(p: &Prepared, role: Role) -> Vec<LegendItem> {
    let what = if role == Role::Leader {
        "formation error of each leader (m)   "
    } else {
        "tracking error of each follower (m)   "
    };
    let mut items = vec![LegendItem::new(frame::Glyph::None, what)];
    items.extend(frame::event_legend(&p.input.events, &MARKED));
    items
}
