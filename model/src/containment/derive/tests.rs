//! The derived layout's promises: rest points strictly inside the hull
//! where eq. 5.10 puts them, pairs apart at full and narrowed width, and a
//! refusal that says by how much a crowded polygon falls short.

use super::*;
use crate::containment::topology::Topology;
use crate::hull::ConvexHull;

const NEEDS: LayoutNeeds = LayoutNeeds {
    pair_m: 0.4,
    wall_distance_m: 0.5,
    width_step_m: 0.05,
    gap_m: None,
};

fn vertices(p: &Polygon) -> Vec<Vector2<f64>> {
    p.slots().iter().map(|s| s.at).collect()
}

/// The smallest regular polygon (0.25 m steps) `derive` lays `followers`
/// out in, and what it derived.
fn sized(leaders: u16, followers: u16, needs: &LayoutNeeds) -> (Polygon, DerivedTopology) {
    let roster = Roster::new(followers, leaders).unwrap();
    (0..40)
        .map(|k| Polygon::regular(usize::from(leaders), 1.5 + 0.25 * f64::from(k), 0.8).unwrap())
        .find_map(|p| derive(roster, &p, needs).ok().map(|d| (p, d)))
        .expect("a large enough polygon holds them")
}

/// Where eq. 5.10 rests the followers of `edges`: `X p_L`.
fn rest_by_topology(roster: Roster, polygon: &Polygon, edges: &[Edge]) -> Vec<Vector2<f64>> {
    let t = Topology::new(
        roster.followers() as u16,
        roster.leaders() as u16,
        edges.to_vec(),
    )
    .expect("the derived edges are a topology");
    let x = t.follower_mixing();
    let leaders: Vec<Vector2<f64>> = (0..roster.leaders())
        .map(|j| {
            polygon
                .vertex(super::super::attribute::LeaderIndex(j as u16))
                .unwrap()
        })
        .collect();
    (0..roster.followers())
        .map(|i| (0..leaders.len()).map(|j| x[(i, j)] * leaders[j]).sum())
        .collect()
}

#[test]
fn rest_points_lie_inside_and_bodies_keep_apart_at_full_and_narrowed_width() {
    for leaders in [3, 4, 5, 6, 8, 10] {
        for followers in [0, 1, 5, 26, 56] {
            let (polygon, d) = sized(leaders, followers, &NEEDS);
            let roster = Roster::new(followers, leaders).unwrap();
            assert_eq!(d.rest.len(), usize::from(followers));
            let v = vertices(&polygon);
            let hull = ConvexHull::new(&v).unwrap();
            let rest = rest_by_topology(roster, &polygon, &d.edges);
            for (p, q) in d.rest.iter().zip(&rest) {
                assert!(
                    hull.strictly_contains(p),
                    "{leaders}+{followers}: {p} outside"
                );
                // Six-decimal weights move a rest point by micrometres.
                assert!((p - q).norm() < 1e-5, "{leaders}+{followers}: {q} vs {p}");
            }
            let bodies: Vec<Vector2<f64>> = v.iter().chain(&rest).copied().collect();
            for share in [1.0, 0.5 * (1.0 + d.share), d.share] {
                let sep = min_separation(&bodies, share);
                assert!(
                    sep >= NEEDS.pair_m - 1e-5,
                    "{leaders}+{followers} at {share} of its width: bodies {sep:.3} m apart"
                );
            }
        }
    }
}

#[test]
fn the_layout_holds_down_to_what_a_narrow_gap_needs() {
    // A 6-gon of circumradius 3 is 6 m wide: a 2.5 m gap needs it at
    // (2.5 - 2 x 0.5 - 0.05) / 6 = 0.24 of its width.
    let polygon = Polygon::regular(6, 3.0, 0.8).unwrap();
    let needs = LayoutNeeds {
        gap_m: Some(2.5),
        ..NEEDS
    };
    let roster = Roster::new(8, 6).unwrap();
    let d = derive(roster, &polygon, &needs).unwrap();
    assert!((d.share - 1.45 / 6.0).abs() < 1e-9, "{}", d.share);
    let bodies: Vec<Vector2<f64>> = vertices(&polygon).into_iter().chain(d.rest).collect();
    assert!(min_separation(&bodies, d.share) >= 0.4);
}

