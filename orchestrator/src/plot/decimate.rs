//! Polyline reduction to what the pixels can show.

/// Split a series at non-finite y values into finite runs.
pub(crate) fn finite_runs(points: &[(f64, f64)]) -> Vec<&[(f64, f64)]> {
    points
        .split(|p| !(p.0.is_finite() && p.1.is_finite()))
        .filter(|run| !run.is_empty())
        .collect()
}

/// M4 reduction of a series sorted by x: per pixel column keep the first,
/// minimum, maximum and last point, which draws exactly like the full series.
pub(crate) fn m4(points: &[(f64, f64)], x_range: (f64, f64), columns: u32) -> Vec<(f64, f64)> {
    let columns = columns.max(1) as f64;
    let span = (x_range.1 - x_range.0).max(f64::MIN_POSITIVE);
    if points.len() as f64 <= 4.0 * columns {
        return points.to_vec();
    }
    let column = |x: f64| ((x - x_range.0) / span * columns).floor() as i64;
    let mut out = Vec::with_capacity(4 * columns as usize + 4);
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let end = start + points[start..].partition_point(|p| column(p.0) == c);
        push_bucket(&points[start..end], &mut out);
        start = end;
    }
    out
}

fn push_bucket(bucket: &[(f64, f64)], out: &mut Vec<(f64, f64)>) {
    let (mut lo, mut hi) = (0, 0);
    for (i, p) in bucket.iter().enumerate() {
        if p.1 < bucket[lo].1 {
            lo = i;
        }
        if p.1 > bucket[hi].1 {
            hi = i;
        }
    }
    let mut picks = [0, lo.min(hi), lo.max(hi), bucket.len() - 1];
    picks.sort_unstable();
    let mut last = usize::MAX;
    for i in picks {
        if i != last {
            out.push(bucket[i]);
            last = i;
        }
    }
}

/// Drop path points closer than `eps` to the last kept point (always keeps
/// both ends), for x–y paths whose points are dense on screen.
pub(crate) fn thin(points: &[(f64, f64)], eps: f64) -> Vec<(f64, f64)> {
    let Some((&first, rest)) = points.split_first() else {
        return Vec::new();
    };
    let eps2 = eps * eps;
    let mut out = vec![first];
    for (i, &p) in rest.iter().enumerate() {
        let last = out[out.len() - 1];
        let d2 = (p.0 - last.0).powi(2) + (p.1 - last.1).powi(2);
        if d2 >= eps2 || i == rest.len() - 1 {
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn m4_keeps_extremes_and_ends() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 5_000 { 9.0 } else { (i % 7) as f64 }))
            .collect();
        let out = m4(&pts, (0.0, 9_999.0), 100);
        assert!(out.len() <= 400);
        assert_eq!(out.first(), pts.first());
        assert_eq!(out.last(), pts.last());
        assert!(out.contains(&(5_000.0, 9.0)));
        assert!(out.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn m4_leaves_short_series_alone() {
        let pts = vec![(0.0, 1.0), (1.0, 2.0)];
        assert_eq!(m4(&pts, (0.0, 1.0), 100), pts);
    }

    #[test]
    fn finite_runs_split_at_nan() {
        let pts = vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 1.0), (3.0, 2.0)];
        let runs = finite_runs(&pts);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[1].len(), 2);
    }

    #[test]
    fn thin_drops_dense_points() {
        let pts: Vec<(f64, f64)> = (0..=1000).map(|i| (i as f64 * 0.001, 0.0)).collect();
        let out = thin(&pts, 0.1);
        assert_eq!(out.len(), 11);
        assert_eq!(out.last(), Some(&(1.0, 0.0)));
    }
}
