//! Scenario files: the arena, objects, robots, physics and timing of an episode.
//!
//! A scenario is a TOML file (see `scenarios/default.toml`, the commented example).
//! Loading has two steps: [`ScenarioSpec::from_toml`] parses and checks the file, naming
//! the offending key on any error; [`ScenarioSpec::build`] resolves it for one seed into a
//! [`Scenario`] with concrete object and robot positions. The same spec and seed always
//! give the same scenario.

use std::fmt;
use std::path::Path;

use protocol::limits::{MAX_OBJECTS, MAX_ROBOTS};
use protocol::Capability;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A problem in a scenario file: the key and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    pub key: String,
    pub problem: String,
}

impl ScenarioError {
    fn new(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            problem: problem.into(),
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "scenario key `{}`: {}", self.key, self.problem)
    }
}

impl std::error::Error for ScenarioError {}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    pub width: f32,
    pub height: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepositSpec {
    pub center: [f32; 2],
    pub radius: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectsSpec {
    /// Random layout: how many objects.
    pub count: Option<usize>,
    /// Random layout: its seed. Without it, the episode seed is used.
    pub seed: Option<u64>,
    /// Random layout: how many natural clusters (default: count / cluster_size, at
    /// least 1).
    pub clusters: Option<usize>,
    /// Random layout without `clusters`: objects per cluster centre on average (default
    /// 4), so that the number of clusters follows the object count.
    pub cluster_size: Option<f64>,
    /// Random layout: deal the clustered objects to the centres in turn, so that every
    /// cluster gets the same number (±1), instead of drawing a centre for each (default
    /// false).
    #[serde(default)]
    pub even_clusters: bool,
    /// Random layout: the standard deviation of a cluster's objects around its centre,
    /// per axis, m (default 0.8 × physics.reach, so most of a cluster is one pick).
    pub cluster_spread: Option<f32>,
    /// Random layout: the share of objects placed around the cluster centres (default
    /// 0.7); the rest lie uniformly at random. 0 scatters every object.
    pub clustered_fraction: Option<f64>,
    /// Explicit layout, instead of `count`.
    pub positions: Option<Vec<[f32; 2]>>,
    /// Object disc radius, m.
    #[serde(default = "default_object_radius")]
    pub radius: f32,
}

fn default_object_radius() -> f32 {
    0.05
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// "P2", "S/P1", "P1" or "S".
    pub capability: String,
    /// Start position; by default robots start packed inside the deposit zone.
    pub start: Option<[f32; 2]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Control period: one lockstep tick, s.
    pub tick_s: f32,
    /// Physics steps per tick.
    pub substeps: u32,
    pub robot_radius: f32,
    pub robot_mass: f32,
    /// Speed limit of the velocity servo, m/s.
    pub max_speed: f32,
    /// Acceleration limit of the velocity servo, m/s² (force = mass × this, at most).
    pub max_accel: f32,
    /// Turn-rate limit, rad/s.
    pub max_turn_rate: f32,
    /// Centre-to-centre distance within which an object can be picked, m.
    pub reach: f32,
    pub object_mass: f32,
    /// Floor friction of objects, as linear damping, 1/s.
    pub object_damping: f32,
    /// The sweeper's plow: width across the heading and depth along it, m.
    pub plow_width: f32,
    pub plow_depth: f32,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        Self {
            tick_s: 0.05,
            substeps: 2,
            robot_radius: 0.15,
            robot_mass: 5.0,
            max_speed: 0.5,
            max_accel: 1.0,
            max_turn_rate: 4.0,
            reach: 0.35,
            object_mass: 0.1,
            object_damping: 4.0,
            plow_width: 0.5,
            plow_depth: 0.06,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSpec {
    /// How long a pick keeps a robot still, s.
    pub pick_time_s: f32,
    pub drop_time_s: f32,
    /// How long a role switch (S ↔ P1) takes, s.
    pub switch_time_s: f32,
    /// Simulated time after which the episode fails, s.
    pub time_limit_s: f32,
    /// Lockstep: wall time a live robot may take to answer a tick before it is declared dead, s.
    pub lockstep_timeout_s: f32,
    /// Wall time every robot has to send its first command, s.
    pub startup_timeout_s: f32,
}

impl Default for TimingSpec {
    fn default() -> Self {
        Self {
            pick_time_s: 1.0,
            drop_time_s: 0.5,
            switch_time_s: 2.0,
            time_limit_s: 600.0,
            lockstep_timeout_s: 3.0,
            startup_timeout_s: 20.0,
        }
    }
}

/// A parsed and checked scenario file, before its layout is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    #[serde(default = "default_name")]
    pub name: String,
    /// The episode seed used when the command line gives none.
    #[serde(default)]
    pub seed: u64,
    pub arena: ArenaSpec,
    pub deposit: DepositSpec,
    pub objects: ObjectsSpec,
    pub robots: Vec<RobotSpec>,
    #[serde(default)]
    pub physics: PhysicsSpec,
    #[serde(default)]
    pub timing: TimingSpec,
}

fn default_name() -> String {
    "unnamed".into()
}

/// One robot of a resolved scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSetup {
    pub capability: Capability,
    pub start: [f32; 2],
}

/// A scenario resolved for one seed: everything an episode needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    pub name: String,
    pub seed: u64,
    pub arena: [f32; 2],
    pub deposit_center: [f32; 2],
    pub deposit_radius: f32,
    pub object_radius: f32,
    pub objects: Vec<[f32; 2]>,
    pub robots: Vec<RobotSetup>,
    pub physics: PhysicsSpec,
    pub timing: TimingSpec,
}

