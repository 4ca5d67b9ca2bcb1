//! Formations the loss tests (and the method's) shrink.

use super::*;

/// `edges` as `(to, from, weight)` over a regular polygon of `leaders`.
fn formation(followers: u16, leaders: u16, edges: &[(u16, u16, f64)]) -> Formation {
    let edges = edges.iter().map(|&(to, from, w)| Edge::new(to, from, w));
    let t = Topology::new(followers, leaders, edges.collect()).unwrap();
    let polygon = Polygon::regular(leaders as usize, 1.5, 0.8).unwrap();
    Formation::new(t, polygon).unwrap()
}

/// F1 <- L3; F2 <- F1 only; triangle of leaders, L5 hears only L3.
pub(crate) fn chain() -> Formation {
    let edges = [
        (1, 3, 0.3),
        (2, 1, 0.2),
        (3, 6, 0.2),
        (4, 6, 0.2),
        (3, 4, 0.1),
        (4, 3, 0.1),
        (5, 3, 0.1),
    ];
    formation(2, 3, &edges)
}

/// Square L3 (front-right), L4 (front-left), L5 (rear-left), L6
/// (rear-right); L6 hears only L5.
pub(crate) fn square_chain() -> Formation {
    let edges = [
        (1, 3, 0.3),
        (2, 6, 0.3),
        (3, 7, 0.2),
        (4, 7, 0.2),
        (3, 4, 0.1),
        (4, 3, 0.1),
        (5, 4, 0.2),
        (6, 5, 0.15),
    ];
    formation(2, 4, &edges)
}
