//! Colours, font sizes and text styles shared by every figure.

use crate::plot::font::FAMILY;
use crate::plot::{EventLabel, Role};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, IntoFont, RGBColor, TextStyle};

pub(crate) const TITLE_PX: f64 = 28.0;
pub(crate) const SUBTITLE_PX: f64 = 18.0;
pub(crate) const CAPTION_PX: f64 = 19.0;
pub(crate) const AXIS_DESC_PX: f64 = 19.0;
pub(crate) const TICK_PX: f64 = 16.0;
pub(crate) const LEGEND_PX: f64 = 17.0;
pub(crate) const LABEL_PX: f64 = 15.0;

pub(crate) const INK: RGBColor = RGBColor(25, 25, 30);
pub(crate) const MUTED: RGBColor = RGBColor(90, 90, 100);
pub(crate) const GRID: RGBColor = RGBColor(225, 225, 230);
pub(crate) const OBSTACLE_FILL: RGBColor = RGBColor(185, 185, 190);
pub(crate) const OBSTACLE_EDGE: RGBColor = RGBColor(105, 105, 115);
pub(crate) const HULL: RGBColor = RGBColor(70, 70, 95);
pub(crate) const VIRTUAL: RGBColor = RGBColor(40, 40, 40);
pub(crate) const GOAL: RGBColor = RGBColor(0, 120, 60);
pub(crate) const RADIUS: RGBColor = RGBColor(150, 0, 0);
pub(crate) const RADIUS2: RGBColor = RGBColor(235, 140, 0);

/// Warm hues for leaders.
const LEADERS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(245, 127, 14),
    RGBColor(150, 70, 40),
    RGBColor(225, 90, 160),
    RGBColor(190, 120, 0),
    RGBColor(150, 20, 70),
];

/// Cool hues for followers.
const FOLLOWERS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(30, 150, 60),
    RGBColor(23, 170, 190),
    RGBColor(120, 90, 190),
    RGBColor(0, 60, 130),
    RGBColor(100, 170, 60),
    RGBColor(40, 120, 120),
    RGBColor(90, 140, 230),
];

/// Colour of a vehicle's path while it has `role`; `rank` is its index
/// among the vehicles that ever have that role.
pub(crate) fn vehicle_colour(role: Role, rank: usize) -> RGBColor {
    match role {
        Role::Leader => LEADERS[rank % LEADERS.len()],
        Role::Follower => FOLLOWERS[rank % FOLLOWERS.len()],
        Role::VirtualLeader => VIRTUAL,
    }
}

/// Colour used for an event kind in every figure.
pub(crate) fn event_colour(kind: &str) -> RGBColor {
    match kind {
        "formation_change" => RGBColor(170, 0, 170),
        "attribute_change" => RGBColor(220, 120, 0),
        "goal_reached" => RGBColor(0, 140, 70),
        "agent_lost" => RGBColor(140, 90, 30),
        "collision" => RGBColor(220, 0, 0),
        "leader_change" => RGBColor(200, 90, 0),
        _ => RGBColor(60, 60, 60),
    }
}

/// Regular text with plotters' default anchoring (for axes and captions).
pub(crate) fn font(px: f64, colour: RGBColor) -> TextStyle<'static> {
    (FAMILY, px).into_font().color(&colour)
}

/// Regular text anchored at its top-left corner.
pub(crate) fn text(px: f64, colour: RGBColor) -> TextStyle<'static> {
    (FAMILY, px)
        .into_font()
        .color(&colour)
        .pos(Pos::new(HPos::Left, VPos::Top))
}

/// Bold text anchored at its top-left corner.
pub(crate) fn bold(px: f64, colour: RGBColor) -> TextStyle<'static> {
    (FAMILY, px, FontStyle::Bold)
        .into_font()
        .color(&colour)
        .pos(Pos::new(HPos::Left, VPos::Top))
}

/// Tick label with as many decimals as ticks `span / labels` apart need.
pub(crate) fn tick(v: f64, span: f64, labels: usize) -> String {
    let step = (span / labels.max(1) as f64).abs();
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 4.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// `"spread -> line"` → `"spread → line"`.
pub(crate) fn pretty_label(label: &str) -> String {
    label.replace("->", "→")
}

/// An event's label, or its kind in words when it has none.
pub(crate) fn event_label(e: &EventLabel) -> String {
    if e.label.is_empty() {
        e.kind.replace('_', " ")
    } else {
        pretty_label(&e.label)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_precision_follows_span() {
        assert_eq!(tick(12.0, 100.0, 10), "12");
        assert_eq!(tick(2.0, 4.4, 3), "2");
        assert_eq!(tick(0.5, 2.7, 6), "0.5");
        assert_eq!(tick(0.25, 1.0, 50), "0.25");
        assert_eq!(tick(-0.0001, 1.0, 6), "0.0");
    }
}