impl ScenarioSpec {
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::new("(file)", format!("cannot read {}: {e}", path.display()))
        })?;
        Self::from_toml(&text)
    }

    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let spec: Self = toml::from_str(text).map_err(toml_error)?;
        spec.check()?;
        Ok(spec)
    }

    /// Replaces the robots with the default mix for `n` robots: about two thirds P2,
    /// the rest S/P1, all starting in the deposit zone.
    pub fn with_default_team(mut self, n: usize) -> Result<Self, ScenarioError> {
        self.robots = default_team(n);
        self.check()?;
        Ok(self)
    }

    /// Draws the layout for `seed` and resolves every default.
    pub fn build(&self, seed: u64) -> Scenario {
        let objects = match (&self.objects.positions, self.objects.count) {
            (Some(positions), _) => positions.clone(),
            (None, Some(count)) => {
                let layout_seed = self.objects.seed.unwrap_or(seed);
                clustered_layout(self, count, layout_seed)
            }
            (None, None) => Vec::new(), // rejected by check()
        };
        let starts = default_starts(self);
        let robots = self
            .robots
            .iter()
            .zip(starts)
            .map(|(robot, packed)| RobotSetup {
                capability: Capability::from_label(&robot.capability)
                    .expect("checked by ScenarioSpec::check"),
                start: robot.start.unwrap_or(packed),
            })
            .collect();
        Scenario {
            name: self.name.clone(),
            seed,
            arena: [self.arena.width, self.arena.height],
            deposit_center: self.deposit.center,
            deposit_radius: self.deposit.radius,
            object_radius: self.objects.radius,
            objects,
            robots,
            physics: self.physics.clone(),
            timing: self.timing.clone(),
        }
    }

    fn check(&self) -> Result<(), ScenarioError> {
        positive("arena.width", self.arena.width)?;
        positive("arena.height", self.arena.height)?;
        positive("deposit.radius", self.deposit.radius)?;
        self.inside("deposit.center", self.deposit.center)?;
        self.check_objects()?;
        self.check_robots()?;
        self.check_physics()?;
        self.check_timing()
    }

    fn inside(&self, key: &str, [x, y]: [f32; 2]) -> Result<(), ScenarioError> {
        let inside = x.is_finite()
            && y.is_finite()
            && (0.0..=self.arena.width).contains(&x)
            && (0.0..=self.arena.height).contains(&y);
        if inside {
            Ok(())
        } else {
            Err(ScenarioError::new(
                key,
                format!(
                    "[{x}, {y}] is outside the {} × {} arena",
                    self.arena.width, self.arena.height
                ),
            ))
        }
    }

    fn check_objects(&self) -> Result<(), ScenarioError> {
        let objects = &self.objects;
        positive("objects.radius", objects.radius)?;
        match (&objects.positions, objects.count) {
            (Some(_), Some(_)) => Err(ScenarioError::new(
                "objects",
                "give either `count` (random layout) or `positions`, not both",
            )),
            (None, None) => Err(ScenarioError::new(
                "objects",
                "give `count` (random layout) or `positions`",
            )),
            (None, Some(count)) => {
                if count == 0 || count > MAX_OBJECTS {
                    return Err(ScenarioError::new(
                        "objects.count",
                        format!("{count} is not within 1..={MAX_OBJECTS}"),
                    ));
                }
                if objects.clusters == Some(0) {
                    return Err(ScenarioError::new("objects.clusters", "must be at least 1"));
                }
                if let Some(size) = objects
                    .cluster_size
                    .filter(|s| !(s.is_finite() && *s >= 1.0))
                {
                    return Err(ScenarioError::new(
                        "objects.cluster_size",
                        format!("{size} is not a finite number of at least 1"),
                    ));
                }
                if let Some(spread) = objects
                    .cluster_spread
                    .filter(|s| !(s.is_finite() && *s > 0.0))
                {
                    return Err(ScenarioError::new(
                        "objects.cluster_spread",
                        format!("{spread} is not a positive finite length"),
                    ));
                }
                match objects.clustered_fraction {
                    Some(f) if !(0.0..=1.0).contains(&f) => Err(ScenarioError::new(
                        "objects.clustered_fraction",
                        format!("{f} is not a share within 0..=1"),
                    )),
                    _ => Ok(()),
                }
            }
            (Some(positions), None) => {
                if positions.is_empty() || positions.len() > MAX_OBJECTS {
                    return Err(ScenarioError::new(
                        "objects.positions",
                        format!(
                            "{} objects is not within 1..={MAX_OBJECTS}",
                            positions.len()
                        ),
                    ));
                }
                for (i, &p) in positions.iter().enumerate() {
                    self.inside(&format!("objects.positions[{i}]"), p)?;
                }
                Ok(())
            }
        }
    }

    fn check_robots(&self) -> Result<(), ScenarioError> {
        if self.robots.is_empty() || self.robots.len() > MAX_ROBOTS {
            return Err(ScenarioError::new(
                "robots",
                format!(
                    "{} robots is not within 1..={MAX_ROBOTS}",
                    self.robots.len()
                ),
            ));
        }
        for (i, robot) in self.robots.iter().enumerate() {
            if Capability::from_label(&robot.capability).is_none() {
                return Err(ScenarioError::new(
                    format!("robots[{i}].capability"),
                    format!(
                        "`{}` is not one of \"P2\", \"S/P1\", \"P1\", \"S\"",
                        robot.capability
                    ),
                ));
            }
            if let Some(start) = robot.start {
                self.inside(&format!("robots[{i}].start"), start)?;
            }
        }
        Ok(())
    }

    fn check_physics(&self) -> Result<(), ScenarioError> {
        let p = &self.physics;
        for (key, value) in [
            ("physics.tick_s", p.tick_s),
            ("physics.robot_radius", p.robot_radius),
            ("physics.robot_mass", p.robot_mass),
            ("physics.max_speed", p.max_speed),
            ("physics.max_accel", p.max_accel),
            ("physics.max_turn_rate", p.max_turn_rate),
            ("physics.reach", p.reach),
            ("physics.object_mass", p.object_mass),
            ("physics.plow_width", p.plow_width),
            ("physics.plow_depth", p.plow_depth),
        ] {
            positive(key, value)?;
        }
        non_negative("physics.object_damping", p.object_damping)?;
        if p.substeps == 0 || p.substeps > 64 {
            return Err(ScenarioError::new(
                "physics.substeps",
                format!("{} is not within 1..=64", p.substeps),
            ));
        }
        if p.reach <= p.robot_radius + self.objects.radius {
            return Err(ScenarioError::new(
                "physics.reach",
                format!(
                    "{} must exceed robot_radius + objects.radius ({}), or nothing can be picked",
                    p.reach,
                    p.robot_radius + self.objects.radius
                ),
            ));
        }
        Ok(())
    }

    fn check_timing(&self) -> Result<(), ScenarioError> {
        let t = &self.timing;
        non_negative("timing.pick_time_s", t.pick_time_s)?;
        non_negative("timing.drop_time_s", t.drop_time_s)?;
        non_negative("timing.switch_time_s", t.switch_time_s)?;
        positive("timing.time_limit_s", t.time_limit_s)?;
        positive("timing.lockstep_timeout_s", t.lockstep_timeout_s)?;
        positive("timing.startup_timeout_s", t.startup_timeout_s)
    }
}

