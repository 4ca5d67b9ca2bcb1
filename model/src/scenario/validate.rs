//! The whole-file checks serde cannot make; each failure is a [`Finding`]
//! naming the field (and the element's byte offset where known).

use toml::Spanned;

use super::{
    EnvironmentSpec, Finding, FormationSpec, Graph, MAX_DT, MAX_SPEED, MIN_DT, MethodKind,
    Scenario, VehicleSpec, distance,
};

impl Scenario {
    /// The whole-file checks serde cannot make.
    pub fn validate(&self) -> Result<(), Finding> {
        self.validate_rates()?;
        self.validate_vehicles()?;
        self.validate_goals()?;
        self.validate_obstacles()?;
        self.validate_formations()?;
        self.validate_graph()?;
        self.environment.validate()?;
        positive(
            "realtime.command_timeout_s",
            self.realtime.command_timeout_s,
        )?;
        positive("realtime.stale_after_s", self.realtime.stale_after_s)?;
        crate::containment::spec::validate_scenario(self)?;
        self.validate_faults()?;
        self.validate_hosts()?;
        self.validate_python()?;
        Ok(())
    }

    fn validate_faults(&self) -> Result<(), Finding> {
        for (i, f) in self.faults.iter().enumerate() {
            if let Some(p) = f.get_ref().problem(self.vehicles.len()) {
                return Err(finding(format!("faults[{i}]"), Some(f.span().start), p));
            }
        }
        Ok(())
    }

    /// Times and speeds a vehicle can fly: a period a companion computer
    /// keeps (and a `Duration` holds), a speed a multirotor reaches, and
    /// an LOS leader that cannot step over its goal.
    fn validate_flyable(&self) -> Result<(), Finding> {
        positive("dt", self.dt)?;
        positive("speed", self.speed)?;
        if !(MIN_DT..=MAX_DT).contains(&self.dt) {
            return Err(finding(
                "dt",
                None,
                format!(
                    "{} s is no control period a vehicle flies: it must lie in \
                     [{MIN_DT}, {MAX_DT}] s (1 kHz to 1 Hz)",
                    self.dt
                ),
            ));
        }
        if self.speed > MAX_SPEED {
            return Err(finding(
                "speed",
                None,
                format!(
                    "{} m/s is beyond any vehicle (at most {MAX_SPEED} m/s, a racing quadrotor's)",
                    self.speed
                ),
            ));
        }
        let stride = self.speed * self.dt;
        let sphere = 2.0 * self.los.goal_tolerance;
        if self.method.family() == MethodKind::Los && stride > sphere {
            return Err(finding(
                "speed",
                None,
                format!(
                    "the leader flies {stride:.3} m a period (speed x dt), more than the \
                     {sphere:.3} m across its goal sphere (2 x los.goal_tolerance): it would \
                     step over every goal and never arrive"
                ),
            ));
        }
        Ok(())
    }

    fn validate_rates(&self) -> Result<(), Finding> {
        self.validate_flyable()?;
        positive("collision_radius", self.collision_radius)?;
        positive("lidar.max_range", self.lidar.max_range)?;
        positive("lidar.fov_deg", self.lidar.fov_deg)?;
        finite("lidar.offset", self.lidar.offset)?;
        let l = &self.los;
        for (name, v) in [
            ("los.k_l", l.k_l),
            ("los.l_u", l.l_u),
            ("los.k_s", l.k_s),
            ("los.avoid_radius", l.avoid_radius),
            ("los.goal_tolerance", l.goal_tolerance),
            ("los.ignore_radius", l.ignore_radius),
        ] {
            positive(name, v)?;
        }
        finite("los.k0", l.k0)?;
        finite("los.k_p", l.k_p)?;
        if let Some(a) = l.brake_accel
            && (a.is_nan() || a <= 0.0)
        {
            return Err(finding(
                "los.brake_accel",
                None,
                format!("must be a positive number (or inf), got {a}"),
            ));
        }
        if let Some(t) = l.response_time
            && (!t.is_finite() || t < 0.0)
        {
            return Err(finding(
                "los.response_time",
                None,
                format!("must be a finite number >= 0, got {t}"),
            ));
        }
        if self.max_steps == 0 {
            return Err(finding("max_steps", None, "must be at least 1"));
        }
        if !(1..=shared::msg::MAX_BEAMS as u32).contains(&self.lidar.beams) {
            return Err(finding(
                "lidar.beams",
                None,
                format!("must be 1..={}", shared::msg::MAX_BEAMS),
            ));
        }
        if self.lidar.scan_every == 0 {
            return Err(finding("lidar.scan_every", None, "must be at least 1"));
        }
        Ok(())
    }

