//! Building blocks shared by the figures: canvas, header, legends, time-series
//! panels, event markers and reference lines.

use crate::plot::decimate::{finite_runs, m4};
use crate::plot::layout::{LabelPlacer, PxRect};
use crate::plot::style::{self, INK, MUTED};
use crate::plot::{EventLabel, PlotError};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

pub(crate) type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws on a white RGB canvas of `size` and writes it to `path` as a PNG
/// (encoded with the `png` crate: plotters' `image` encoder is not built).
pub(crate) fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    write_png(path, size, &rgb)
}

fn write_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> Result<(), PlotError> {
    let io = |source: std::io::Error| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let encoding = |e: png::EncodingError| PlotError::Draw(format!("{}: {e}", path.display()));
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // As plotters' own encoder: about a third of the size of the default.
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().map_err(encoding)?;
    writer.write_image_data(rgb).map_err(encoding)?;
    writer.finish().map_err(encoding)
}

/// Bold centred title and a grey subtitle; returns the area below them.
pub(crate) fn header<'b>(
    root: &Area<'b>,
    title: &str,
    subtitle: &str,
) -> Result<Area<'b>, PlotError> {
    let (w, _) = root.dim_in_pixel();
    let title_style = style::bold(style::TITLE_PX, INK);
    let sub_style = style::text(style::SUBTITLE_PX, MUTED);
    let (tw, _) = root.estimate_text_size(title, &title_style)?;
    root.draw(&Text::new(
        title.to_string(),
        ((w as i32 - tw as i32) / 2, 14),
        title_style,
    ))?;
    let (sw, _) = root.estimate_text_size(subtitle, &sub_style)?;
    root.draw(&Text::new(
        subtitle.to_string(),
        ((w as i32 - sw as i32) / 2, 52),
        sub_style,
    ))?;
    Ok(root.split_vertically(84).1)
}

/// Swatch drawn before a legend label.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Glyph {
    Line(RGBColor, u32),
    Dashed(RGBColor),
    Fill(RGBColor, RGBColor),
    Ring(RGBColor),
    Dot(RGBColor),
    Target(RGBColor),
    None,
}

pub(crate) struct LegendItem {
    pub glyph: Glyph,
    pub label: String,
    pub colour: RGBColor,
}

impl LegendItem {
    pub(super) fn new(glyph: Glyph, label: impl Into<String>) -> Self {
        LegendItem {
            glyph,
            label: label.into(),
            colour: INK,
        }
    }
}

const SWATCH: i32 = 34;

/// Draw `glyph` in a `SWATCH`-wide box whose vertical centre is `cy`.
pub(crate) fn draw_glyph(area: &Area<'_>, glyph: Glyph, x: i32, cy: i32) -> Result<(), PlotError> {
    let line =
        |c: RGBColor, w: u32| PathElement::new(vec![(x, cy), (x + SWATCH, cy)], c.stroke_width(w));
    let mid = (x + SWATCH / 2, cy);
    match glyph {
        Glyph::Line(c, w) => area.draw(&line(c, w))?,
        Glyph::Dashed(c) => {
            for k in 0..3 {
                let x0 = x + k * 13;
                area.draw(&PathElement::new(
                    vec![(x0, cy), (x0 + 8, cy)],
                    c.stroke_width(2),
                ))?;
            }
        }
        Glyph::Fill(fill, edge) => {
            let r = [(x + 4, cy - 9), (x + SWATCH - 4, cy + 9)];
            area.draw(&Rectangle::new(r, fill.filled()))?;
            area.draw(&Rectangle::new(r, edge.stroke_width(1)))?;
        }
        Glyph::Ring(c) => area.draw(&Circle::new(mid, 6, c.stroke_width(2)))?,
        Glyph::Dot(c) => area.draw(&Circle::new(mid, 6, c.filled()))?,
        Glyph::Target(c) => draw_target(area, mid, c)?,
        Glyph::None => {}
    }
    Ok(())
}

