//! `leader_velocity.png`: the current leader's vx, vy, vz vs step.

use crate::plot::data::Prepared;
use crate::plot::frame::{self, Glyph, LegendItem, Marker, PanelSpec};
use crate::plot::style::{event_colour, pretty_label};
use crate::plot::{PlotError, Role, Sample, VELOCITY_SIZE};
use plotters::style::RGBColor;
use std::path::Path;

const COMPONENTS: [(&str, RGBColor); 3] = [
    ("x", RGBColor(200, 40, 40)),
    ("y", RGBColor(30, 140, 60)),
    ("z", RGBColor(30, 80, 200)),
];

/// Which row counts as "the leader" at a step.
#[derive(Clone, Copy, PartialEq)]
enum Rule {
    Virtual,
    Attribute,
    Role,
}

impl Rule {
    fn of(p: &Prepared) -> Rule {
        if !p.virtual_track.is_empty() {
            Rule::Virtual
        } else if p
            .input
            .rows
            .iter()
            .any(|r| r.attribute == 1 && r.role == Role::Leader)
        {
            Rule::Attribute
        } else {
            Rule::Role
        }
    }

    fn pick<'a>(self, rows: &[&'a Sample]) -> Option<&'a Sample> {
        let real = |r: &&&Sample| r.role != Role::VirtualLeader;
        match self {
            Rule::Virtual => rows.iter().find(|r| r.role == Role::VirtualLeader),
            Rule::Attribute => rows.iter().filter(real).find(|r| r.attribute == 1),
            // Containment: the front-right leader (lowest leader attribute).
            Rule::Role => rows
                .iter()
                .filter(|r| r.role == Role::Leader)
                .min_by_key(|r| (r.attribute == 0, r.attribute, r.id)),
        }
        .copied()
    }

    fn describe(self) -> &'static str {
        match self {
            Rule::Virtual => "leader = virtual leader",
            Rule::Attribute => "leader = the vehicle with attribute 1 at each step",
            Rule::Role => "leader = the leader with the lowest attribute at each step",
        }
    }
}

pub(crate) fn draw(p: &Prepared, path: &Path) -> Result<(), PlotError> {
    let rule = Rule::of(p);
    let track: Vec<(f64, Option<&Sample>)> = p
        .steps()
        .map(|(s, rows)| (s as f64, rule.pick(rows)))
        .collect();
    frame::render(path, VELOCITY_SIZE, |root| {
        let body = frame::header(root, &p.title("leader velocity"), &p.subtitle())?;
        let (legend, panels) = body.split_vertically(44);
        let marks = marks(p, &track, rule);
        frame::legend_row(&legend, &legend_items(rule, &marks))?;
        if track.iter().all(|(_, r)| r.is_none()) {
            frame::empty_panel(
                &panels,
                "no leader rows (no attribute 1, leader or virtual rows)",
            )?;
            return Ok(());
        }
        for (axis, area) in panels.split_evenly((3, 1)).iter().enumerate() {
            panel(p, &track, axis, area, &marks)?;
        }
        Ok(())
    })
}

fn panel(
    p: &Prepared,
    track: &[(f64, Option<&Sample>)],
    axis: usize,
    area: &frame::Area,
    marks: &[Marker],
) -> Result<(), PlotError> {
    let pts: Vec<(f64, f64)> = track
        .iter()
        .map(|(x, r)| (*x, r.map_or(f64::NAN, |r| r.vel()[axis])))
        .collect();
    let finite = pts.iter().map(|p| p.1).filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (name, colour) = COMPONENTS[axis];
    let captions = [format!(
        "v{name} of the leader — min {lo:.2} m/s, max {hi:.2} m/s"
    )];
    let y_desc = format!("v{name} (m/s)");
    let x_desc = p.step_axis_desc();
    let spec = PanelSpec {
        captions: &captions,
        x: p.step_range(),
        y: frame::padded(lo.min(0.0), hi.max(0.0), 0.08),
        y_desc: &y_desc,
        x_desc: (axis == 2).then_some(x_desc.as_str()),
        headroom: axis == 0 && !marks.is_empty(),
    };
    let mut chart = frame::time_panel(area, &spec)?;
    frame::markers(&mut chart, marks, axis == 0)?;
    frame::series(&mut chart, &pts, colour, 2)
}

/// Leader hand-overs (from the data) and formation changes (from events).
fn marks(p: &Prepared, track: &[(f64, Option<&Sample>)], rule: Rule) -> Vec<Marker> {
    let mut out = Vec::new();
    let mut last: Option<u32> = None;
    for (x, row) in track {
        let Some(row) = row else { continue };
        if rule != Rule::Virtual && last.is_some_and(|id| id != row.id) {
            out.push(Marker {
                x: *x,
                colour: event_colour("leader_change"),
                label: format!("leader → {}", row.id),
            });
        }
        last = Some(row.id);
    }
    let formation = ["formation_change"];
    out.extend(frame::event_markers(&p.input.events, &formation, |e| {
        pretty_label(&e.label)
    }));
    out
}

fn legend_items(rule: Rule, marks: &[Marker]) -> Vec<LegendItem> {
    let mut items = vec![LegendItem::new(
        Glyph::None,
        format!("{}   ", rule.describe()),
    )];
    for (kind, text) in [
        ("leader_change", "leader hand-over"),
        ("formation_change", "formation change"),
    ] {
        if marks.iter().any(|m| m.colour == event_colour(kind)) {
            items.push(LegendItem::new(Glyph::Dashed(event_colour(kind)), text));
        }
    }
    items
}
