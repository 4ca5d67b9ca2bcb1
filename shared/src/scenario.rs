//! The scenario file: vehicles, formations, goals, obstacles, gains, rates.
//!
//! A scenario is TOML read with serde (`deny_unknown_fields` everywhere), then
//! checked as a whole by [`Scenario::validate`]. Every error names the file,
//! the field and, where it can, the line — before any process starts.

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

/// The swarm method a scenario flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// LOS leader-follower (thesis ch. 3-4).
    Los,
    /// Formation-containment with a virtual leader (thesis ch. 5-6).
    Containment,
}

/// How the world integrates vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DynamicsKind {
    /// `p(t+dt) = p(t) + dt v_cmd`: the thesis listings' update rule.
    #[default]
    Kinematic,
    /// Rigid body with four rotors and an onboard flight controller
    /// (`world::dynamics::quadrotor`); parameters in `[quadrotor]`.
    Quadrotor,
}

/// How time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// The world steps only when every live agent has answered.
    #[default]
    Lockstep,
    /// Fixed rates against the wall clock; everyone uses its latest sample.
    Realtime,
}

/// The vehicle's part in the swarm, where the method has parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// LOS: leader or follower by attribute; containment: a LiDAR leader.
    #[default]
    Leader,
    /// Containment: a sensorless follower.
    Follower,
}

/// Speed law of eq. 3.14.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpeedLaw {
    /// The equation: a follower ahead of its slot slows down.
    #[default]
    Signed,
    /// The listing's `abs()` variant (reproduces thesis figs. 3.8-3.11).
    ListingAbs,
}

fn default_max_steps() -> u64 {
    4000
}
fn default_radius() -> f64 {
    0.15
}

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub method: Method,
    /// Control period, s.
    pub dt: f64,
    /// Steps after which an unfinished mission fails.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    #[serde(default)]
    pub dynamics: DynamicsKind,
    #[serde(default)]
    pub clock: ClockMode,
    /// Collision radius of every vehicle, m.
    #[serde(default = "default_radius")]
    pub collision_radius: f64,
    /// Leader (LOS) or virtual-leader (containment) speed, m/s.
    pub speed: f64,
    #[serde(default)]
    pub lidar: LidarSpec,
    #[serde(default)]
    pub comms: CommsSpec,
    #[serde(default)]
    pub los: LosSpec,
    #[serde(default)]
    pub formations: Vec<Spanned<FormationSpec>>,
    pub vehicles: Vec<Spanned<VehicleSpec>>,
    pub goals: Spanned<Vec<[f64; 3]>>,
    #[serde(default)]
    pub obstacles: Vec<Spanned<ObstacleSpec>>,
    /// Formation-containment set-up, required by `method = "containment"`.
    #[serde(default)]
    pub containment: Option<crate::containment_spec::ContainmentSpec>,
    /// Rigid-body parameters for `dynamics = "quadrotor"`, for every vehicle
    /// (each may override any of them in its own `quadrotor = { ... }`, see
    /// [`Scenario::quadrotor_table`]). The world checks them before launch
    /// (`world::validate`).
    #[serde(default)]
    pub quadrotor: Option<Spanned<toml::Table>>,
    /// Downwash, wind, sensor noise (all off by default).
    #[serde(default)]
    pub environment: EnvironmentSpec,
    /// Scheduled faults (kill, stall, beacon loss), see `shared::fault`.
    #[serde(default)]
    pub faults: Vec<Spanned<crate::fault::FaultSpec>>,
}

