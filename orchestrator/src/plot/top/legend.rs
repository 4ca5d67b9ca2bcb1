//! The legend of `top.png`: what each line and marker is, then the list of
//! events; a column right of the plot, or a grid under it for wide runs.

use super::{Snapshot, event_text, legend_item};
use crate::plot::data::Prepared;
use crate::plot::frame::{self, Area, Glyph, LegendItem};
use crate::plot::style::{self, HULL, INK, OBSTACLE_EDGE, OBSTACLE_FILL, event_colour};
use crate::plot::{PlotError, Role};

const ROW_PX: i32 = 28;
const EVENT_ROW_PX: i32 = 24;
const HEADING_PX: i32 = 34;
const MAX_VEHICLE_ROWS: usize = 12;
/// Width of the legend when it stands right of the plot.
pub(crate) const COLUMN_W: u32 = 360;
/// Columns of the legend when it lies under the plot.
const GRID_COLS: usize = 4;

/// Where the legend goes: a column right of the plot, or a grid under it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Placement {
    Right,
    Below { key_cols: usize, rows: usize },
}

impl Placement {
    /// The grid for `keys` legend rows and `events` events under the plot.
    pub(super) fn below(keys: usize, events: usize) -> Placement {
        let key_cols = if events == 0 {
            GRID_COLS
        } else {
            GRID_COLS - 1
        };
        let rows = keys.div_ceil(key_cols).max(events.min(8)).max(1);
        Placement::Below { key_cols, rows }
    }

    /// Height the grid needs, px (0 for `Right`).
    pub(super) fn height(&self) -> u32 {
        match self {
            Placement::Right => 0,
            Placement::Below { rows, .. } => (HEADING_PX + 30 + *rows as i32 * ROW_PX) as u32,
        }
    }
}

pub(crate) fn draw(
    area: &Area,
    p: &Prepared,
    keys: Vec<LegendItem>,
    at: Placement,
) -> Result<(), PlotError> {
    match at {
        Placement::Right => column(area, p, keys),
        Placement::Below { key_cols, rows } => grid(area, p, keys, key_cols, rows),
    }
}

fn column(area: &Area, p: &Prepared, keys: Vec<LegendItem>) -> Result<(), PlotError> {
    let (w, h) = area.dim_in_pixel();
    heading(area, "Legend", 4, 16)?;
    let mut y = 16 + HEADING_PX;
    for item in keys {
        frame::legend_item(area, &fit(area, item, w as i32 - 24)?, 4, y)?;
        y += ROW_PX;
    }
    if p.input.events.is_empty() {
        return Ok(());
    }
    y += 14;
    heading(area, "Events", 4, y)?;
    let rows = ((h as i32 - 10 - y - HEADING_PX) / EVENT_ROW_PX).max(1) as usize;
    events(area, p, (4, y + HEADING_PX), w as i32 - 12, rows)
}

fn grid(
    area: &Area,
    p: &Prepared,
    keys: Vec<LegendItem>,
    key_cols: usize,
    rows: usize,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let col_w = (w as i32 - 100) / GRID_COLS as i32;
    let x0 = 90;
    heading(area, "Legend", x0, 18)?;
    for (i, item) in keys.into_iter().enumerate() {
        let (col, row) = ((i / rows) as i32, (i % rows) as i32);
        let item = fit(area, item, col_w - 16)?;
        frame::legend_item(
            area,
            &item,
            x0 + col * col_w,
            18 + HEADING_PX + row * ROW_PX,
        )?;
    }
    if p.input.events.is_empty() {
        return Ok(());
    }
    let ex = x0 + key_cols as i32 * col_w;
    heading(area, "Events", ex, 18)?;
    let rows = rows * ROW_PX as usize / EVENT_ROW_PX as usize;
    events(area, p, (ex, 18 + HEADING_PX), col_w - 8, rows)
}

fn heading(area: &Area, text: &str, x: i32, cy: i32) -> Result<(), PlotError> {
    let font = style::bold(style::CAPTION_PX, INK);
    area.draw(&plotters::element::Text::new(
        text.to_string(),
        (x, cy - 10),
        font,
    ))?;
    Ok(())
}

