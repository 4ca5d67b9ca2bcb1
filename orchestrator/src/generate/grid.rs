//! `gen grid N`: a generated LOS swarm, the bench's `grid-N`.

use std::fmt::Write as _;

/// A generated LOS swarm: a leader with `n − 1` followers in a grid behind
/// it, each starting on its own slot; communication graph = 8 nearest, so
/// most followers fly on the leader's state relayed by their neighbours.
/// Followers carry no LiDAR, so the figure is the swarm's, not the rays'.
pub fn scenario(n: usize) -> String {
    let cols = (n as f64).sqrt().ceil() as usize;
    let offsets: Vec<(f64, f64)> = (1..n)
        .map(|k| {
            let (row, col) = ((k - 1) / cols, (k - 1) % cols);
            (
                -(row as f64 + 1.0),
                (col as f64 - (cols as f64 - 1.0) / 2.0),
            )
        })
        .collect();
    // Attributes by distance to the goal far ahead on +x (listing A.2): the
    // leader is 1; the nearest follower N, ..., the farthest 2.
    let goal = (9.0, 0.0);
    let mut order: Vec<usize> = (0..offsets.len()).collect();
    let d = |i: usize| ((goal.0 - offsets[i].0).powi(2) + (goal.1 - offsets[i].1).powi(2)).sqrt();
    order.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
    let mut slots = String::new();
    let mut attribute = vec![0; offsets.len()];
    for (rank, &i) in order.iter().enumerate() {
        attribute[i] = n - rank;
        let (x, y) = offsets[i];
        let dist = (x * x + y * y).sqrt();
        let yaw = y.atan2(x).to_degrees();
        let _ = writeln!(
            slots,
            "  {{ attribute = {}, distance = {dist:.6}, yaw_deg = {yaw:.6} }},",
            attribute[i]
        );
    }
    // Fixed attributes: with 8 neighbours each, nobody could rank the whole
    // swarm by distance; the ranks are the ones listing A.2 would give.
    let mut vehicles = String::from("[[vehicles]]\nposition = [0.0, 0.0, 2.0]\nattribute = 1\n");
    for ((x, y), a) in offsets.iter().zip(&attribute) {
        let _ = write!(
            vehicles,
            "[[vehicles]]\nposition = [{x}, {y}, 2.0]\nlidar = false\nattribute = {a}\n"
        );
    }
    // Eight nearest, or everyone in a swarm too small to have eight others.
    let k = 8.min(n - 1);
    format!(
        "name = \"grid-{n}\"\nmethod = \"los\"\ndt = 0.05\nspeed = 1.0\nmax_steps = 200\n\
         goals = [[{}, {}, 2.0]]\n\n[los]\nk_s = 0.05\navoidance = false\nformation = \"grid\"\n\n\
         [comms]\ngraph = {{ k-nearest = {k} }}\n\n[[formations]]\nname = \"grid\"\nslots = [\n{slots}]\n\n{vehicles}",
        goal.0, goal.1
    )
}

#[cfg(test)]
mod tests {
    use model::scenario::Scenario;

    #[test]
    fn every_grid_passes_check_with_its_vehicle_count() {
        for n in [2, 3, 9, 25, 128] {
            let text = super::scenario(n);
            let s = Scenario::parse_with(&text, "grid", world::validate)
                .unwrap_or_else(|e| panic!("grid-{n}: {e}"));
            assert_eq!(s.vehicles.len(), n);
            assert_eq!(s.fixed_attributes().map(|a| a.len()), Some(n));
        }
    }
}