fn positive(key: &str, value: f32) -> Result<(), ScenarioError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("must be a positive number (got {value})"),
        ))
    }
}

fn non_negative(key: &str, value: f32) -> Result<(), ScenarioError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("must be zero or a positive number (got {value})"),
        ))
    }
}

/// Turns a TOML parse error into one naming the key where the parser can.
fn toml_error(error: toml::de::Error) -> ScenarioError {
    let message = error.message().trim().to_owned();
    let key = message
        .split('`')
        .nth(1)
        .filter(|_| message.starts_with("unknown field") || message.starts_with("missing field"))
        .map(str::to_owned);
    let location = error
        .span()
        .map(|span| format!(" (at byte {})", span.start))
        .unwrap_or_default();
    ScenarioError::new(
        key.unwrap_or_else(|| "(syntax)".into()),
        format!("{message}{location}"),
    )
}

/// The default mix for `n` robots: about two thirds P2, the rest S/P1.
pub fn default_team(n: usize) -> Vec<RobotSpec> {
    let pickers = (2 * n).div_ceil(3);
    (0..n)
        .map(|i| RobotSpec {
            capability: if i < pickers { "P2" } else { "S/P1" }.into(),
            start: None,
        })
        .collect()
}

/// Robots packed in rings inside the deposit zone (spilling outside it for large teams).
fn default_starts(spec: &ScenarioSpec) -> Vec<[f32; 2]> {
    let spacing = spec.physics.robot_radius * 2.6;
    let [cx, cy] = spec.deposit.center;
    let mut starts = vec![[cx, cy]];
    let mut ring = 1;
    while starts.len() < spec.robots.len() {
        let radius = ring as f32 * spacing;
        let slots = ((std::f32::consts::TAU * radius) / spacing).floor() as usize;
        for k in 0..slots {
            let angle = k as f32 / slots as f32 * std::f32::consts::TAU;
            starts.push([cx + radius * angle.cos(), cy + radius * angle.sin()]);
        }
        ring += 1;
    }
    starts.truncate(spec.robots.len());
    starts
}

