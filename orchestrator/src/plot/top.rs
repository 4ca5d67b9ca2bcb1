//! `top.png`: top-down x–y view with obstacles, paths coloured by role,
//! goals, and convex-hull snapshots of the swarm.

use crate::plot::data::{Agent, Prepared};
use crate::plot::decimate::{finite_runs, thin};
use crate::plot::frame::{self, Area, Chart, Glyph, LegendItem};
use crate::plot::layout::{self, LabelPlacer, PxRect, Span};
use crate::plot::style::{self, HULL, INK, event_colour};
use crate::plot::{EventLabel, PlotError, Role, Sample, TOP_SIZE};
use model::hull::ConvexHull;
use nalgebra::Vector2;
use plotters::prelude::*;
use std::path::Path;

mod legend;

use legend::Placement;

const TARGET_SNAPSHOTS: f64 = 10.0;
const MAX_EVENT_HULLS: usize = 30;

/// A step at which the swarm outline is drawn.
pub(crate) struct Snapshot<'e> {
    pub step: u64,
    pub event: Option<&'e EventLabel>,
}

pub(crate) fn draw(p: &Prepared, path: &Path) -> Result<(), PlotError> {
    frame::render(path, TOP_SIZE, |root| {
        let body = frame::header(root, &p.title("top view (x–y)"), &p.subtitle())?;
        let (interval, snaps) = snapshots(p);
        let keys = legend::key_items(p, interval, &snaps);
        let (x, y) = data_extent(p);
        let placement = choose_placement(&body, (x, y), keys.len(), p.input.events.len());
        let (plot, legend_area) = match placement {
            Placement::Right => body.split_horizontally(body.dim_in_pixel().0 - legend::COLUMN_W),
            Placement::Below { .. } => {
                body.split_vertically(body.dim_in_pixel().1 - placement.height())
            }
        };
        let probe = builder(&plot).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
        let (x, y) = layout::equal_aspect(x, y, probe.plotting_area().dim_in_pixel());
        let mut chart = build(&plot, x, y)?;
        obstacles(&mut chart, p)?;
        paths(&mut chart, &plot, p)?;
        let mut placer = LabelPlacer::new(plot_bounds(&chart, &plot));
        goals(&chart, &plot, p, &mut placer)?;
        hulls(&chart, &plot, p, &snaps, &mut placer)?;
        legend::draw(&legend_area, p, keys, placement)?;
        Ok(())
    })
}

/// Legend under the plot when that makes one metre clearly longer on screen.
fn choose_placement(body: &Area, (x, y): (Span, Span), keys: usize, events: usize) -> Placement {
    let (w, h) = body.dim_in_pixel();
    let below = Placement::below(keys, events);
    let scale = |pw: u32, ph: u32| {
        let (pw, ph) = (
            f64::from(pw.saturating_sub(LABEL_W)),
            f64::from(ph.saturating_sub(LABEL_H)),
        );
        (pw / (x.1 - x.0)).min(ph / (y.1 - y.0))
    };
    let right = scale(w - legend::COLUMN_W, h);
    let under = scale(w, h.saturating_sub(below.height()));
    if under > 1.15 * right {
        below
    } else {
        Placement::Right
    }
}

/// Extent of every position, obstacle and goal, padded.
fn data_extent(p: &Prepared) -> (Span, Span) {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |x: f64, y: f64| {
        if x.is_finite() && y.is_finite() {
            b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        }
    };
    p.input
        .rows
        .iter()
        .for_each(|r| add(r.pos()[0], r.pos()[1]));
    p.input.goals.iter().for_each(|g| add(g[0], g[1]));
    for o in &p.input.obstacles {
        o.corners_xy().into_iter().for_each(|(x, y)| add(x, y));
    }
    let pad = 0.05 * (b[1] - b[0]).max(b[3] - b[2]).max(1.0);
    let x = frame::padded(b[0] - pad, b[1] + pad, 0.0);
    let y = frame::padded(b[2] - pad, b[3] + pad, 0.0);
    (x, y)
}