/// What the world adds to the vehicles' own physics (SPEC §1, "optional"):
/// rotor downwash between vehicles, wind, sensor noise. Everything is off by
/// default; every random draw comes from `seed`, so a lock-step run is
/// reproduced exactly. The kinematic model ignores forces and wind (noise
/// still applies). See `world::environment`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentSpec {
    /// Seed of every random draw (gusts, state noise, range noise).
    pub seed: u64,
    /// A vehicle below another inside its wake cone is pushed down
    /// (`world::dynamics::quadrotor::downwash_force`).
    pub downwash: bool,
    /// Half-angle at which the wake widens below the upper vehicle, degrees
    /// (0, 90). Chosen: free round jets spread at roughly 10-20°.
    pub downwash_cone_half_angle_deg: f64,
    /// Vertical distance beyond which the wake is ignored, m (> 0).
    pub downwash_max_range_m: f64,
    /// Fraction of the intercepted wake momentum flux that pushes down
    /// (1.0: full stagnation, an uncalibrated upper-end choice).
    pub downwash_coefficient: f64,
    /// Constant wind, world frame, m/s (air velocity; enters the drag).
    pub wind: [f64; 3],
    /// Standard deviation of the gusts on each world axis, m/s: a
    /// first-order Gauss-Markov process added to `wind`, the same everywhere.
    pub gust_std_mps: f64,
    /// Correlation time of the gusts, s (> 0).
    pub gust_time_constant_s: f64,
    /// White noise on the position each vehicle is served, per axis, m.
    pub position_noise_std_m: f64,
    /// White noise on the velocity each vehicle is served, per axis, m/s.
    pub velocity_noise_std_mps: f64,
    /// White noise on each LiDAR return that hits something, m.
    pub range_noise_std_m: f64,
}

impl Default for EnvironmentSpec {
    fn default() -> Self {
        Self {
            seed: 0,
            downwash: false,
            downwash_cone_half_angle_deg: 15.0,
            downwash_max_range_m: 1.5,
            downwash_coefficient: 1.0,
            wind: [0.0; 3],
            gust_std_mps: 0.0,
            gust_time_constant_s: 2.0,
            position_noise_std_m: 0.0,
            velocity_noise_std_mps: 0.0,
            range_noise_std_m: 0.0,
        }
    }
}

impl EnvironmentSpec {
    /// Whether anything random is drawn.
    pub fn is_noisy(&self) -> bool {
        self.gust_std_mps > 0.0
            || self.position_noise_std_m > 0.0
            || self.velocity_noise_std_mps > 0.0
            || self.range_noise_std_m > 0.0
    }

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

/// The LiDAR every sensing vehicle carries (SPEC §1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarSpec {
    /// Beams per scanner.
    pub beams: u32,
    /// Field of view of each scanner, degrees.
    pub fov_deg: f64,
    /// A return of exactly this range means "no hit", m.
    pub max_range: f64,
    /// Scanner 1 sits this far ahead of the body centre, scanner 2 as far
    /// behind it, m.
    pub offset: f64,
    /// Scan once every this many control steps.
    pub scan_every: u32,
}

impl Default for LidarSpec {
    fn default() -> Self {
        Self {
            beams: 684,
            fov_deg: 240.0,
            max_range: 4.0,
            offset: 0.1,
            scan_every: 1,
        }
    }
}

/// Who hears whom.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsSpec {
    pub graph: Graph,
    /// A neighbour whose beacon is missing this long is lost (real time), ms.
    pub lost_after_ms: u64,
}

impl Default for CommsSpec {
    fn default() -> Self {
        Self {
            graph: Graph::All,
            lost_after_ms: 500,
        }
    }
}

/// The communication graph.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Graph {
    /// Everyone hears everyone.
    All,
    /// Each vehicle hears the k nearest at the start (and is heard by them).
    KNearest(usize),
    /// Explicit undirected links between vehicle ids.
    Links(Vec<[u32; 2]>),
}

/// LOS gains and rules (SPEC §2-§3). Lengths in m.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LosSpec {
    pub k0: f64,
    pub k_l: f64,
    /// Length unit of eq. 3.13 (the listing's centimetre).
    pub l_u: f64,
    pub k_p: f64,
    pub k_s: f64,
    pub speed_law: SpeedLaw,
    /// Horizontal distance below which the lower priority yields (eq. 3.15).
    pub avoid_radius: f64,
    pub avoidance: bool,
    /// The leader has reached a goal within this distance.
    pub goal_tolerance: f64,
    /// Formation flown in the open.
    pub formation: String,
    /// Formation flown through a chokepoint; none: no formation change.
    pub chokepoint_formation: Option<String>,
    /// A LiDAR return this close to a known vehicle is that vehicle.
    pub ignore_radius: f64,
    /// Deceleration the agent counts on when it must stop relative to a
    /// vehicle it yields to, m/s² (beyond the thesis: `agent::avoidance`
    /// makes eq. 3.15-3.16 braking-aware with it). Unset: infinite
    /// (the thesis's instant point) for `dynamics = "kinematic"`,
    /// [`QUADROTOR_BRAKE_ACCEL`] for `"quadrotor"`. `inf` keeps the thesis
    /// laws on any dynamics.
    pub brake_accel: Option<f64>,
    /// Time from a state sample until the vehicle starts braking on the
    /// command computed from it, s: one control period plus the autopilot's
    /// response. Unset: 0 (kinematic) or [`QUADROTOR_RESPONSE_TIME`].
    pub response_time: Option<f64>,
}