/// A random layout with natural clusters: most objects scatter around a few centres,
/// the rest lie alone. Objects keep clear of walls, of the deposit zone and of each other.
fn clustered_layout(spec: &ScenarioSpec, count: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let margin = spec.physics.robot_radius * 2.0 + spec.objects.radius;
    let keep_out = spec.deposit.radius + spec.physics.robot_radius * 3.0;
    let min_gap = spec.objects.radius * 3.0;
    let (w, h) = (spec.arena.width, spec.arena.height);
    let acceptable = |p: [f32; 2], placed: &[[f32; 2]]| {
        (margin..=w - margin).contains(&p[0])
            && (margin..=h - margin).contains(&p[1])
            && distance(p, spec.deposit.center) > keep_out
            && placed.iter().all(|&q| distance(p, q) >= min_gap)
    };
    let uniform = |rng: &mut ChaCha8Rng| [rng.gen_range(0.0..w), rng.gen_range(0.0..h)];

    let per_cluster = spec.objects.cluster_size.unwrap_or(4.0);
    let clusters = spec
        .objects
        .clusters
        .unwrap_or(((count as f64 / per_cluster) as usize).max(1));
    let mut centres = Vec::with_capacity(clusters);
    for _ in 0..10_000 {
        if centres.len() == clusters {
            break;
        }
        let c = uniform(&mut rng);
        if acceptable(c, &[]) {
            centres.push(c);
        }
    }
    let spread = spec
        .objects
        .cluster_spread
        .unwrap_or(spec.physics.reach * 0.8);
    let share = spec.objects.clustered_fraction.unwrap_or(0.7);
    let mut placed: Vec<[f32; 2]> = Vec::with_capacity(count);
    let mut attempts = 0;
    let mut dealt = 0;
    while placed.len() < count {
        attempts += 1;
        let clustered = !centres.is_empty() && rng.gen_bool(share) && attempts < 200_000;
        let candidate = if clustered {
            let centre = if spec.objects.even_clusters {
                dealt % centres.len()
            } else {
                rng.gen_range(0..centres.len())
            };
            let [cx, cy] = centres[centre];
            let [dx, dy] = gaussian_pair(&mut rng);
            [cx + dx * spread, cy + dy * spread]
        } else {
            uniform(&mut rng)
        };
        if acceptable(candidate, &placed) || attempts > 400_000 {
            dealt += usize::from(clustered);
            placed.push(candidate);
        }
    }
    placed
}