/// Pixels the axes take: y labels + margins, x labels + margins.
const LABEL_W: u32 = 86 + 26;
const LABEL_H: u32 = 62 + 10;

fn builder<'a, 'b>(area: &'a Area<'b>) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.margin_left(10)
        .margin_top(10)
        .margin_right(16)
        .x_label_area_size(62)
        .y_label_area_size(86);
    b
}

fn build<'a, 'b>(
    area: &'a Area<'b>,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = builder(area).build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    let span = x.1 - x.0;
    let fmt = move |v: &f64| style::tick(*v, span, 12);
    chart
        .configure_mesh()
        .bold_line_style(style::GRID)
        .light_line_style(RGBColor(245, 245, 248))
        .axis_style(style::MUTED)
        .x_labels(12)
        .y_labels(10)
        .label_style(style::font(style::TICK_PX, INK))
        .axis_desc_style(style::font(style::AXIS_DESC_PX, INK))
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .draw()?;
    Ok(chart)
}

fn plot_bounds(chart: &Chart, plot: &Area) -> PxRect {
    let area = chart.plotting_area();
    let (w, h) = area.dim_in_pixel();
    let (bx, by) = area.get_base_pixel();
    let (px, py) = plot.get_base_pixel();
    PxRect::sized(bx - px, by - py, w as i32, h as i32)
}

/// Data → pixel position relative to `plot`.
fn to_px(chart: &Chart, plot: &Area, x: f64, y: f64) -> (i32, i32) {
    let (cx, cy) = chart.backend_coord(&(x, y));
    let (px, py) = plot.get_base_pixel();
    (cx - px, cy - py)
}

/// Every box as its footprint, turned by its yaw.
fn obstacles(chart: &mut Chart, p: &Prepared) -> Result<(), PlotError> {
    let obs = &p.input.obstacles;
    chart.draw_series(
        obs.iter()
            .map(|o| Polygon::new(o.corners_xy().to_vec(), style::OBSTACLE_FILL.filled())),
    )?;
    chart.draw_series(obs.iter().map(|o| {
        let mut edge = o.corners_xy().to_vec();
        edge.push(edge[0]);
        PathElement::new(edge, style::OBSTACLE_EDGE.stroke_width(2))
    }))?;
    Ok(())
}

/// One metre in pixels along x.
fn px_per_m(chart: &Chart) -> f64 {
    let x = chart.x_range();
    f64::from(chart.plotting_area().dim_in_pixel().0) / (x.end - x.start)
}

fn paths(chart: &mut Chart, plot: &Area, p: &Prepared) -> Result<(), PlotError> {
    let eps = 0.8 / px_per_m(chart);
    for agent in &p.agents {
        for (role, run) in role_runs(&agent.rows) {
            for pts in finite_runs(&xy_or_nan(run)) {
                let px: Vec<(i32, i32)> = thin(pts, eps)
                    .into_iter()
                    .map(|(x, y)| to_px(chart, plot, x, y))
                    .collect();
                frame::polyline(plot, &px, agent.colour(role), 2)?;
            }
        }
        endpoints(chart, agent)?;
    }
    for pts in finite_runs(&xy_or_nan(&p.virtual_track)) {
        let style = style::VIRTUAL.stroke_width(2);
        chart.draw_series(DashedLineSeries::new(thin(pts, eps), 10, 6, style))?;
    }
    Ok(())
}

/// x–y of a row when both are finite.
fn xy(r: &Sample) -> Option<(f64, f64)> {
    (r.pos()[0].is_finite() && r.pos()[1].is_finite()).then_some((r.pos()[0], r.pos()[1]))
}

fn xy_or_nan(rows: &[&Sample]) -> Vec<(f64, f64)> {
    rows.iter()
        .map(|r| xy(r).unwrap_or((f64::NAN, f64::NAN)))
        .collect()
}