/// Default `[los] brake_accel` on `dynamics = "quadrotor"`, m/s². Chosen for
/// the default (Hummingbird) vehicle: its autopilot's 35° tilt limit gives
/// at most g·tan 35° ≈ 6.9 m/s² horizontally, its velocity loop reaches
/// that only after a while; 3 m/s² leaves margin for both.
pub const QUADROTOR_BRAKE_ACCEL: f64 = 3.0;
/// Default `[los] response_time` on `dynamics = "quadrotor"`, s: one 0.05 s
/// control period plus the default velocity loop's time constant
/// (1 / 3.5 s⁻¹ ≈ 0.29 s), rounded up.
pub const QUADROTOR_RESPONSE_TIME: f64 = 0.35;

impl LosSpec {
    /// What the agent assumes about stopping on `dynamics`: `(brake_accel,
    /// response_time)`, or `None` for the thesis's instant vehicle (infinite
    /// deceleration, no lag), under which the avoidance laws are exactly
    /// eq. 3.15-3.16.
    pub fn braking(&self, dynamics: DynamicsKind) -> Option<(f64, f64)> {
        let (accel, lag) = match dynamics {
            DynamicsKind::Kinematic => (f64::INFINITY, 0.0),
            DynamicsKind::Quadrotor => (QUADROTOR_BRAKE_ACCEL, QUADROTOR_RESPONSE_TIME),
        };
        let accel = self.brake_accel.unwrap_or(accel);
        let lag = self.response_time.unwrap_or(lag);
        (accel.is_finite() || lag > 0.0).then_some((accel, lag))
    }
}

impl Default for LosSpec {
    fn default() -> Self {
        Self {
            k0: 0.05,
            k_l: 2.0,
            l_u: 0.01,
            k_p: 1.0,
            k_s: 0.01,
            speed_law: SpeedLaw::Signed,
            avoid_radius: 0.8,
            avoidance: true,
            goal_tolerance: 0.30,
            formation: "spread".into(),
            chokepoint_formation: None,
            ignore_radius: 1.0,
            brake_accel: None,
            response_time: None,
        }
    }
}

/// A named formation: one slot per follower attribute.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    pub name: String,
    pub slots: Vec<SlotSpec>,
}

/// Where the follower with `attribute` flies, seen from the leader (eq. 3.4).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotSpec {
    pub attribute: u32,
    /// D, m.
    pub distance: f64,
    /// ψ, degrees about the leader's local z.
    pub yaw_deg: f64,
    /// φ, degrees about the leader's local x.
    #[serde(default)]
    pub pitch_deg: f64,
}

/// One vehicle; its id is its index in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    pub position: [f64; 3],
    #[serde(default)]
    pub role: Role,
    /// Whether it carries the LiDAR (default: LOS all, containment leaders).
    pub lidar: Option<bool>,
    /// LOS: the attribute this vehicle flies with, fixed before take-off
    /// (1 = leader). Given for every vehicle or for none; without it the
    /// agents rank themselves by distance to the goal (listing A.2), which
    /// needs every agent to hear every other (`comms.graph = "all"`).
    pub attribute: Option<u32>,
    /// This vehicle's own rigid-body parameters (`dynamics = "quadrotor"`),
    /// merged key by key over the scenario's `[quadrotor]`, sub-tables such
    /// as `controller` too: `quadrotor = { mass = 0.6, controller = {
    /// max_tilt_deg = 30.0 } }`. Errors name `vehicles[i].quadrotor.<field>`.
    #[serde(default)]
    pub quadrotor: Option<toml::Table>,
}

/// A box obstacle: its centre, size and yaw.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Corner with the smallest coordinates, m (before yaw).
    pub min: [f64; 3],
    /// Corner with the largest coordinates, m (before yaw).
    pub max: [f64; 3],
    /// Rotation about the box's vertical axis through its centre, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

impl ObstacleSpec {
    pub fn center(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.min[i] + self.max[i]))
    }
    pub fn half_extents(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.max[i] - self.min[i]))
    }
}