/// Two independent standard normal numbers (Box–Muller), from the seeded RNG.
fn gaussian_pair(rng: &mut ChaCha8Rng) -> [f32; 2] {
    let u1: f32 = rng.gen_range(f32::EPSILON..1.0);
    let u2: f32 = rng.gen_range(0.0..1.0);
    let r = (-2.0 * u1.ln()).sqrt();
    let theta = std::f32::consts::TAU * u2;
    [r * theta.cos(), r * theta.sin()]
}

pub fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
        [arena]
        width = 10.0
        height = 10.0
        [deposit]
        center = [5.0, 5.0]
        radius = 1.0
        [objects]
        count = 18
        [[robots]]
        capability = "P2"
        [[robots]]
        capability = "S/P1"
        start = [1.0, 1.0]
    "#;

    #[test]
    fn the_shipped_scenarios_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let mut seen = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                ScenarioSpec::from_file(&path)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                seen += 1;
            }
        }
        assert!(seen >= 1);
    }

    #[test]
    fn a_layout_is_deterministic_for_a_seed_and_respects_its_bounds() {
        let spec = ScenarioSpec::from_toml(MINIMAL).unwrap();
        let a = spec.build(11);
        assert_eq!(a, spec.build(11));
        assert_ne!(a.objects, spec.build(12).objects);
        assert_eq!(a.objects.len(), 18);
        for &p in &a.objects {
            assert!(distance(p, a.deposit_center) > a.deposit_radius);
            assert!((0.0..=10.0).contains(&p[0]) && (0.0..=10.0).contains(&p[1]));
        }
        assert_eq!(a.robots[1].start, [1.0, 1.0]);
        assert!(distance(a.robots[0].start, a.deposit_center) < a.deposit_radius);
    }

    #[test]
    fn the_default_team_is_two_thirds_p2() {
        let labels: Vec<String> = default_team(3).into_iter().map(|r| r.capability).collect();
        assert_eq!(labels, ["P2", "P2", "S/P1"]);
        let eight = default_team(8);
        assert_eq!(eight.iter().filter(|r| r.capability == "P2").count(), 6);
    }

    #[test]
    fn default_starts_do_not_overlap() {
        let spec = ScenarioSpec::from_toml(MINIMAL)
            .unwrap()
            .with_default_team(16)
            .unwrap();
        let starts: Vec<_> = spec.build(1).robots.iter().map(|r| r.start).collect();
        for (i, &a) in starts.iter().enumerate() {
            for &b in &starts[i + 1..] {
                assert!(distance(a, b) >= 2.0 * spec.physics.robot_radius);
            }
        }
    }

    fn error_of(text: &str) -> ScenarioError {
        ScenarioSpec::from_toml(text).unwrap_err()
    }

    #[test]
    fn cluster_size_and_spread_shape_the_layout() {
        let with = |extra: &str| {
            ScenarioSpec::from_toml(&MINIMAL.replace("count = 18", &format!("count = 18\n{extra}")))
                .expect("valid")
                .build(3)
                .objects
        };
        assert_eq!(
            with(""),
            with("cluster_size = 4.0"),
            "4 per cluster is the default"
        );
        let nearest = |objects: &[[f32; 2]]| {
            let mut gaps: Vec<f32> = objects
                .iter()
                .enumerate()
                .map(|(i, &p)| {
                    objects
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j != i)
                        .map(|(_, &q)| distance(p, q))
                        .fold(f32::INFINITY, f32::min)
                })
                .collect();
            gaps.sort_by(f32::total_cmp);
            gaps[gaps.len() / 2]
        };
        let tight = with("clustered_fraction = 1.0\ncluster_spread = 0.1");
        let loose = with("clustered_fraction = 1.0\ncluster_spread = 0.8");
        assert!(nearest(&tight) < nearest(&loose));
    }

    #[test]
    fn even_clusters_deal_the_same_number_of_objects_to_every_centre() {
        let spec = ScenarioSpec::from_toml(&MINIMAL.replace(
            "count = 18",
            "count = 12\nclustered_fraction = 1.0\ncluster_size = 2.0\ncluster_spread = 0.1\neven_clusters = true",
        ))
        .expect("valid");
        let objects = spec.build(5).objects;
        // Tight pairs, apart from each other: every object has exactly one other near it.
        for (i, &p) in objects.iter().enumerate() {
            let near = objects
                .iter()
                .enumerate()
                .filter(|&(j, &q)| j != i && distance(p, q) < 0.6)
                .count();
            assert_eq!(near, 1, "object {i} at {p:?}");
        }
    }

    #[test]
    fn errors_name_the_key() {
        let unknown = error_of(&MINIMAL.replace("radius = 1.0", "radius = 1.0\ncolour = 3"));
        assert_eq!(unknown.key, "colour");
        let capability = error_of(&MINIMAL.replace("\"S/P1\"", "\"X9\""));
        assert_eq!(capability.key, "robots[1].capability");
        let outside = error_of(&MINIMAL.replace("[1.0, 1.0]", "[11.0, 1.0]"));
        assert_eq!(outside.key, "robots[1].start");
        let negative = error_of(&MINIMAL.replace("width = 10.0", "width = -1.0"));
        assert_eq!(negative.key, "arena.width");
        let zero = error_of(&MINIMAL.replace("count = 18", "count = 0"));
        assert_eq!(zero.key, "objects.count");
        let size = error_of(&MINIMAL.replace("count = 18", "count = 18\ncluster_size = 0.5"));
        assert_eq!(size.key, "objects.cluster_size");
        let spread = error_of(&MINIMAL.replace("count = 18", "count = 18\ncluster_spread = -1.0"));
        assert_eq!(spread.key, "objects.cluster_spread");
        let both = error_of(&MINIMAL.replace("count = 18", "count = 1\npositions = [[1.0, 1.0]]"));
        assert_eq!(both.key, "objects");
        let missing = error_of(&MINIMAL.replace("[deposit]", "[depot]"));
        assert!(
            missing.key == "depot" || missing.key == "deposit",
            "{missing}"
        );
        let syntax = error_of("[arena\nwidth = ");
        assert_eq!(syntax.key, "(syntax)");
        let mut physics = MINIMAL.to_owned();
        physics.push_str("[physics]\nreach = 0.1\n");
        assert_eq!(error_of(&physics).key, "physics.reach");
    }
}