/// Split rows at role changes; each run repeats the previous run's last row
/// so the path stays connected.
fn role_runs<'r, 'a>(rows: &'r [&'a Sample]) -> Vec<(Role, &'r [&'a Sample])> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=rows.len() {
        if i == rows.len() || rows[i].role != rows[i - 1].role {
            out.push((rows[start].role, &rows[start.saturating_sub(1)..i]));
            start = i;
        }
    }
    out
}

/// Hollow circle at the start, filled circle at the end.
fn endpoints(chart: &mut Chart, agent: &Agent) -> Result<(), PlotError> {
    let mut located = agent.rows.iter().filter_map(|r| Some((xy(r)?, r.role)));
    let Some((a, first_role)) = located.next() else {
        return Ok(());
    };
    let (b, last_role) = located.next_back().unwrap_or((a, first_role));
    let start = Circle::new(a, 7, agent.colour(first_role).stroke_width(2));
    let end = Circle::new(b, 6, agent.colour(last_role).filled());
    chart.draw_series([start])?;
    chart.draw_series([end])?;
    Ok(())
}

fn goals(
    chart: &Chart,
    plot: &Area,
    p: &Prepared,
    placer: &mut LabelPlacer,
) -> Result<(), PlotError> {
    for (i, g) in p.input.goals.iter().enumerate() {
        let c = to_px(chart, plot, g[0], g[1]);
        frame::draw_target(plot, c, style::GOAL)?;
        let marker = PxRect::sized(c.0 - 14, c.1 - 14, 28, 28);
        placer.reserve(marker);
        let label = format!("goal {i}"); // 0-based, as summary.json counts
        place_label(plot, placer, &label, marker, style::GOAL, false)?;
    }
    Ok(())
}

/// Place `text` near `anchor`; far placements get a thin leader line.
fn place_label(
    plot: &Area,
    placer: &mut LabelPlacer,
    text: &str,
    anchor: PxRect,
    colour: RGBColor,
    bold: bool,
) -> Result<bool, PlotError> {
    let font = if bold {
        style::bold(style::LABEL_PX, colour)
    } else {
        style::text(style::LABEL_PX, colour)
    };
    let (tw, th) = plot.estimate_text_size(text, &font)?;
    let cands = layout::candidates_around(anchor, tw as i32 + 8, th as i32 + 6, 5);
    let Some((i, r)) = placer.place(&cands) else {
        return Ok(false);
    };
    if i >= layout::RING {
        let line = vec![r.centre(), nearest_corner(anchor, r.centre())];
        plot.draw(&PathElement::new(line, colour.mix(0.6).stroke_width(1)))?;
    }
    frame::boxed_text(plot, text, r, font)?;
    Ok(true)
}

fn nearest_corner(r: PxRect, (x, y): (i32, i32)) -> (i32, i32) {
    (x.clamp(r.x0, r.x1), y.clamp(r.y0, r.y1))
}

/// Regular snapshots every `interval` steps (about ten) plus every event step.
pub(crate) fn snapshots<'a>(p: &Prepared<'a>) -> (u64, Vec<Snapshot<'a>>) {
    let (first, last) = p.step_range();
    let interval = layout::nice_interval(last - first, TARGET_SNAPSHOTS);
    let (first, last) = (first.ceil().max(0.0) as u64, last.floor().max(0.0) as u64);
    let mut snaps: Vec<Snapshot> = Vec::new();
    let mut s = first.div_ceil(interval) * interval;
    snaps.push(Snapshot {
        step: first,
        event: None,
    });
    while s <= last {
        snaps.push(Snapshot {
            step: p.nearest_step(s),
            event: None,
        });
        s += interval;
    }
    snaps.push(Snapshot {
        step: last,
        event: None,
    });
    snaps.sort_by_key(|s| s.step);
    snaps.dedup_by_key(|s| s.step);
    for e in p.input.events.iter().take(MAX_EVENT_HULLS) {
        let step = p.nearest_step(e.step);
        match snaps.iter_mut().find(|s| s.step == step) {
            Some(s) if s.event.is_none() => s.event = Some(e),
            Some(_) => {}
            None => snaps.push(Snapshot {
                step,
                event: Some(e),
            }),
        }
    }
    snaps.sort_by_key(|s| s.step);
    (interval, snaps)
}