/// Goal marker: ring with a cross.
pub(crate) fn draw_target(
    area: &Area<'_>,
    (x, y): (i32, i32),
    c: RGBColor,
) -> Result<(), PlotError> {
    area.draw(&Circle::new((x, y), 9, c.stroke_width(2)))?;
    area.draw(&PathElement::new(
        vec![(x - 13, y), (x + 13, y)],
        c.stroke_width(2),
    ))?;
    area.draw(&PathElement::new(
        vec![(x, y - 13), (x, y + 13)],
        c.stroke_width(2),
    ))?;
    Ok(())
}

/// One centred row of legend items (wraps onto a second row if needed).
pub(crate) fn legend_row(area: &Area<'_>, items: &[LegendItem]) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let font = style::text(style::LEGEND_PX, INK);
    let widths: Vec<i32> = items
        .iter()
        .map(|it| Ok(area.estimate_text_size(&it.label, &font)?.0 as i32 + SWATCH + 40))
        .collect::<Result<_, PlotError>>()?;
    let mut rows: Vec<Vec<usize>> = vec![vec![]];
    let mut used = 0;
    for (i, &iw) in widths.iter().enumerate() {
        if used + iw > w as i32 - 40 && used > 0 {
            rows.push(vec![]);
            used = 0;
        }
        used += iw;
        if let Some(r) = rows.last_mut() {
            r.push(i);
        }
    }
    for (k, row) in rows.iter().enumerate() {
        let total: i32 = row.iter().map(|&i| widths[i]).sum();
        let mut x = (w as i32 - total) / 2;
        let cy = 14 + 26 * k as i32;
        for &i in row {
            legend_item(area, &items[i], x, cy)?;
            x += widths[i];
        }
    }
    Ok(())
}

/// Swatch plus label with its vertical centre at `cy`.
pub(crate) fn legend_item(
    area: &Area<'_>,
    item: &LegendItem,
    x: i32,
    cy: i32,
) -> Result<(), PlotError> {
    draw_glyph(area, item.glyph, x, cy)?;
    let font = style::text(style::LEGEND_PX, item.colour);
    let text_x = if matches!(item.glyph, Glyph::None) {
        x
    } else {
        x + SWATCH + 8
    };
    area.draw(&Text::new(item.label.clone(), (text_x, cy - 9), font))?;
    Ok(())
}

/// What a time-series panel shows.
pub(crate) struct PanelSpec<'s> {
    /// Caption variants, longest first; the first that fits is used.
    pub captions: &'s [String],
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub y_desc: &'s str,
    pub x_desc: Option<&'s str>,
    /// Leave room at the top for marker labels.
    pub headroom: bool,
}

/// A captioned chart with tick labels, axis descriptions and a light grid.
pub(crate) fn time_panel<'a, 'b>(
    area: &'a Area<'b>,
    spec: &PanelSpec<'_>,
) -> Result<Chart<'a, 'b>, PlotError> {
    let (w, h) = area.dim_in_pixel();
    let font = (
        crate::plot::font::FAMILY,
        style::CAPTION_PX,
        FontStyle::Bold,
    )
        .into_font()
        .color(&INK);
    let caption = first_fitting(area, spec.captions, &font, w as i32 - 80)?;
    let y = if spec.headroom {
        (spec.y.0, spec.y.1 + 0.3 * (spec.y.1 - spec.y.0))
    } else {
        spec.y
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, font)
        .margin_top(6)
        .margin_right(28)
        .margin_left(8)
        .x_label_area_size(if spec.x_desc.is_some() { 62 } else { 30 })
        .y_label_area_size(92)
        .build_cartesian_2d(spec.x.0..spec.x.1, y.0..y.1)?;
    draw_mesh(&mut chart, spec, (w, h))?;
    Ok(chart)
}

