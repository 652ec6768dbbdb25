//! Checking a scenario spec: every key within its range, and the error that names it.

use protocol::limits::{MAX_OBJECTS, MAX_ROBOTS};
use protocol::Capability;

use std::fmt;

use super::spec::ScenarioSpec;

/// A problem in a scenario file: the key and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    pub key: String,
    pub problem: String,
}

impl ScenarioError {
    pub(super) fn new(key: impl Into<String>, problem: impl Into<String>) -> Self {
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

impl ScenarioSpec {
    pub(super) fn check(&self) -> Result<(), ScenarioError> {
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
pub(super) fn toml_error(error: toml::de::Error) -> ScenarioError {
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
