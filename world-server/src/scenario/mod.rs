//! Scenario files: the arena, objects, robots, physics and timing of an episode.
//!
//! A scenario is a TOML file (see `scenarios/default.toml`, the commented example).
//! Loading has two steps: [`ScenarioSpec::from_toml`] parses and checks the file, naming
//! the offending key on any error; [`ScenarioSpec::build`] resolves it for one seed into a
//! [`Scenario`] with concrete object and robot positions. The same spec and seed always
//! give the same scenario.

use std::io::Read;
use std::path::Path;

use protocol::Capability;
use serde::{Deserialize, Serialize};

use check::toml_error;
use layout::{clustered_layout, default_starts};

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

/// The largest scenario file read, bytes: far above any real one (default.toml is 4 KiB).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

impl ScenarioSpec {
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let cannot = |e: std::io::Error| {
            ScenarioError::new("(file)", format!("cannot read {}: {e}", path.display()))
        };
        // Read at most one byte past the limit: a device such as /dev/zero never ends.
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|file| file.take(MAX_SCENARIO_BYTES + 1).read_to_end(&mut bytes))
            .map_err(cannot)?;
        if bytes.len() as u64 > MAX_SCENARIO_BYTES {
            return Err(ScenarioError::new(
                "(file)",
                format!(
                    "{} is larger than {MAX_SCENARIO_BYTES} bytes, the most a scenario may be",
                    path.display()
                ),
            ));
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            ScenarioError::new(
                "(file)",
                format!(
                    "{} is not UTF-8 text (at byte {})",
                    path.display(),
                    e.utf8_error().valid_up_to()
                ),
            )
        })?;
        Self::from_toml(&text)
    }

    /// Parses and checks a scenario file's text. Any string gets a spec or an error
    /// naming the full key path (with its line and column where the file writes it),
    /// never a panic; and every spec it accepts builds for every seed.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let spec: Self = serde_path_to_error::deserialize(toml::Deserializer::new(text))
            .map_err(|e| toml_error(text, e).located_in(text))?;
        spec.check().map_err(|e| e.located_in(text))?;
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
pub mod fields;
mod layout;
mod source;
mod spec;

pub use check::{ScenarioError, LOCKSTEP_TIMEOUT_S, STARTUP_TIMEOUT_S, TIME_LIMIT_S};
pub use layout::default_team;
pub use source::LineColumn;
pub use spec::{
    ArenaSpec, DepositSpec, ObjectsSpec, PhysicsSpec, RobotSpec, ScenarioSpec, TimingSpec,
};

#[cfg(test)]
mod fuzz;
#[cfg(test)]
mod tests;