/// Grid, ticks and axis descriptions, with tick counts that suit the size.
fn draw_mesh(
    chart: &mut Chart<'_, '_>,
    spec: &PanelSpec<'_>,
    (w, h): (u32, u32),
) -> Result<(), PlotError> {
    let x_labels = ((w as usize).saturating_sub(130) / 80).clamp(3, 12);
    let y_labels = ((h as usize).saturating_sub(90) / 32).clamp(3, 6);
    let ys = chart.y_range().end - chart.y_range().start;
    let xfmt = |v: &f64| format!("{v:.0}");
    let yfmt = move |v: &f64| style::tick(*v, ys, y_labels);
    chart
        .configure_mesh()
        .bold_line_style(style::GRID)
        .light_line_style(RGBColor(244, 244, 247))
        .axis_style(MUTED)
        .x_labels(x_labels)
        .y_labels(y_labels)
        .label_style(style::font(style::TICK_PX, INK))
        .axis_desc_style(style::font(style::AXIS_DESC_PX, INK))
        .x_desc(spec.x_desc.unwrap_or(""))
        .y_desc(spec.y_desc)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .draw()?;
    Ok(())
}

/// The first of `texts` at most `width` px wide in `font`, else the last.
pub(crate) fn first_fitting<'t>(
    area: &Area<'_>,
    texts: &'t [String],
    font: &TextStyle<'_>,
    width: i32,
) -> Result<&'t str, PlotError> {
    for t in texts {
        if area.estimate_text_size(t, font)?.0 as i32 <= width {
            return Ok(t);
        }
    }
    Ok(texts.last().map_or("", String::as_str))
}

/// Draw a series: split at NaN, M4-decimated to the panel's pixel width.
pub(crate) fn series(
    chart: &mut Chart<'_, '_>,
    points: &[(f64, f64)],
    colour: RGBColor,
    width: u32,
) -> Result<(), PlotError> {
    let columns = chart.plotting_area().dim_in_pixel().0;
    let x = chart.x_range();
    let area = chart.plotting_area().strip_coord_spec();
    for run in finite_runs(points) {
        let reduced = m4(run, (x.start, x.end), columns);
        let px: Vec<(i32, i32)> = reduced
            .iter()
            .map(|p| to_area_px(chart, &area, *p))
            .collect();
        polyline(&area, &px, colour, width)?;
    }
    Ok(())
}

/// Data point → pixel position relative to `area`'s top-left corner.
pub(crate) fn to_area_px(chart: &Chart<'_, '_>, area: &Area<'_>, p: (f64, f64)) -> (i32, i32) {
    let (x, y) = chart.backend_coord(&p);
    let (bx, by) = area.get_base_pixel();
    (x - bx, y - by)
}

