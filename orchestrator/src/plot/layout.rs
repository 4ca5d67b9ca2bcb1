//! Pixel geometry: label placement without overlaps, equal-aspect ranges,
//! round snapshot intervals.

/// Pixel rectangle, `x1`/`y1` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PxRect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl PxRect {
    pub(super) fn sized(x: i32, y: i32, w: i32, h: i32) -> Self {
        PxRect {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        }
    }

    /// Smallest rectangle holding every point.
    pub(super) fn around_points(points: &[(i32, i32)]) -> Option<Self> {
        let first = *points.first()?;
        let init = PxRect::sized(first.0, first.1, 0, 0);
        Some(points.iter().fold(init, |r, &(x, y)| PxRect {
            x0: r.x0.min(x),
            y0: r.y0.min(y),
            x1: r.x1.max(x),
            y1: r.y1.max(y),
        }))
    }

    fn overlaps(&self, o: &PxRect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    fn inside(&self, o: &PxRect) -> bool {
        self.x0 >= o.x0 && self.y0 >= o.y0 && self.x1 <= o.x1 && self.y1 <= o.y1
    }

    pub(super) fn centre(&self) -> (i32, i32) {
        ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)
    }
}

/// Greedy placement: each label takes the first free candidate box.
pub(crate) struct LabelPlacer {
    bounds: PxRect,
    taken: Vec<PxRect>,
}

impl LabelPlacer {
    pub(super) fn new(bounds: PxRect) -> Self {
        LabelPlacer {
            bounds,
            taken: Vec::new(),
        }
    }

    /// Keep labels off `r` (e.g. a marker).
    pub(super) fn reserve(&mut self, r: PxRect) {
        self.taken.push(r);
    }

    /// The index and box of the first candidate inside the bounds that
    /// overlaps no earlier label; that box is then taken.
    pub(super) fn place(&mut self, candidates: &[PxRect]) -> Option<(usize, PxRect)> {
        let found = candidates
            .iter()
            .enumerate()
            .find(|(_, c)| c.inside(&self.bounds) && !self.taken.iter().any(|t| t.overlaps(c)));
        let (i, r) = found.map(|(i, r)| (i, *r))?;
        self.taken.push(r);
        Some((i, r))
    }
}

/// Number of candidates per ring returned by [`candidates_around`].
pub(crate) const RING: usize = 8;

/// Boxes of `w`×`h` around `anchor`, nearest ring first: above, below, right,
/// left, then the four corners; each further ring is one label height out.
pub(crate) fn candidates_around(anchor: PxRect, w: i32, h: i32, rings: i32) -> Vec<PxRect> {
    let (cx, cy) = anchor.centre();
    let mut out = Vec::with_capacity(RING * rings as usize);
    for k in 0..rings {
        let g = 4 + k * (h + 2);
        out.extend([
            PxRect::sized(cx - w / 2, anchor.y0 - g - h, w, h),
            PxRect::sized(cx - w / 2, anchor.y1 + g, w, h),
            PxRect::sized(anchor.x1 + g, cy - h / 2, w, h),
            PxRect::sized(anchor.x0 - g - w, cy - h / 2, w, h),
            PxRect::sized(anchor.x1 + g, anchor.y0 - g - h, w, h),
            PxRect::sized(anchor.x0 - g - w, anchor.y0 - g - h, w, h),
            PxRect::sized(anchor.x1 + g, anchor.y1 + g, w, h),
            PxRect::sized(anchor.x0 - g - w, anchor.y1 + g, w, h),
        ]);
    }
    out
}

/// A closed interval `(lo, hi)` in data units.
pub(crate) type Span = (f64, f64);

/// Grow the shorter data range so one metre is as long on x as on y in a
/// `px` = (width, height) plot.
pub(crate) fn equal_aspect(x: Span, y: Span, px: (u32, u32)) -> (Span, Span) {
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let scale = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    let grow = |r: (f64, f64), len: f64| {
        let mid = 0.5 * (r.0 + r.1);
        (mid - 0.5 * scale * len, mid + 0.5 * scale * len)
    };
    (grow(x, w), grow(y, h))
}

/// A 1-2-5 interval that splits `span` into about `target` parts (≥ 1).
pub(crate) fn nice_interval(span: f64, target: f64) -> u64 {
    if span.is_nan() || span <= 0.0 {
        return 1;
    }
    let raw = span / target;
    let decade = 10f64.powf(raw.log10().floor());
    let best = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .min_by(|a, b| {
            (span / a - target)
                .abs()
                .total_cmp(&(span / b - target).abs())
        })
        .unwrap_or(raw);
    (best.round() as u64).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placer_avoids_overlap_and_bounds() {
        let mut placer = LabelPlacer::new(PxRect::sized(0, 0, 100, 100));
        let anchor = PxRect::sized(40, 40, 10, 10);
        let c = candidates_around(anchor, 20, 10, 2);
        let (i, first) = placer.place(&c).unwrap();
        assert_eq!(i, 0);
        let (j, second) = placer.place(&c).unwrap();
        assert!(j > 0 && !first.overlaps(&second));
        let outside = [PxRect::sized(95, 0, 20, 10)];
        assert!(placer.place(&outside).is_none());
    }

    #[test]
    fn equal_aspect_grows_the_short_axis() {
        let (x, y) = equal_aspect((0.0, 10.0), (0.0, 1.0), (200, 100));
        assert_eq!(x, (0.0, 10.0));
        assert!((y.1 - y.0 - 5.0).abs() < 1e-9 && (y.0 + y.1 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn nice_intervals() {
        assert_eq!(nice_interval(5000.0, 10.0), 500);
        assert_eq!(nice_interval(1200.0, 10.0), 100);
        assert_eq!(nice_interval(3.0, 10.0), 1);
        assert_eq!(nice_interval(0.0, 10.0), 1);
    }
}