/// What is wrong with a scenario file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}:{line}: `{field}`: {message}")]
    Invalid {
        file: String,
        line: usize,
        field: String,
        message: String,
    },
}

/// A validation finding before the file name and line are attached.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub field: String,
    /// Byte offset in the file of the element concerned, if known.
    pub at: Option<usize>,
    pub message: String,
}

/// Every follower attribute 2..=n has exactly one slot, and every slot is a
/// follower's with a positive, finite offset.
fn validate_slots(
    spec: &FormationSpec,
    i: usize,
    at: Option<usize>,
    n: u32,
) -> Result<(), Finding> {
    for attr in 2..=n {
        let count = spec.slots.iter().filter(|s| s.attribute == attr).count();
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

fn finding(field: impl Into<String>, at: Option<usize>, message: impl Into<String>) -> Finding {
    Finding {
        field: field.into(),
        at,
        message: message.into(),
    }
}

impl Scenario {
    /// Reads, parses and validates `path`.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            file: file.clone(),
            source,
        })?;
        Self::parse(&text, &file)
    }

    /// [`Scenario::load`] plus the checks of another crate (the world's:
    /// `world::validate`), whose findings get the file and line too.
    pub fn load_with(
        path: &Path,
        check: impl Fn(&Scenario) -> Result<(), Finding>,
    ) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            file: file.clone(),
            source,
        })?;
        Self::parse_with(&text, &file, check)
    }

    /// [`Scenario::parse`] plus `check`.
    pub fn parse_with(
        text: &str,
        file: &str,
        check: impl Fn(&Scenario) -> Result<(), Finding>,
    ) -> Result<Self, ScenarioError> {
        let scenario = Self::parse(text, file)?;
        check(&scenario).map_err(|f| locate(text, file, f))?;
        Ok(scenario)
    }

    /// The rigid-body parameter table of vehicle `i`: the scenario's
    /// `[quadrotor]` with the vehicle's own `quadrotor` merged over it (a key
    /// the vehicle gives wins; sub-tables merge key by key). `None`: neither
    /// gives any, the defaults apply.
    pub fn quadrotor_table(&self, i: usize) -> Option<toml::Table> {
        let common = self.quadrotor.as_ref().map(|t| t.get_ref().clone());
        let own = self.vehicles.get(i)?.get_ref().quadrotor.clone();
        match (common, own) {
            (None, None) => None,
            (Some(t), None) | (None, Some(t)) => Some(t),
            (Some(mut base), Some(over)) => {
                merge(&mut base, over);
                Some(base)
            }
        }
    }

    /// Parses and validates scenario `text`; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        if let Err(f) = scenario.validate() {
            return Err(locate(text, file, f));
        }
        Ok(scenario)
    }

    /// The whole-file checks serde cannot make.
    pub fn validate(&self) -> Result<(), Finding> {
        self.validate_rates()?;
        self.validate_vehicles()?;
        self.validate_goals()?;
        self.validate_obstacles()?;
        self.validate_formations()?;
        self.validate_graph()?;
        self.environment.validate()?;
        crate::containment_spec::validate_scenario(self)?;
        self.validate_faults()?;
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

    /// The faults the agent's own radio injects into its beacons.
    pub fn channel_faults(&self, agent: u32) -> Vec<crate::fault::FaultSpec> {
        self.faults
            .iter()
            .map(|f| *f.get_ref())
            .filter(|f| f.agent == agent && !f.is_process_fault())
            .collect()
    }

    fn validate_rates(&self) -> Result<(), Finding> {
        positive("dt", self.dt)?;
        positive("speed", self.speed)?;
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
        if !(1..=crate::msg::MAX_BEAMS as u32).contains(&self.lidar.beams) {
            return Err(finding(
                "lidar.beams",
                None,
                format!("must be 1..={}", crate::msg::MAX_BEAMS),
            ));
        }
        if self.lidar.scan_every == 0 {
            return Err(finding("lidar.scan_every", None, "must be at least 1"));
        }
        Ok(())
    }

    fn validate_vehicles(&self) -> Result<(), Finding> {
        let min_vehicles = match self.method {
            Method::Los => 1,
            Method::Containment => 4,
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
            let field = format!("vehicles[{i}].position");
            if !v.get_ref().position.iter().all(|x| x.is_finite()) {
                return Err(finding(
                    field,
                    Some(v.span().start),
                    "must be finite numbers",
                ));
            }
        }
        self.validate_fixed_attributes()?;
        let min_gap = 2.0 * self.collision_radius;
        for (i, a) in self.vehicles.iter().enumerate() {
            for (j, b) in self.vehicles.iter().enumerate().skip(i + 1) {
                let d = distance(&a.get_ref().position, &b.get_ref().position);
                if d < min_gap {
                    return Err(finding(
                        format!("vehicles[{j}].position"),
                        Some(b.span().start),
                        format!(
                            "is {d:.3} m from vehicles[{i}]: closer than two collision radii ({min_gap:.2} m)"
                        ),
                    ));
                }
            }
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
        if self.method != Method::Los {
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

    /// The fixed attribute of every vehicle by id, if the file gives them.
    pub fn fixed_attributes(&self) -> Option<Vec<u32>> {
        self.vehicles
            .iter()
            .map(|v| v.get_ref().attribute)
            .collect()
    }

    fn validate_goals(&self) -> Result<(), Finding> {
        let at = Some(self.goals.span().start);
        let goals = self.goals.get_ref();
        if goals.is_empty() {
            return Err(finding("goals", at, "the mission needs at least one goal"));
        }
        if goals.len() > crate::msg::MAX_GOALS {
            return Err(finding(
                "goals",
                at,
                format!("at most {} goals", crate::msg::MAX_GOALS),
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
        if self.method != Method::Los {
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

    /// Index of the formation named `name`.
    pub fn formation_index(&self, name: &str) -> Option<usize> {
        self.formations
            .iter()
            .position(|f| f.get_ref().name == name)
    }

    /// The goals, in order.
    pub fn goal_list(&self) -> &[[f64; 3]] {
        self.goals.get_ref()
    }

    /// Whether vehicle `id` carries the LiDAR.
    pub fn has_lidar(&self, id: u32) -> bool {
        let v = self.vehicles[id as usize].get_ref();
        v.lidar.unwrap_or(match self.method {
            Method::Los => true,
            Method::Containment => v.role == Role::Leader,
        })
    }

    /// The vehicles `id` hears, by the communication graph (static: computed
    /// from the initial positions, the same in every process).
    pub fn neighbours(&self, id: u32) -> Vec<u32> {
        let n = self.vehicles.len() as u32;
        match &self.comms.graph {
            Graph::All => (0..n).filter(|&j| j != id).collect(),
            Graph::Links(links) => {
                let mut out: Vec<u32> = links
                    .iter()
                    .filter_map(|&[a, b]| match () {
                        _ if a == id => Some(b),
                        _ if b == id => Some(a),
                        _ => None,
                    })
                    .collect();
                out.sort_unstable();
                out.dedup();
                out
            }
            Graph::KNearest(k) => {
                let mut out: Vec<u32> = (0..n)
                    .filter(|&j| j != id && self.nearest(j, *k).contains(&id))
                    .chain(self.nearest(id, *k))
                    .collect();
                out.sort_unstable();
                out.dedup();
                out
            }
        }
    }

    /// The `k` vehicles nearest to `id` at the start, ties by id.
    fn nearest(&self, id: u32, k: usize) -> Vec<u32> {
        let p = self.vehicles[id as usize].get_ref().position;
        let mut others: Vec<(f64, u32)> = (0..self.vehicles.len() as u32)
            .filter(|&j| j != id)
            .map(|j| {
                (
                    distance(&p, &self.vehicles[j as usize].get_ref().position),
                    j,
                )
            })
            .collect();
        others.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        others.into_iter().take(k).map(|(_, j)| j).collect()
    }
}

/// `f` as an error of `file` (whose text is `text`), with its line.
fn locate(text: &str, file: &str, f: Finding) -> ScenarioError {
    let line =
        f.at.map_or(1, |at| line_of(text, field_offset(text, at, &f.field)));
    ScenarioError::Invalid {
        file: file.into(),
        line,
        field: f.field,
        message: f.message,
    }
}

/// Merges `over` into `base`: its keys win, tables in both merge recursively.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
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

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Where the leaf key of `field` (e.g. `position` of `vehicles[2].position`)
/// is written, searching from the element's start `at`; else `at`.
fn field_offset(text: &str, at: usize, field: &str) -> usize {
    let leaf = field.rsplit('.').next().unwrap_or(field);
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    if leaf.is_empty() || !field.contains('.') {
        return at;
    }
    let window = &text[at.min(text.len())..(at + 2000).min(text.len())];
    window.find(leaf).map_or(at, |i| at + i)
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "t"
method = "los"
dt = 0.05
speed = 1.0
goals = [[5.0, 0.0, 2.0]]

[[formations]]
name = "spread"
slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]

[[vehicles]]
position = [0.0, 0.0, 2.0]

[[vehicles]]
position = [-1.0, 0.0, 2.0]
"#;

    fn err(text: &str) -> String {
        Scenario::parse(text, "s.toml").unwrap_err().to_string()
    }

    #[test]
    fn minimal_scenario_loads() {
        let s = Scenario::parse(MINIMAL, "s.toml").unwrap();
        assert_eq!(s.vehicles.len(), 2);
        assert_eq!(s.neighbours(0), vec![1]);
        assert!(s.has_lidar(1));
    }

    #[test]
    fn fixed_attributes_are_all_or_none_and_each_once() {
        let with = |a: &str, b: &str| {
            MINIMAL
                .replacen(
                    "position = [0.0, 0.0, 2.0]",
                    &format!("position = [0.0, 0.0, 2.0]\n{a}"),
                    1,
                )
                .replacen(
                    "position = [-1.0, 0.0, 2.0]",
                    &format!("position = [-1.0, 0.0, 2.0]\n{b}"),
                    1,
                )
        };
        let s = Scenario::parse(&with("attribute = 2", "attribute = 1"), "s.toml").unwrap();
        assert_eq!(s.fixed_attributes(), Some(vec![2, 1]));
        assert_eq!(
            Scenario::parse(MINIMAL, "s.toml")
                .unwrap()
                .fixed_attributes(),
            None
        );
        let e = err(&with("attribute = 1", ""));
        assert!(
            e.contains("vehicles[1].attribute")
                && e.contains("s.toml:16:")
                && e.contains("every vehicle or to none"),
            "{e}"
        );
        let e = err(&with("attribute = 1", "attribute = 1"));
        assert!(
            e.contains("vehicles[1].attribute") && e.contains("already vehicles[0]"),
            "{e}"
        );
        let e = err(&with("attribute = 1", "attribute = 3"));
        assert!(e.contains("3 is not one of 1..=2"), "{e}");
    }

    #[test]
    fn unknown_field_is_named_with_its_line() {
        let e = err(&MINIMAL.replace("speed = 1.0", "speed = 1.0\nsped = 2.0"));
        assert!(
            e.contains("s.toml") && e.contains("sped") && e.contains("line 6"),
            "{e}"
        );
    }

    #[test]
    fn wrong_type_is_named() {
        let e = err(&MINIMAL.replace("dt = 0.05", "dt = \"fast\""));
        assert!(e.contains("dt") && e.contains("line 4"), "{e}");
    }

    #[test]
    fn nan_position_names_vehicle_and_line() {
        let e = err(&MINIMAL.replace("[-1.0, 0.0, 2.0]", "[nan, 0.0, 2.0]"));
        assert!(
            e.contains("vehicles[1].position") && e.contains("s.toml:16"),
            "{e}"
        );
    }

    #[test]
    fn empty_goal_list_is_refused() {
        let e = err(&MINIMAL.replace("[[5.0, 0.0, 2.0]]", "[]"));
        assert!(
            e.contains("`goals`") && e.contains("at least one goal"),
            "{e}"
        );
    }

    #[test]
    fn two_vehicles_at_one_spot_are_refused() {
        let e = err(&MINIMAL.replace("[-1.0, 0.0, 2.0]", "[0.1, 0.0, 2.0]"));
        assert!(
            e.contains("vehicles[1].position") && e.contains("closer"),
            "{e}"
        );
    }

    #[test]
    fn missing_vehicles_are_named() {
        let text: String = MINIMAL.split("[[vehicles]]").next().unwrap().into();
        let e = err(&text);
        assert!(e.contains("vehicles"), "{e}");
    }

    #[test]
    fn formation_without_a_slot_for_a_follower_is_refused() {
        let text = format!("{MINIMAL}\n[[vehicles]]\nposition = [-2.0, 0.0, 2.0]\n");
        let e = err(&text);
        assert!(e.contains("attribute 3"), "{e}");
    }

    #[test]
    fn a_vehicles_quadrotor_table_is_merged_over_the_scenarios() {
        let text = MINIMAL.replace(
            "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]",
            "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]\n\
             quadrotor = { mass = 0.6, controller = { max_tilt_deg = 30.0 } }",
        ) + "\n[quadrotor]\nmass = 0.55\narm_length = 0.2\n\
             [quadrotor.controller]\nmax_tilt_deg = 40.0\nvelocity_p_gain_xy = 3.0\n";
        let s = Scenario::parse(&text, "s.toml").unwrap();
        let own = s.quadrotor_table(1).unwrap();
        assert_eq!(own["mass"].as_float(), Some(0.6));
        assert_eq!(own["arm_length"].as_float(), Some(0.2));
        let c = own["controller"].as_table().unwrap();
        assert_eq!(c["max_tilt_deg"].as_float(), Some(30.0));
        assert_eq!(c["velocity_p_gain_xy"].as_float(), Some(3.0));
        // Vehicle 0 has none of its own: the scenario's table.
        assert_eq!(
            s.quadrotor_table(0).as_ref(),
            s.quadrotor.as_ref().map(|t| t.get_ref())
        );
        // Neither: the defaults.
        let plain = Scenario::parse(MINIMAL, "s.toml").unwrap();
        assert!(plain.quadrotor_table(0).is_none());
    }

    #[test]
    fn a_check_from_elsewhere_gets_the_vehicles_line() {
        let text = MINIMAL.replace(
            "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]",
            "[[vehicles]]\nposition = [-1.0, 0.0, 2.0]\nquadrotor = { mass = -0.6 }",
        );
        let e = Scenario::parse_with(&text, "s.toml", |s| {
            let at = s.vehicles[1].span().start;
            Err(finding(
                "vehicles[1].quadrotor.mass",
                Some(at),
                "must be positive",
            ))
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("s.toml:17: `vehicles[1].quadrotor.mass`: must be positive"),
            "{e}"
        );
    }

    #[test]
    fn braking_defaults_follow_the_dynamics_and_are_checked() {
        let s = Scenario::parse(MINIMAL, "s.toml").unwrap();
        assert_eq!(s.los.braking(DynamicsKind::Kinematic), None);
        assert_eq!(
            s.los.braking(DynamicsKind::Quadrotor),
            Some((QUADROTOR_BRAKE_ACCEL, QUADROTOR_RESPONSE_TIME))
        );
        let set = format!("{MINIMAL}\n[los]\nbrake_accel = 5.0\n");
        let s = Scenario::parse(&set, "s.toml").unwrap();
        assert_eq!(s.los.braking(DynamicsKind::Kinematic), Some((5.0, 0.0)));
        let off = format!("{MINIMAL}\n[los]\nbrake_accel = inf\nresponse_time = 0.0\n");
        let s = Scenario::parse(&off, "s.toml").unwrap();
        assert_eq!(s.los.braking(DynamicsKind::Quadrotor), None);
        let e = err(&format!("{MINIMAL}\n[los]\nbrake_accel = 0.0\n"));
        assert!(e.contains("los.brake_accel"), "{e}");
        let e = err(&format!("{MINIMAL}\n[los]\nresponse_time = -1.0\n"));
        assert!(e.contains("los.response_time"), "{e}");
    }

    #[test]
    fn k_nearest_graph_is_symmetric() {
        let mut text = MINIMAL.to_string();
        for x in 2..6 {
            text.push_str(&format!(
                "\n[[vehicles]]\nposition = [{}.0, 3.0, 2.0]\n",
                -x
            ));
        }
        let slots: Vec<String> = (2..=6)
            .map(|a| format!("{{ attribute = {a}, distance = {a}.0, yaw_deg = 180.0 }}"))
            .collect();
        text = text.replace(
            "slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]",
            &format!("slots = [{}]", slots.join(", ")),
        );
        text.push_str("\n[comms]\ngraph = { k-nearest = 2 }\n");
        let s = Scenario::parse(&text, "s.toml").unwrap();
        for i in 0..6 {
            for j in s.neighbours(i) {
                assert!(s.neighbours(j).contains(&i), "{i} hears {j} but not back");
            }
        }
    }
}
