use super::fixtures::{chain, square_chain};
use super::*;

fn attr(n: u16) -> Attribute {
    Attribute::new(n).unwrap()
}

fn dead(formation: &Formation, lost: &[u16]) -> Vec<bool> {
    formation
        .roster()
        .vehicle_attributes()
        .map(|a| !lost.contains(&a.get()))
        .collect()
}

/// The new attribute of each old one, V last; 0 for a lost vehicle
/// (attributes start at 1).
fn renumbered(s: &Survivors) -> Vec<u16> {
    s.renumbering
        .pairs()
        .map(|(_, n)| n.map_or(0, Attribute::get))
        .collect()
}

#[test]
fn nobody_lost_changes_nothing() {
    let f = Formation::thesis();
    let s = shrink_to_survivors(&f, &dead(&f, &[])).unwrap();
    assert_eq!(s.formation, f);
    assert!(s.reattached.is_empty());
}

#[test]
fn rear_leader_lost() {
    let f = Formation::thesis();
    let s = shrink_to_survivors(&f, &dead(&f, &[7])).unwrap();
    assert_eq!(renumbered(&s), [1, 2, 3, 4, 5, 6, 0, 7, 8]);
    assert_eq!(s.formation.polygon().len(), 3);
    assert!(s.reattached.is_empty());
}

#[test]
fn front_right_lost_is_replaced_by_the_leader_behind_it() {
    let f = Formation::thesis();
    let s = shrink_to_survivors(&f, &dead(&f, &[5])).unwrap();
    // L7 takes L5's role (new 5); L8 becomes 7; V becomes 8.
    assert_eq!(renumbered(&s), [1, 2, 3, 4, 0, 6, 5, 7, 8]);
    // Both cross: L7 to the front-right vertex, L8 to the rear middle.
    assert_eq!(s.moved, vec![attr(5), attr(7)]);
    let front = s.formation.polygon().slots()[0];
    assert_eq!(front.at, f.polygon().slots()[0].at);
    let v = s.formation.roster().virtual_leader();
    assert!(
        s.formation
            .topology()
            .neighbours(attr(5))
            .iter()
            .any(|&(j, _)| j == v)
    );
}

#[test]
fn front_left_lost_is_replaced_by_the_leader_behind_it() {
    let f = Formation::thesis();
    let s = shrink_to_survivors(&f, &dead(&f, &[6])).unwrap();
    assert_eq!(s.renumbering.apply(attr(8)), Some(attr(6)));
    assert_eq!(s.renumbering.apply(attr(7)), Some(attr(7)));
}

#[test]
fn follower_lost() {
    let f = Formation::thesis();
    let s = shrink_to_survivors(&f, &dead(&f, &[2])).unwrap();
    assert_eq!(s.formation.roster(), Roster::new(3, 4).unwrap());
    assert!(s.moved.is_empty(), "every leader keeps its vertex");
    assert_eq!(s.renumbering.apply(attr(5)), Some(attr(4)));
    assert_eq!(s.renumbering.apply(attr(9)), Some(attr(8)));
}

#[test]
fn fewer_than_three_leaders_fail() {
    let f = Formation::thesis();
    let e = shrink_to_survivors(&f, &dead(&f, &[5, 8])).unwrap_err();
    assert_eq!(
        e.to_string(),
        "only 2 leaders survive; a containment hull needs at least 3"
    );
    let e = shrink_to_survivors(&f, &[true; 3]).unwrap_err();
    assert_eq!(
        e,
        LossError::AliveLength {
            expected: 8,
            got: 3
        }
    );
}

#[test]
fn cut_off_follower_fails_without_reattach() {
    let f = chain();
    let e = shrink_to_survivors_with(&f, &dead(&f, &[1]), Reattach::Never, DEFAULT_SPACING_M)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "F2 would have no path from any leader after losing F1"
    );
}

#[test]
fn cut_off_follower_is_re_anchored_on_the_leaders() {
    let f = chain();
    let s = shrink_to_survivors(&f, &dead(&f, &[1])).unwrap();
    // F2 (now F1) rested on F1, which rested on L3's vertex: it now
    // hears every leader and rests strictly inside the triangle.
    assert!(s.reattached.is_empty());
    let t = s.formation.topology();
    let from: Vec<u16> = t.neighbours(attr(1)).iter().map(|(j, _)| j.get()).collect();
    assert_eq!(from, vec![2, 3, 4]);
    let rest = s.formation.rest_positions(&ScaleVector::ONE)[0];
    let shape = crate::containment::anchor::HalfPlanes::new(s.formation.polygon());
    assert!(shape.margin(&rest) > 0.2, "{rest}");
}

#[test]
fn losing_one_of_three_leaders_fails() {
    let f = chain();
    let e = shrink_to_survivors(&f, &dead(&f, &[3])).unwrap_err();
    assert_eq!(e, LossError::TooFewLeaders { remaining: 2 });
}

#[test]
fn cut_off_leader_reattaches_to_nearest_source() {
    let f = square_chain();
    let s = shrink_to_survivors(&f, &dead(&f, &[5])).unwrap();
    // L6 (now L5) lost its only edge, from the rear-left vertex; the
    // nearest surviving leader is L4 at the front-left.
    assert_eq!(s.redirected, vec![Edge::new(5, 4, 0.15)]);
    assert!(s.reattached.is_empty());
    let e = shrink_to_survivors_with(&f, &dead(&f, &[5]), Reattach::Never, DEFAULT_SPACING_M)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "L6 would have no path from V after losing L5"
    );
}