fn hulls(
    chart: &Chart,
    plot: &Area,
    p: &Prepared,
    snaps: &[Snapshot],
    placer: &mut LabelPlacer,
) -> Result<(), PlotError> {
    let mut anchors = Vec::with_capacity(snaps.len());
    for snap in snaps {
        let Some(rows) = p.rows_at(snap.step) else {
            continue;
        };
        let vehicles: Vec<&&Sample> = rows
            .iter()
            .filter(|r| r.role != Role::VirtualLeader && xy(r).is_some())
            .filter(|r| p.input.flies(r.id, snap.step))
            .collect();
        let pts: Vec<(i32, i32)> = vehicles
            .iter()
            .map(|r| to_px(chart, plot, r.pos()[0], r.pos()[1]))
            .collect();
        let colour = snap.event.map_or(HULL, |e| event_colour(&e.kind));
        outline(plot, &pts, colour, snap.event.is_some())?;
        dots(plot, p, &vehicles, &pts)?;
        if let Some(r) = PxRect::around_points(&pts) {
            anchors.push((snap, r, colour));
        }
    }
    hull_labels(plot, placer, anchors)
}

/// `k=step` beside each hull; event labels first, as readers look for them.
fn hull_labels(
    plot: &Area,
    placer: &mut LabelPlacer,
    mut anchors: Vec<(&Snapshot, PxRect, RGBColor)>,
) -> Result<(), PlotError> {
    anchors.sort_by_key(|(s, _, _)| s.event.is_none());
    for (snap, anchor, colour) in anchors {
        let text = format!("k={}", snap.step);
        place_label(plot, placer, &text, anchor, colour, snap.event.is_some())?;
    }
    Ok(())
}

/// Closed convex hull outline through pixel points.
fn outline(
    plot: &Area,
    pts: &[(i32, i32)],
    colour: RGBColor,
    event: bool,
) -> Result<(), PlotError> {
    let as_f: Vec<Vector2<f64>> = pts
        .iter()
        .map(|&(x, y)| Vector2::new(f64::from(x), f64::from(y)))
        .collect();
    // Fewer than three points off one line: the outline is the points.
    let mut hull: Vec<(i32, i32)> = ConvexHull::new(&as_f).map_or_else(
        |_| pts.to_vec(),
        |h| {
            h.vertices()
                .iter()
                .map(|v| (v.x as i32, v.y as i32))
                .collect()
        },
    );
    if let Some(&first) = hull.first() {
        hull.push(first);
    }
    frame::polyline(plot, &hull, colour, if event { 2 } else { 1 })
}

/// Vehicle positions at a snapshot, in their path colours.
fn dots(plot: &Area, p: &Prepared, rows: &[&&Sample], pts: &[(i32, i32)]) -> Result<(), PlotError> {
    for (r, &c) in rows.iter().zip(pts) {
        let colour = p
            .agents
            .iter()
            .find(|a| a.id == r.id)
            .map_or(INK, |a| a.colour(r.role));
        plot.draw(&Circle::new(c, 3, colour.filled()))?;
    }
    Ok(())
}

/// Short text for an event in the legend list.
pub(crate) fn event_text(e: &EventLabel) -> String {
    format!("k={}  {}", e.step, style::event_label(e))
}

/// Legend swatch for a vehicle path.
pub(crate) fn vehicle_glyph(agent: &Agent, role: Role) -> Glyph {
    Glyph::Line(agent.colour(role), 3)
}

/// Legend row for a vehicle's path while it has `role`.
pub(crate) fn legend_item(agent: &Agent, role: Role) -> LegendItem {
    let what = if role == Role::Leader {
        "leader"
    } else {
        "follower"
    };
    LegendItem::new(
        vehicle_glyph(agent, role),
        format!("vehicle {} ({what})", agent.id),
    )
}