/// Anti-aliased polyline `width` px wide, drawn segment by segment as
/// parallel 1-px lines (plotters' wide paths grow miter spikes at sharp turns).
pub(crate) fn polyline(
    area: &Area<'_>,
    pts: &[(i32, i32)],
    colour: RGBColor,
    width: u32,
) -> Result<(), PlotError> {
    if let [p] = pts {
        area.draw(&Circle::new(*p, width.max(2), colour.filled()))?;
        return Ok(());
    }
    let offsets: Vec<i32> = (0..width.max(1) as i32)
        .map(|o| o - (width.max(1) as i32 - 1) / 2)
        .collect();
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        if a == b {
            continue;
        }
        let shallow = (b.0 - a.0).abs() >= (b.1 - a.1).abs();
        for &o in &offsets {
            let d = if shallow { (0, o) } else { (o, 0) };
            let line = vec![(a.0 + d.0, a.1 + d.1), (b.0 + d.0, b.1 + d.1)];
            area.draw(&PathElement::new(line, colour.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// A vertical event marker.
pub(crate) struct Marker {
    pub x: f64,
    pub colour: RGBColor,
    pub label: String,
}

/// Markers for the events of `kinds`, each in its kind's colour, with the
/// text `label` gives it.
pub(crate) fn event_markers(
    events: &[EventLabel],
    kinds: &[&str],
    label: fn(&EventLabel) -> String,
) -> Vec<Marker> {
    let marked = events.iter().filter(|e| kinds.contains(&e.kind.as_str()));
    marked
        .map(|e| Marker {
            x: e.step as f64,
            colour: style::event_colour(&e.kind),
            label: label(e),
        })
        .collect()
}

/// A dashed swatch, named after its kind, for each of `kinds` that occurs
/// in `events`, so the legend names only markers that are drawn.
pub(crate) fn event_legend<'a>(
    events: &'a [EventLabel],
    kinds: &'a [&str],
) -> impl Iterator<Item = LegendItem> + 'a {
    let occurring = kinds
        .iter()
        .filter(|k| events.iter().any(|e| e.kind == **k));
    occurring.map(|k| LegendItem::new(Glyph::Dashed(style::event_colour(k)), k.replace('_', " ")))
}

/// Dashed vertical lines across the panel; with `labels`, each gets its text
/// near the top where it does not overlap another marker label.
pub(crate) fn markers(
    chart: &mut Chart<'_, '_>,
    marks: &[Marker],
    labels: bool,
) -> Result<(), PlotError> {
    let y = chart.y_range();
    for m in marks {
        let line = [(m.x, y.start), (m.x, y.end)];
        chart.draw_series(DashedLineSeries::new(line, 7, 5, m.colour.stroke_width(2)))?;
    }
    if labels {
        marker_labels(chart, marks)?;
    }
    Ok(())
}

fn marker_labels(chart: &Chart<'_, '_>, marks: &[Marker]) -> Result<(), PlotError> {
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    let base = area.get_base_pixel();
    let mut placer = LabelPlacer::new(PxRect::sized(0, 0, w as i32, h as i32));
    for m in marks.iter().filter(|m| !m.label.is_empty()) {
        let font = style::text(style::LABEL_PX, m.colour);
        let (tw, th) = area.estimate_text_size(&m.label, &font)?;
        let (tw, th) = (tw as i32 + 8, th as i32 + 6);
        let x = chart.backend_coord(&(m.x, 0.0)).0 - base.0;
        let cands: Vec<PxRect> = (0..3)
            .flat_map(|k| {
                [
                    PxRect::sized(x + 4, 4 + k * th, tw, th),
                    PxRect::sized(x - 4 - tw, 4 + k * th, tw, th),
                ]
            })
            .collect();
        if let Some((_, r)) = placer.place(&cands) {
            boxed_text(&area, &m.label, r, font)?;
        }
    }
    Ok(())
}

/// Text on a translucent white box filling `r`.
pub(crate) fn boxed_text(
    area: &Area<'_>,
    text: &str,
    r: PxRect,
    font: TextStyle<'_>,
) -> Result<(), PlotError> {
    let bg = WHITE.mix(0.85).filled();
    area.draw(&Rectangle::new([(r.x0, r.y0), (r.x1, r.y1)], bg))?;
    area.draw(&Text::new(text.to_string(), (r.x0 + 4, r.y0 + 3), font))?;
    Ok(())
}

/// Dashed horizontal reference line across the panel.
pub(crate) fn hline(chart: &mut Chart<'_, '_>, y: f64, colour: RGBColor) -> Result<(), PlotError> {
    let x = chart.x_range();
    let line = [(x.start, y), (x.end, y)];
    chart.draw_series(DashedLineSeries::new(line, 10, 6, colour.stroke_width(2)))?;
    Ok(())
}

/// A framed panel that says why there is nothing to show.
pub(crate) fn empty_panel(area: &Area<'_>, message: &str) -> Result<(), PlotError> {
    let (w, h) = area.dim_in_pixel();
    area.draw(&Rectangle::new(
        [(40, 10), (w as i32 - 40, h as i32 - 10)],
        style::GRID.stroke_width(2),
    ))?;
    let font = style::text(style::CAPTION_PX, MUTED);
    let (tw, th) = area.estimate_text_size(message, &font)?;
    let pos = ((w as i32 - tw as i32) / 2, (h as i32 - th as i32) / 2);
    area.draw(&Text::new(message.to_string(), pos, font))?;
    Ok(())
}

/// `[lo, hi]` padded by `pad` of its span, never empty.
pub(crate) fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 {
        let d = lo.abs().max(1.0) * 0.1;
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}