/// Smallest centre distance between rest positions at lateral scale `s`.
fn closest_pair(f: &Formation, s: f64) -> f64 {
    let rest = f.rest_positions(&ScaleVector::lateral(s));
    let bodies = &rest[..f.roster().vehicles()];
    let mut best = f64::INFINITY;
    for (k, a) in bodies.iter().enumerate() {
        for b in &bodies[k + 1..] {
            best = best.min((a - b).norm());
        }
    }
    best
}

fn strictly_inside(f: &Formation, s: f64) -> f64 {
    let rest = f.rest_positions(&ScaleVector::lateral(s));
    let r = f.roster();
    let corners: Vec<_> = r.leader_attributes().map(|l| rest[l.index()]).collect();
    let hull = crate::hull::ConvexHull::new(&corners).unwrap();
    r.follower_attributes()
        .map(|a| hull.signed_clearance(&rest[a.index()]))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn front_right_lost_the_triangle_still_narrows_to_a_third() {
    // The `containment` scenario's clearance: radius 0.15 m, 0.35 m
    // from the walls; a 2.0 m gap needs the 3.0 m front edge at 1/3.
    let f = Formation::thesis();
    let s = shrink_to_survivors(&f, &dead(&f, &[5])).unwrap();
    let g = &s.formation;
    // The rear leader left (L8, now L7) moves to the rear middle.
    let rear = g.polygon().slots()[2].at;
    assert!((rear - Vector2::new(-2.8, 0.0)).norm() < 1e-12, "{rear}");
    let c = crate::containment::scaling::Clearance {
        radius_m: 0.15,
        separation_margin_m: 0.1,
        wall_margin_m: 0.35,
    };
    let limits = crate::containment::scaling::ScalingLimits::new(g, c);
    assert!(limits.min_lateral() < 0.2, "{limits:?}");
    assert!(limits.needed_width_m() < 2.0, "{limits:?}");
    for scale in [1.0, 1.0 / 3.0, 0.25] {
        assert!(closest_pair(g, scale) >= 0.4 - 1e-9, "{scale}");
        assert!(strictly_inside(g, scale) > 0.05, "{scale}");
    }
    // Both losses of a rear vertex redirect the edges from it.
    assert_eq!(
        s.redirected,
        vec![Edge::new(5, 7, 0.2), Edge::new(7, 5, 0.1)],
        "L5's role hears the rear leader, the rear leader the new front-right"
    );
}

#[test]
fn follower_lost_the_others_keep_their_rest_points_inside() {
    let f = Formation::thesis();
    let before = f.rest_positions(&ScaleVector::ONE);
    let s = shrink_to_survivors(&f, &dead(&f, &[2])).unwrap();
    let after = s.formation.rest_positions(&ScaleVector::ONE);
    // F1, F3, F4 become F1, F2, F3 and rest where they did.
    for (old, new) in [(0, 0), (2, 1), (3, 2)] {
        assert!((before[old] - after[new]).norm() < 1e-9, "{old}");
    }
    assert!(strictly_inside(&s.formation, 1.0) > 0.4);
    assert!(strictly_inside(&s.formation, 0.25) > 0.05);
    // Their edges among themselves survive.
    let t = s.formation.topology();
    assert!(
        t.neighbours(attr(1))
            .iter()
            .any(|&(j, w)| j == attr(2) && w == 0.1)
    );
}

#[test]
fn every_single_loss_of_the_thesis_and_hexagon_formations_can_narrow() {
    // The `containment-hexagon` scenario's formation.
    let hexagon = {
        let e = Edge::new;
        #[rustfmt::skip]
        let edges = vec![
            e(7, 13, 0.2), e(7, 8, 0.1), e(7, 12, 0.2),
            e(8, 13, 0.2), e(8, 7, 0.1), e(8, 9, 0.2),
            e(9, 8, 0.2), e(9, 10, 0.1), e(10, 9, 0.2), e(10, 11, 0.1),
            e(11, 12, 0.2), e(11, 10, 0.1), e(12, 7, 0.2), e(12, 11, 0.1),
            e(1, 7, 0.182), e(1, 8, 0.106), e(1, 12, 0.212),
            e(2, 7, 0.106), e(2, 8, 0.182), e(2, 9, 0.212),
            e(3, 7, 0.149), e(3, 8, 0.149), e(3, 10, 0.101), e(3, 11, 0.101),
            e(4, 9, 0.182), e(4, 12, 0.182), e(4, 10, 0.068), e(4, 11, 0.068),
            e(5, 12, 0.211), e(5, 10, 0.105), e(5, 11, 0.184),
            e(6, 9, 0.211), e(6, 10, 0.184), e(6, 11, 0.105),
        ];
        let t = Topology::new(6, 6, edges).unwrap();
        Formation::new(t, Polygon::regular(6, 1.5, 0.8).unwrap()).unwrap()
    };
    let c = crate::containment::scaling::Clearance {
        radius_m: 0.15,
        separation_margin_m: 0.1,
        wall_margin_m: 0.35,
    };
    let gap = crate::containment::scaling::Corridor {
        left_m: 1.0,
        right_m: -1.0,
    };
    for f in [Formation::thesis(), hexagon] {
        for lost in f.roster().vehicle_attributes() {
            let s = shrink_to_survivors(&f, &dead(&f, &[lost.get()])).unwrap();
            // The scenarios' 2.0 m gap, 0.5 m wall distance each side.
            let limits = crate::containment::scaling::ScalingLimits::new(&s.formation, c);
            assert!(limits.needed_width_m() < 2.0, "lost {lost}: {limits:?}");
            let fit = limits.fit(&gap);
            assert!(strictly_inside(&s.formation, fit) > 0.0, "lost {lost}");
            assert!(closest_pair(&s.formation, fit) >= 0.4 - 1e-9, "lost {lost}");
        }
    }
}