#[test]
fn a_crowded_polygon_is_refused_with_its_shortfall() {
    let polygon = Polygon::regular(6, 1.5, 0.8).unwrap();
    let needs = LayoutNeeds {
        gap_m: Some(2.8),
        ..NEEDS
    };
    let e = derive(Roster::new(40, 6).unwrap(), &polygon, &needs).unwrap_err();
    assert_eq!(e.followers, 40);
    assert!(e.shrunk && (e.width_m - 1.75).abs() < 1e-9, "{e:?}");
    assert!(e.closest_m > 0.0 && e.closest_m < 0.4, "{e:?}");
    // The shortfall is real: no layout of 40 keeps them apart here.
    let msg = e.to_string();
    assert!(
        msg.starts_with(
            "40 followers do not fit in the 6-leader polygon at the shrunk width 1.75 m: \
             the closest pair comes "
        ),
        "{msg}"
    );
    let short = format!("{:.2} m short of 2r + margin = 0.40 m", 0.4 - e.closest_m);
    assert!(msg.contains(&short), "{msg}");
}

/// A containment scenario: `followers` below a regular 6-gon of
/// circumradius `circumradius`, `edges` as given (or left out), through a
/// gap `gap` m wide.
fn scenario_text(followers: usize, circumradius: f64, edges: &str, gap: f64) -> String {
    let h = gap / 2.0;
    let mut t = format!(
        "name = \"auto\"\nmethod = \"containment\"\ndt = 0.2\nspeed = 0.5\n\
         goals = [[10.0, 0.0, 2.5]]\n\
         [[obstacles]]\nmin = [2.0, {h}, 0.0]\nmax = [4.0, 6.0, 4.0]\n\
         [[obstacles]]\nmin = [2.0, -6.0, 0.0]\nmax = [4.0, {}, 4.0]\n\
         [containment]\nfollowers = {followers}\nleaders = 6\n{edges}\n\
         virtual_start = [-4.0, 0.0, 2.5]\n\
         [containment.polygon]\nshape = \"regular\"\nsides = 6\ncircumradius = {circumradius}\nlead = 0.8\n",
        -h
    );
    for i in 0..followers {
        let (x, y) = (-20.0 - (i / 8) as f64, (i % 8) as f64 - 4.0);
        t += &format!("[[vehicles]]\nposition = [{x}, {y}, 2.5]\nrole = \"follower\"\n");
    }
    for k in 0..6 {
        let a = f64::from(k) * std::f64::consts::FRAC_PI_3;
        let (x, y) = (-6.0 + 2.0 * a.cos(), 2.0 * a.sin());
        t += &format!("[[vehicles]]\nposition = [{x}, {y}, 2.5]\n");
    }
    t
}

#[test]
fn the_loader_derives_auto_or_omitted_edges_alike() {
    let parse = |edges: &str| {
        Scenario::parse(&scenario_text(12, 2.5, edges, 3.0), "auto.toml")
            .unwrap()
            .containment
            .unwrap()
            .topology()
            .unwrap()
    };
    let auto = parse("edges = \"auto\"");
    assert_eq!(auto, parse(""));
    assert_eq!(auto.roster(), Roster::new(12, 6).unwrap());
}

#[test]
fn check_refuses_too_many_followers_naming_the_field_and_the_shortfall() {
    let e = Scenario::parse(&scenario_text(40, 1.5, "", 2.8), "crowded.toml")
        .unwrap_err()
        .to_string();
    // The default wall margin (0.1 m): (2.8 - 2 x 0.25 - 0.05) / 3 = 0.75
    // of the 3 m wide polygon.
    assert!(
        e.starts_with(
            "crowded.toml:1: `containment.edges`: \"auto\": 40 followers do not fit in the \
             6-leader polygon at the shrunk width 2.25 m"
        ),
        "{e}"
    );
    assert!(e.contains("short of 2r + margin = 0.40 m"), "{e}");
}
