//! `separation.png`: minimum vehicle–vehicle distance and minimum
//! vehicle–obstacle clearance vs step, with r and 2r reference lines.

use crate::plot::data::Prepared;
use crate::plot::frame::{self, Glyph, LegendItem, Marker, PanelSpec};
use crate::plot::style::{RADIUS, RADIUS2, pretty_label};
use crate::plot::{Obstacle, PlotError, Role, SEPARATION_SIZE, Sample};
use plotters::prelude::*;
use std::path::Path;

/// A series of (step, value) points.
type Points = Vec<(f64, f64)>;

const MARKED: [&str; 2] = ["collision", "agent_lost"];

pub(crate) fn draw(p: &Prepared, path: &Path) -> Result<(), PlotError> {
    let (pairs, clearance) = metrics(p);
    frame::render(path, SEPARATION_SIZE, |root| {
        let body = frame::header(root, &p.title("separation"), &p.subtitle())?;
        let (legend, panels) = body.split_vertically(44);
        frame::legend_row(&legend, &legend_items(p))?;
        let marks = frame::event_markers(&p.input.events, &MARKED, |e| pretty_label(&e.label));
        let areas = panels.split_evenly((2, 1));
        let x_desc = p.step_axis_desc();
        let top = Series {
            pts: &pairs,
            what: "Minimum vehicle–vehicle distance",
            y_desc: "distance (m)",
            empty: "fewer than two vehicles at every step",
        };
        let bottom = Series {
            pts: &clearance,
            what: "Minimum vehicle–obstacle clearance (centre to box surface)",
            y_desc: "clearance (m)",
            empty: "no obstacles in this run",
        };
        panel(p, &areas[0], &top, None, &marks)?;
        panel(p, &areas[1], &bottom, Some(&x_desc), &marks)?;
        Ok(())
    })
}

struct Series<'s> {
    pts: &'s [(f64, f64)],
    what: &'s str,
    y_desc: &'s str,
    empty: &'s str,
}

fn panel(
    p: &Prepared,
    area: &frame::Area,
    s: &Series,
    x_desc: Option<&str>,
    marks: &[Marker],
) -> Result<(), PlotError> {
    let Some((lo, hi, lo_x)) = extent(s.pts) else {
        return frame::empty_panel(area, &format!("{}: {}", s.what, s.empty));
    };
    let r = valid_radius(p.input.collision_radius);
    let top = hi.max(r.map_or(0.0, |r| 2.4 * r));
    let captions = [format!("{} — min {lo:.3} m at step {lo_x:.0}", s.what)];
    let spec = PanelSpec {
        captions: &captions,
        x: p.step_range(),
        y: frame::padded(lo.min(0.0), top, 0.06),
        y_desc: s.y_desc,
        x_desc,
        headroom: !marks.is_empty(),
    };
    let mut chart = frame::time_panel(area, &spec)?;
    if let Some(r) = r {
        danger_band(&mut chart, r)?;
        frame::hline(&mut chart, r, RADIUS)?;
        frame::hline(&mut chart, 2.0 * r, RADIUS2)?;
    }
    frame::markers(&mut chart, marks, true)?;
    frame::series(&mut chart, s.pts, crate::plot::style::INK, 2)
}

/// Light red band below the collision radius.
fn danger_band(chart: &mut frame::Chart, r: f64) -> Result<(), PlotError> {
    let (x, y) = (chart.x_range(), chart.y_range());
    let band = Rectangle::new(
        [(x.start, y.start), (x.end, r.min(y.end))],
        RADIUS.mix(0.08).filled(),
    );
    chart.draw_series(std::iter::once(band))?;
    Ok(())
}

fn valid_radius(r: f64) -> Option<f64> {
    (r.is_finite() && r > 0.0).then_some(r)
}

/// (min, max, x of min) over the finite values.
fn extent(pts: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let mut out: Option<(f64, f64, f64)> = None;
    for &(x, v) in pts.iter().filter(|p| p.1.is_finite()) {
        out = Some(match out {
            None => (v, v, x),
            Some((lo, hi, _)) if v < lo => (v, hi.max(v), x),
            Some((lo, hi, lx)) => (lo, hi.max(v), lx),
        });
    }
    out
}