    fn validate_vehicles(&self) -> Result<(), Finding> {
        let min_vehicles = match self.method.family() {
            MethodKind::Containment => 4,
            _ => 1,
        };
        if self.vehicles.len() < min_vehicles {
            return Err(finding(
                "vehicles",
                None,
                format!(
                    "{} vehicle(s) given, the {:?} method needs at least {min_vehicles}",
                    self.vehicles.len(),
                    self.method
                ),
            ));
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            if !v.get_ref().position.iter().all(|x| x.is_finite()) {
                return Err(finding(
                    format!("vehicles[{i}].position"),
                    Some(v.span().start),
                    "must be finite numbers",
                ));
            }
        }
        self.validate_fixed_attributes()?;
        let min_gap = 2.0 * self.collision_radius;
        let starts: Vec<[f64; 3]> = self.vehicles.iter().map(|v| v.get_ref().position).collect();
        if let Some((i, j, d)) = first_too_close(&starts, min_gap) {
            return Err(finding(
                format!("vehicles[{j}].position"),
                Some(self.vehicles[j].span().start),
                format!(
                    "is {d:.3} m from vehicles[{i}]: closer than two collision radii ({min_gap:.2} m)"
                ),
            ));
        }
        Ok(())
    }

    /// Fixed attributes: LOS only, all or none, each of 1..=N exactly once.
    fn validate_fixed_attributes(&self) -> Result<(), Finding> {
        let given: Vec<(usize, &Spanned<VehicleSpec>)> = self
            .vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| v.get_ref().attribute.is_some())
            .collect();
        let Some((first, _)) = given.first() else {
            return Ok(());
        };
        let at = |i: usize| Some(self.vehicles[i].span().start);
        let field = |i: usize| format!("vehicles[{i}].attribute");
        if self.method.family() != MethodKind::Los {
            return Err(finding(
                field(*first),
                at(*first),
                "fixed attributes are for method = \"los\"",
            ));
        }
        if let Some(i) =
            (0..self.vehicles.len()).find(|i| self.vehicles[*i].get_ref().attribute.is_none())
        {
            return Err(finding(
                field(i),
                at(i),
                "is missing: give an attribute to every vehicle or to none",
            ));
        }
        let n = self.vehicles.len() as u32;
        let mut seen = std::collections::BTreeMap::new();
        for (i, v) in given {
            let a = v.get_ref().attribute.unwrap_or(0);
            if !(1..=n).contains(&a) {
                return Err(finding(
                    field(i),
                    at(i),
                    format!("{a} is not one of 1..={n}"),
                ));
            }
            if let Some(j) = seen.insert(a, i) {
                return Err(finding(
                    field(i),
                    at(i),
                    format!("{a} is already vehicles[{j}]'s"),
                ));
            }
        }
        Ok(())
    }

    fn validate_goals(&self) -> Result<(), Finding> {
        let at = Some(self.goals.span().start);
        let goals = self.goals.get_ref();
        if goals.is_empty() {
            return Err(finding("goals", at, "the mission needs at least one goal"));
        }
        if goals.len() > shared::msg::MAX_GOALS {
            return Err(finding(
                "goals",
                at,
                format!("at most {} goals", shared::msg::MAX_GOALS),
            ));
        }
        for (i, g) in goals.iter().enumerate() {
            if !g.iter().all(|x| x.is_finite()) {
                return Err(finding(format!("goals[{i}]"), at, "must be finite numbers"));
            }
        }
        Ok(())
    }

    fn validate_obstacles(&self) -> Result<(), Finding> {
        for (i, o) in self.obstacles.iter().enumerate() {
            let at = Some(o.span().start);
            let b = o.get_ref();
            let all = b.min.iter().chain(&b.max).chain([&b.yaw_deg]);
            if !all.into_iter().all(|x| x.is_finite()) {
                return Err(finding(
                    format!("obstacles[{i}]"),
                    at,
                    "must be finite numbers",
                ));
            }
            if (0..3).any(|k| b.max[k] <= b.min[k]) {
                return Err(finding(
                    format!("obstacles[{i}].max"),
                    at,
                    "must exceed `min` on every axis",
                ));
            }
        }
        Ok(())
    }

    fn validate_formations(&self) -> Result<(), Finding> {
        if self.method.family() != MethodKind::Los {
            return Ok(());
        }
        let n = self.vehicles.len() as u32;
        for (i, f) in self.formations.iter().enumerate() {
            let at = Some(f.span().start);
            let spec = f.get_ref();
            if self.formations[..i]
                .iter()
                .any(|g| g.get_ref().name == spec.name)
            {
                return Err(finding(
                    format!("formations[{i}].name"),
                    at,
                    format!("formation {:?} is defined twice", spec.name),
                ));
            }
            validate_slots(spec, i, at, n)?;
        }
        self.validate_formation_names(n)
    }

    /// The formations `[los]` names must exist (a lone vehicle needs none).
    fn validate_formation_names(&self, n: u32) -> Result<(), Finding> {
        let names = [
            Some(&self.los.formation),
            self.los.chokepoint_formation.as_ref(),
        ];
        for (field, name) in ["los.formation", "los.chokepoint_formation"]
            .iter()
            .zip(names)
        {
            if let Some(name) = name
                && n > 1
                && self.formation_index(name).is_none()
            {
                return Err(finding(
                    *field,
                    None,
                    format!("no formation named {name:?} in [[formations]]"),
                ));
            }
        }
        Ok(())
    }

    fn validate_graph(&self) -> Result<(), Finding> {
        let n = self.vehicles.len();
        match &self.comms.graph {
            Graph::All => Ok(()),
            Graph::KNearest(k) if *k == 0 || *k >= n.max(2) => Err(finding(
                "comms.graph.k-nearest",
                None,
                format!("k must be 1..{n}"),
            )),
            Graph::KNearest(_) => Ok(()),
            Graph::Links(links) => {
                for (i, [a, b]) in links.iter().enumerate() {
                    if *a as usize >= n || *b as usize >= n || a == b {
                        return Err(finding(
                            format!("comms.graph.links[{i}]"),
                            None,
                            format!("[{a}, {b}] must join two different vehicles below {n}"),
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}

impl EnvironmentSpec {
    fn validate(&self) -> Result<(), Finding> {
        for (i, w) in self.wind.iter().enumerate() {
            finite(&format!("environment.wind[{i}]"), *w)?;
        }
        for (name, v) in [
            (
                "environment.downwash_coefficient",
                self.downwash_coefficient,
            ),
            ("environment.gust_std_mps", self.gust_std_mps),
            (
                "environment.position_noise_std_m",
                self.position_noise_std_m,
            ),
            (
                "environment.velocity_noise_std_mps",
                self.velocity_noise_std_mps,
            ),
            ("environment.range_noise_std_m", self.range_noise_std_m),
        ] {
            finite(name, v)?;
            if v < 0.0 {
                return Err(finding(
                    name,
                    None,
                    format!("must not be negative, got {v}"),
                ));
            }
        }
        positive(
            "environment.downwash_max_range_m",
            self.downwash_max_range_m,
        )?;
        positive(
            "environment.gust_time_constant_s",
            self.gust_time_constant_s,
        )?;
        let cone = self.downwash_cone_half_angle_deg;
        if !(cone.is_finite() && cone > 0.0 && cone < 90.0) {
            return Err(finding(
                "environment.downwash_cone_half_angle_deg",
                None,
                format!("must lie in (0, 90) degrees, got {cone}"),
            ));
        }
        Ok(())
    }
}

/// Every follower attribute 2..=n has exactly one slot, and every slot is a
/// follower's with a positive, finite offset.
fn validate_slots(
    spec: &FormationSpec,
    i: usize,
    at: Option<usize>,
    n: u32,
) -> Result<(), Finding> {
    // One pass over the slots, not one per attribute: every agent checks
    // its scenario, and a formation has a slot per vehicle.
    let mut counts = vec![0usize; n as usize + 1];
    for s in &spec.slots {
        if let Some(c) = counts.get_mut(s.attribute as usize) {
            *c += 1;
        }
    }
    for attr in 2..=n {
        let count = counts[attr as usize];
        if count != 1 {
            return Err(finding(
                format!("formations[{i}].slots"),
                at,
                format!(
                    "formation {:?} needs exactly one slot for attribute {attr} (found {count}); \
                     followers have attributes 2..={n}",
                    spec.name
                ),
            ));
        }
    }
    for (k, s) in spec.slots.iter().enumerate() {
        let field = format!("formations[{i}].slots[{k}]");
        if !(2..=n).contains(&s.attribute) {
            return Err(finding(
                field,
                at,
                format!("attribute {} is not a follower (2..={n})", s.attribute),
            ));
        }
        if ![s.distance, s.yaw_deg, s.pitch_deg]
            .iter()
            .all(|x| x.is_finite())
            || s.distance <= 0.0
        {
            return Err(finding(field, at, "distance must be > 0 and all finite"));
        }
    }
    Ok(())
}

pub(super) fn finding(
    field: impl Into<String>,
    at: Option<usize>,
    message: impl Into<String>,
) -> Finding {
    Finding {
        field: field.into(),
        at,
        message: message.into(),
    }
}

/// The first pair `(i, j)`, `i < j`, in that order, of `positions` closer
/// than `min_gap`, with their distance. Compared within cells `min_gap`
/// wide (each point against its own and the 26 neighbouring cells), so a
/// swarm's check grows with its size, not its square; the pair found is
/// the one a comparison of every pair in order would find first.
fn first_too_close(positions: &[[f64; 3]], min_gap: f64) -> Option<(usize, usize, f64)> {
    if min_gap.is_nan() || min_gap <= 0.0 {
        return None;
    }
    let cell = |p: &[f64; 3]| p.map(|x| (x / min_gap).floor() as i64);
    let mut cells: std::collections::BTreeMap<[i64; 3], Vec<usize>> = Default::default();
    for (i, p) in positions.iter().enumerate() {
        cells.entry(cell(p)).or_default().push(i);
    }
    let mut first: Option<(usize, usize, f64)> = None;
    for (i, a) in positions.iter().enumerate() {
        let c = cell(a);
        let around = (-1i64..=1)
            .flat_map(|x| (-1i64..=1).flat_map(move |y| (-1i64..=1).map(move |z| [x, y, z])));
        for o in around {
            let key = [0, 1, 2].map(|k| c[k].saturating_add(o[k]));
            for &j in cells.get(&key).into_iter().flatten().filter(|&&j| j > i) {
                let d = distance(a, &positions[j]);
                if d < min_gap && first.is_none_or(|(_, fj, _)| j < fj) {
                    first = Some((i, j, d));
                }
            }
        }
        if first.is_some() {
            // Every later i pairs after this one.
            return first;
        }
    }
    first
}

fn positive(field: &str, v: f64) -> Result<(), Finding> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(finding(
            field,
            None,
            format!("must be a positive number, got {v}"),
        ))
    }
}

fn finite(field: &str, v: f64) -> Result<(), Finding> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(finding(field, None, format!("must be finite, got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::{distance, first_too_close};

    /// Every pair in order, as the check compared them before cells.
    fn every_pair(p: &[[f64; 3]], min_gap: f64) -> Option<(usize, usize, f64)> {
        (0..p.len())
            .flat_map(|i| (i + 1..p.len()).map(move |j| (i, j)))
            .map(|(i, j)| (i, j, distance(&p[i], &p[j])))
            .find(|(_, _, d)| *d < min_gap)
    }

    #[test]
    fn cells_find_the_pair_every_pair_would() {
        // A fixed linear congruential draw: crowded boxes, some pairs close.
        let mut x: u64 = 7;
        let mut draw = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for round in 0..200 {
            let n = 2 + round % 40;
            let side = 0.5 + (round % 7) as f64;
            let p: Vec<[f64; 3]> = (0..n)
                .map(|_| [draw() * side, draw() * side, draw() * side * 0.1 - 3.0])
                .collect();
            assert_eq!(
                first_too_close(&p, 0.3),
                every_pair(&p, 0.3),
                "round {round}"
            );
        }
        assert_eq!(first_too_close(&[[0.0; 3], [0.0; 3]], 0.0), None);
    }
}