/// Legend rows: vehicles, markers, obstacles and hull colours.
pub(crate) fn key_items(p: &Prepared, interval: u64, snaps: &[Snapshot]) -> Vec<LegendItem> {
    let mut items = vehicle_items(p);
    if !p.virtual_track.is_empty() {
        items.push(LegendItem::new(
            Glyph::Dashed(style::VIRTUAL),
            "virtual leader",
        ));
    }
    items.push(LegendItem::new(Glyph::Ring(INK), "start"));
    items.push(LegendItem::new(Glyph::Dot(INK), "end"));
    if !p.input.goals.is_empty() {
        items.push(LegendItem::new(Glyph::Target(style::GOAL), "goal"));
    }
    if !p.input.obstacles.is_empty() {
        items.push(LegendItem::new(
            Glyph::Fill(OBSTACLE_FILL, OBSTACLE_EDGE),
            "obstacle (x–y footprint)",
        ));
    }
    items.push(LegendItem::new(
        Glyph::Line(HULL, 1),
        format!("swarm hull at step k, every {interval}"),
    ));
    let mut kinds: Vec<&str> = snaps
        .iter()
        .filter_map(|s| s.event.map(|e| e.kind.as_str()))
        .collect();
    kinds.sort_unstable();
    kinds.dedup();
    for kind in kinds {
        let label = format!("hull at {}", kind.replace('_', " "));
        items.push(LegendItem::new(Glyph::Line(event_colour(kind), 2), label));
    }
    items
}

/// One row per (vehicle, role) when few, else one per role.
fn vehicle_items(p: &Prepared) -> Vec<LegendItem> {
    let roles = [Role::Leader, Role::Follower];
    let per_vehicle: Vec<LegendItem> = p
        .agents
        .iter()
        .flat_map(|a| {
            roles
                .iter()
                .filter(|r| a.ever(**r))
                .map(move |r| legend_item(a, *r))
        })
        .collect();
    if per_vehicle.len() <= MAX_VEHICLE_ROWS {
        return per_vehicle;
    }
    roles
        .iter()
        .filter_map(|&role| {
            let with: Vec<_> = p.agents.iter().filter(|a| a.ever(role)).collect();
            let first = with.first()?;
            let name = if role == Role::Leader {
                "leaders"
            } else {
                "followers"
            };
            Some(LegendItem::new(
                Glyph::Line(first.colour(role), 3),
                format!("{} {name}", with.len()),
            ))
        })
        .collect()
}

/// The event list from `(x, y)` down, at most `rows` rows; the last row says
/// how many did not fit.
fn events(
    area: &Area,
    p: &Prepared,
    (x, y): (i32, i32),
    width: i32,
    rows: usize,
) -> Result<(), PlotError> {
    let all = &p.input.events;
    for (i, e) in all.iter().enumerate() {
        let cy = y + i as i32 * EVENT_ROW_PX;
        if i + 1 == rows && all.len() > rows {
            let more = LegendItem::new(Glyph::None, format!("… and {} more", all.len() - i));
            return frame::legend_item(area, &more, x, cy);
        }
        let mut item = LegendItem::new(Glyph::None, event_text(e));
        item.colour = event_colour(&e.kind);
        frame::legend_item(area, &fit(area, item, width)?, x, cy)?;
    }
    Ok(())
}

/// Shorten the label with "…" until swatch and text fit in `width` px.
fn fit(area: &Area, mut item: LegendItem, width: i32) -> Result<LegendItem, PlotError> {
    let font = style::text(style::LEGEND_PX, item.colour);
    let swatch = if matches!(item.glyph, Glyph::None) {
        0
    } else {
        42
    };
    let chars: Vec<char> = item.label.chars().collect();
    let mut n = chars.len();
    let mut text = item.label.clone();
    while area.estimate_text_size(&text, &font)?.0 as i32 + swatch > width && n > 1 {
        n -= 1;
        text = format!("{}…", chars[..n].iter().collect::<String>().trim_end());
    }
    item.label = text;
    Ok(item)
}