/// Per step: minimum pairwise distance and minimum signed clearance (NaN where undefined).
pub(crate) fn metrics(p: &Prepared) -> (Points, Points) {
    let obstacles = &p.input.obstacles;
    let mut pairs = Vec::with_capacity(p.step_count());
    let mut clearance = Vec::with_capacity(p.step_count());
    let mut pos: Vec<[f64; 3]> = Vec::new();
    for (step, rows) in p.steps() {
        pos.clear();
        pos.extend(rows.iter().filter(|r| is_vehicle(r)).map(|r| r.pos()));
        pairs.push((step as f64, min_pair_distance(&pos)));
        clearance.push((step as f64, min_clearance(&pos, obstacles)));
    }
    (pairs, clearance)
}

fn is_vehicle(r: &Sample) -> bool {
    r.role != Role::VirtualLeader && r.pos().iter().all(|v| v.is_finite())
}

/// O(N²) minimum distance between any two points; NaN for fewer than two.
pub(crate) fn min_pair_distance(pos: &[[f64; 3]]) -> f64 {
    let mut best = f64::INFINITY;
    for (i, a) in pos.iter().enumerate() {
        for b in &pos[i + 1..] {
            best = best.min(dist2(a, b));
        }
    }
    if best.is_finite() {
        best.sqrt()
    } else {
        f64::NAN
    }
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

fn min_clearance(pos: &[[f64; 3]], obstacles: &[Obstacle]) -> f64 {
    let all = pos
        .iter()
        .flat_map(|p| obstacles.iter().map(move |o| signed_distance(p, o)));
    let best = all.fold(f64::INFINITY, f64::min);
    if best.is_finite() { best } else { f64::NAN }
}

/// Distance from `p` to the box surface; negative inside the box.
pub(crate) fn signed_distance(p: &[f64; 3], b: &Obstacle) -> f64 {
    let p = b.to_local(p);
    let mut outside = 0.0;
    let mut inside = f64::INFINITY;
    for ((&v, &a), &c) in p.iter().zip(&b.min).zip(&b.max) {
        let d = (a.min(c) - v).max(v - a.max(c));
        outside += d.max(0.0).powi(2);
        inside = inside.min(-d);
    }
    if outside > 0.0 {
        outside.sqrt()
    } else {
        -inside
    }
}

fn legend_items(p: &Prepared) -> Vec<LegendItem> {
    let mut items = vec![LegendItem::new(
        Glyph::Line(crate::plot::style::INK, 2),
        "minimum over vehicles",
    )];
    if let Some(r) = valid_radius(p.input.collision_radius) {
        items.push(LegendItem::new(
            Glyph::Dashed(RADIUS),
            format!("collision radius r = {r} m"),
        ));
        items.push(LegendItem::new(
            Glyph::Dashed(RADIUS2),
            format!("2r = {} m", 2.0 * r),
        ));
    }
    items.extend(frame::event_legend(&p.input.events, &MARKED));
    items
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distance_outside_on_and_inside() {
        let b = Obstacle {
            min: [0.0, 0.0, 0.0],
            max: [2.0, 2.0, 2.0],
            yaw_deg: 0.0,
        };
        assert!((signed_distance(&[3.0, 1.0, 1.0], &b) - 1.0).abs() < 1e-12);
        assert!((signed_distance(&[3.0, 3.0, 1.0], &b) - 2f64.sqrt()).abs() < 1e-12);
        assert!((signed_distance(&[1.5, 1.0, 1.0], &b) + 0.5).abs() < 1e-12);
        assert_eq!(signed_distance(&[2.0, 1.0, 1.0], &b), 0.0);
        // Yawed by 45° about its centre (1, 1): a corner now points along +x,
        // at 1 + √2.
        let b = Obstacle { yaw_deg: 45.0, ..b };
        assert!((signed_distance(&[3.0, 1.0, 1.0], &b) - (2.0 - 2f64.sqrt())).abs() < 1e-12);
    }

    #[test]
    fn min_pair_distance_cases() {
        assert!(min_pair_distance(&[[0.0; 3]]).is_nan());
        let pts = [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 2.0]];
        assert!((min_pair_distance(&pts) - 2.0).abs() < 1e-12);
    }
}
