//! Scenario files: the arena, objects, robots, physics and timing of an episode.
//!
//! A scenario is a TOML file (see `scenarios/default.toml`, the commented example).
//! Loading has two steps: [`ScenarioSpec::from_toml`] parses and checks the file, naming
//! the offending key on any error; [`ScenarioSpec::build`] resolves it for one seed into a
//! [`Scenario`] with concrete object and robot positions. The same spec and seed always
//! give the same scenario.

use std::fmt;
use std::path::Path;

use protocol::Capability;
use serde::{Deserialize, Serialize};

use check::toml_error;
use layout::{clustered_layout, default_starts};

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
}

mod check;
mod layout;

pub use layout::default_team;

#[cfg(test)]
mod tests;
