//! Embedded DejaVu Sans, registered with plotters' ab_glyph font table.
//!
//! DejaVu fonts are © Bitstream / DejaVu authors under the Bitstream Vera
//! licence (free to embed and redistribute); they come from the `dejavu` crate.

use crate::plot::PlotError;
use plotters::style::{FontStyle, register_font};
use std::sync::OnceLock;

/// Family name every text style uses; plotters' own defaults ask for it too.
pub(crate) const FAMILY: &str = "sans-serif";

static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Register the embedded fonts once per process.
pub(crate) fn ensure_registered() -> Result<(), PlotError> {
    REGISTERED
        .get_or_init(register_all)
        .clone()
        .map_err(PlotError::Font)
}

fn register_all() -> Result<(), String> {
    let faces: [(FontStyle, &'static [u8], &str); 2] = [
        (FontStyle::Normal, dejavu::sans::regular(), "DejaVu Sans"),
        (FontStyle::Bold, dejavu::sans::bold(), "DejaVu Sans Bold"),
    ];
    for (style, bytes, name) in faces {
        register_font(FAMILY, style, bytes).map_err(|_| format!("{name} is not a valid font"))?;
    }
    Ok(())
}
