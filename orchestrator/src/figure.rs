//! A figure `plot` wrote, read back as RGB pixels: for the plot's own tests
//! and the end-to-end tests, which check that each PNG has its size and is
//! more than a blank canvas.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, Result, ensure};

/// A decoded PNG (alpha, if any, dropped).
pub struct Png {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[u8; 3]>,
}

/// Reads the PNG at `path`; it must be RGB or RGBA.
pub fn decode(path: &Path) -> Result<Png> {
    let file = std::fs::File::open(path).with_context(|| path.display().to_string())?;
    let mut reader = png::Decoder::new(file)
        .read_info()
        .with_context(|| format!("{}: PNG header", path.display()))?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .with_context(|| format!("{}: PNG data", path.display()))?;
    let channels = info.color_type.samples();
    ensure!(
        channels >= 3,
        "{}: colour type {:?}",
        path.display(),
        info.color_type
    );
    let pixels = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Ok(Png {
        width: info.width,
        height: info.height,
        pixels,
    })
}

impl Png {
    /// How many distinct colours the image has.
    pub fn colours(&self) -> usize {
        self.counts().len()
    }

    /// The share of the pixels (0..=1) that the commonest colour covers.
    pub fn commonest_share(&self) -> f64 {
        let top = self.counts().values().max().copied().unwrap_or(0);
        top as f64 / self.pixels.len().max(1) as f64
    }

    fn counts(&self) -> HashMap<[u8; 3], usize> {
        let mut counts = HashMap::new();
        for p in &self.pixels {
            *counts.entry(*p).or_default() += 1;
        }
        counts
    }
}
