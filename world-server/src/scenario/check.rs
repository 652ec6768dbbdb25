//! Checking a scenario spec: every key within its range, and the error that names it.
//!
//! Every key has a closed range, lower and upper bound (`protocol::bounds::within`), and
//! `scenarios/default.toml` documents each one next to its key. The ranges are wide
//! enough for any physically sensible field and narrow enough that no accepted file can
//! make [`ScenarioSpec::build`](super::ScenarioSpec::build) allocate without bound, loop
//! forever or panic.

use std::fmt;
use std::ops::RangeInclusive;

use protocol::bounds::{within, OutOfRange};
use protocol::limits::{MAX_OBJECTS, MAX_ROBOTS};
use protocol::Capability;

use super::layout::default_starts;
use super::source::{key_at, line_column, locate, LineColumn};
use super::spec::ScenarioSpec;

/// Longest scenario name, in bytes.
const NAME_BYTES: usize = 128;
/// Arena sides, m.
const ARENA: RangeInclusive<f32> = 0.5..=1000.0;
/// Deposit zone radius, m.
const DEPOSIT_RADIUS: RangeInclusive<f32> = 0.05..=100.0;
/// Object disc radius, m.
const OBJECT_RADIUS: RangeInclusive<f32> = 0.01..=1.0;
/// Cluster centres, and objects per centre: at most one per object.
const CLUSTERS: RangeInclusive<usize> = 1..=MAX_OBJECTS;
const CLUSTER_SIZE: RangeInclusive<f64> = 1.0..=MAX_OBJECTS as f64;
/// Standard deviation around a cluster centre, m.
const CLUSTER_SPREAD: RangeInclusive<f32> = 0.01..=100.0;
const SHARE: RangeInclusive<f64> = 0.0..=1.0;
/// Control period, s, and physics steps per tick.
const TICK_S: RangeInclusive<f32> = 0.001..=1.0;
const SUBSTEPS: RangeInclusive<u32> = 1..=64;
const ROBOT_RADIUS: RangeInclusive<f32> = 0.02..=2.0;
/// kg.
const ROBOT_MASS: RangeInclusive<f32> = 0.01..=1000.0;
const OBJECT_MASS: RangeInclusive<f32> = 0.001..=1000.0;
/// m/s, m/s², rad/s.
const MAX_SPEED: RangeInclusive<f32> = 0.01..=10.0;
const MAX_ACCEL: RangeInclusive<f32> = 0.01..=100.0;
const MAX_TURN_RATE: RangeInclusive<f32> = 0.01..=100.0;
/// m.
const REACH: RangeInclusive<f32> = 0.01..=10.0;
/// Linear damping, 1/s.
const OBJECT_DAMPING: RangeInclusive<f32> = 0.0..=100.0;
/// m.
const PLOW_WIDTH: RangeInclusive<f32> = 0.01..=10.0;
const PLOW_DEPTH: RangeInclusive<f32> = 0.005..=2.0;
/// How long a pick, a drop or a role switch holds a robot, s.
const HOLD_S: RangeInclusive<f32> = 0.0..=3600.0;
/// Simulated time limit, s (a day).
pub const TIME_LIMIT_S: RangeInclusive<f32> = 1.0..=86_400.0;
/// Wall-clock timeouts, s (public, for the flags that override them).
pub const LOCKSTEP_TIMEOUT_S: RangeInclusive<f32> = 0.01..=3600.0;
pub const STARTUP_TIMEOUT_S: RangeInclusive<f32> = 0.1..=3600.0;

/// A problem in a scenario file: the key, where it is written (when it is), and what is
/// wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    /// The full key path, `arena.height` or `robots[2].capability`; `(syntax)` for a file
    /// that is not TOML, `(file)` for one that cannot be read.
    pub key: String,
    /// The line and column of the key's value (or of the key), if the file has it.
    pub location: Option<LineColumn>,
    pub problem: String,
}

impl ScenarioError {
    pub(super) fn new(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            location: None,
            problem: problem.into(),
        }
    }

    /// The error with the line and column of its key in `text`, if the file writes it.
    pub(super) fn located_in(mut self, text: &str) -> Self {
        if self.location.is_none() {
            self.location = locate(text, &self.key);
        }
        self
    }
}

impl From<OutOfRange> for ScenarioError {
    fn from(error: OutOfRange) -> Self {
        Self::new(
            error.field,
            format!(
                "{} is outside the allowed range {}",
                error.value, error.allowed
            ),
        )
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "scenario key `{}`", self.key)?;
        if let Some(location) = self.location {
            write!(f, " ({location})")?;
        }
        write!(f, ": {}", self.problem)
    }
}

impl std::error::Error for ScenarioError {}

impl ScenarioSpec {
    /// Checks every key, as loading a file does; for specs changed after loading (the
    /// experiments change the team and the object count).
    pub fn check(&self) -> Result<(), ScenarioError> {
        if self.name.len() > NAME_BYTES {
            return Err(ScenarioError::from(OutOfRange {
                field: "name".into(),
                value: format!("a name of {} bytes", self.name.len()),
                allowed: format!("[0, {NAME_BYTES}] bytes"),
            }));
        }
        if self.name.chars().any(char::is_control) {
            // It is printed in one-line messages, logs and the summary.
            return Err(ScenarioError::new(
                "name",
                "may not hold control characters (a line break, a tab, …)",
            ));
        }
        // `seed`: any u64 (a TOML integer, so 0..=i64::MAX in a file).
        within("arena.width", self.arena.width, ARENA)?;
        within("arena.height", self.arena.height, ARENA)?;
        within("deposit.radius", self.deposit.radius, DEPOSIT_RADIUS)?;
        self.inside("deposit.center", self.deposit.center)?;
        self.check_objects()?;
        self.check_robots()?;
        self.check_physics()?;
        self.check_timing()?;
        self.check_room_for_objects()?;
        self.check_default_starts()
    }

    /// Both coordinates of a position within the arena, `[0, width] × [0, height]`.
    fn inside(&self, key: &str, [x, y]: [f32; 2]) -> Result<(), ScenarioError> {
        within(&format!("{key}[0]"), x, 0.0..=self.arena.width)?;
        within(&format!("{key}[1]"), y, 0.0..=self.arena.height)?;
        Ok(())
    }

    fn check_objects(&self) -> Result<(), ScenarioError> {
        let objects = &self.objects;
        within("objects.radius", objects.radius, OBJECT_RADIUS)?;
        // `objects.seed`: any u64. `objects.even_clusters`: either.
        if let Some(clusters) = objects.clusters {
            within("objects.clusters", clusters, CLUSTERS)?;
        }
        if let Some(size) = objects.cluster_size {
            within("objects.cluster_size", size, CLUSTER_SIZE)?;
        }
        if let Some(spread) = objects.cluster_spread {
            within("objects.cluster_spread", spread, CLUSTER_SPREAD)?;
        }
        if let Some(share) = objects.clustered_fraction {
            within("objects.clustered_fraction", share, SHARE)?;
        }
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
                within("objects.count", count, 1..=MAX_OBJECTS)?;
                Ok(())
            }
            (Some(positions), None) => {
                entries("objects.positions", positions.len(), MAX_OBJECTS)?;
                for (i, &p) in positions.iter().enumerate() {
                    self.inside(&format!("objects.positions[{i}]"), p)?;
                }
                Ok(())
            }
        }
    }

    fn check_robots(&self) -> Result<(), ScenarioError> {
        entries("robots", self.robots.len(), MAX_ROBOTS)?;
        for (i, robot) in self.robots.iter().enumerate() {
            if Capability::from_label(&robot.capability).is_none() {
                let mut label: String = robot.capability.chars().take(32).collect();
                if label.len() < robot.capability.len() {
                    label.push('…');
                }
                return Err(ScenarioError::new(
                    format!("robots[{i}].capability"),
                    format!("{label:?} is not one of \"P2\", \"S/P1\", \"P1\", \"S\""),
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
        within("physics.tick_s", p.tick_s, TICK_S)?;
        within("physics.substeps", p.substeps, SUBSTEPS)?;
        within("physics.robot_radius", p.robot_radius, ROBOT_RADIUS)?;
        within("physics.robot_mass", p.robot_mass, ROBOT_MASS)?;
        within("physics.max_speed", p.max_speed, MAX_SPEED)?;
        within("physics.max_accel", p.max_accel, MAX_ACCEL)?;
        within("physics.max_turn_rate", p.max_turn_rate, MAX_TURN_RATE)?;
        within("physics.reach", p.reach, REACH)?;
        within("physics.object_mass", p.object_mass, OBJECT_MASS)?;
        within("physics.object_damping", p.object_damping, OBJECT_DAMPING)?;
        within("physics.plow_width", p.plow_width, PLOW_WIDTH)?;
        within("physics.plow_depth", p.plow_depth, PLOW_DEPTH)?;
        let least_reach = p.robot_radius + self.objects.radius;
        if p.reach <= least_reach {
            return Err(ScenarioError::new(
                "physics.reach",
                format!(
                    "{} must exceed physics.robot_radius + objects.radius ({least_reach}), \
                     or nothing can be picked",
                    p.reach,
                ),
            ));
        }
        Ok(())
    }

    fn check_timing(&self) -> Result<(), ScenarioError> {
        let t = &self.timing;
        within("timing.pick_time_s", t.pick_time_s, HOLD_S)?;
        within("timing.drop_time_s", t.drop_time_s, HOLD_S)?;
        within("timing.switch_time_s", t.switch_time_s, HOLD_S)?;
        within("timing.time_limit_s", t.time_limit_s, TIME_LIMIT_S)?;
        within(
            "timing.lockstep_timeout_s",
            t.lockstep_timeout_s,
            LOCKSTEP_TIMEOUT_S,
        )?;
        within(
            "timing.startup_timeout_s",
            t.startup_timeout_s,
            STARTUP_TIMEOUT_S,
        )?;
        Ok(())
    }

    /// A random layout keeps objects clear of the walls, of the deposit zone and of each
    /// other (see `layout::clustered_layout`); `objects.count` must leave each object
    /// about twice the floor its gap needs, or the layout could not be drawn.
    fn check_room_for_objects(&self) -> Result<(), ScenarioError> {
        let Some(count) = self.objects.count else {
            return Ok(());
        };
        let room = self.room_for_objects();
        if count <= room.most {
            return Ok(());
        }
        Err(ScenarioError::new(
            "objects.count",
            format!(
                "{count} is outside the allowed range [1, {}] for this field: a random layout \
                 keeps objects {:.3} m from the walls and {:.3} m from deposit.center, which leaves \
                 {:.3} m² of floor, and each object needs 2 × (3 × objects.radius)² = {:.4} m²",
                room.most, room.margin, room.keep_out, room.free_area, room.per_object,
            ),
        ))
    }

    fn room_for_objects(&self) -> Room {
        // The same clearances as `layout::clustered_layout`.
        let margin = self.physics.robot_radius * 2.0 + self.objects.radius;
        let keep_out = self.deposit.radius + self.physics.robot_radius * 3.0;
        let min_gap = (self.objects.radius * 3.0) as f64;
        let per_object = 2.0 * min_gap * min_gap;
        let inner_w = (self.arena.width - 2.0 * margin) as f64;
        let inner_h = (self.arena.height - 2.0 * margin) as f64;
        let free_area = if inner_w > 0.0 && inner_h > 0.0 {
            // The share of the inner rectangle outside the deposit's keep-out disc, on a
            // grid of cell centres.
            const CELLS: usize = 128;
            let [cx, cy] = self.deposit.center.map(f64::from);
            let keep_out = keep_out as f64;
            let (margin, cell_w, cell_h) = (
                margin as f64,
                inner_w / CELLS as f64,
                inner_h / CELLS as f64,
            );
            let free = (0..CELLS * CELLS)
                .filter(|i| {
                    let x = margin + (i % CELLS) as f64 * cell_w + cell_w / 2.0 - cx;
                    let y = margin + (i / CELLS) as f64 * cell_h + cell_h / 2.0 - cy;
                    x * x + y * y > keep_out * keep_out
                })
                .count();
            inner_w * inner_h * free as f64 / (CELLS * CELLS) as f64
        } else {
            0.0
        };
        Room {
            most: ((free_area / per_object) as usize).min(MAX_OBJECTS),
            margin,
            keep_out,
            free_area,
            per_object,
        }
    }

    /// Robots without a `start` are packed around the deposit centre; those positions too
    /// must lie in the arena.
    fn check_default_starts(&self) -> Result<(), ScenarioError> {
        for (i, (robot, [x, y])) in self.robots.iter().zip(default_starts(self)).enumerate() {
            if robot.start.is_none()
                && !((0.0..=self.arena.width).contains(&x)
                    && (0.0..=self.arena.height).contains(&y))
            {
                return Err(ScenarioError::new(
                    format!("robots[{i}].start"),
                    format!(
                        "the default start [{x:.3}, {y:.3}], packed around deposit.center, is outside \
                         the allowed range [0, {}] × [0, {}]: give this robot a start",
                        self.arena.width, self.arena.height
                    ),
                ));
            }
        }
        Ok(())
    }
}

struct Room {
    most: usize,
    margin: f32,
    keep_out: f32,
    free_area: f64,
    per_object: f64,
}

/// An array of 1..=`most` entries.
fn entries(key: &str, len: usize, most: usize) -> Result<(), ScenarioError> {
    if (1..=most).contains(&len) {
        Ok(())
    } else {
        Err(ScenarioError::from(OutOfRange {
            field: key.into(),
            value: format!("{len} entries"),
            allowed: format!("[1, {most}] entries"),
        }))
    }
}

/// Turns a TOML parse error into one naming the full key path, the line and the column.
pub(super) fn toml_error(
    text: &str,
    error: serde_path_to_error::Error<toml::de::Error>,
) -> ScenarioError {
    let path = key_path(error.path());
    let error = error.into_inner();
    // One line: toml's parser puts what it expected on a line of its own.
    let message = error
        .message()
        .lines()
        .map(str::trim)
        .filter(|line| !line.is_empty())
        .collect::<Vec<_>>()
        .join(": ");
    // A missing field is reported at its table: name the field itself.
    let missing = message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next())
        .map(|field| match &path {
            Some(table) => format!("{table}.{field}"),
            None => field.to_owned(),
        });
    let location = error.span().map(|span| line_column(text, span.start));
    // No path (a duplicate key, an integer too large for any type): the key on its line.
    let written = || error.span().and_then(|span| key_at(text, span.start));
    let key = missing
        .or(path)
        .or_else(written)
        .unwrap_or_else(|| "(syntax)".into());
    // An integer its type cannot hold (`count = -1`, `substeps = 1e13`): say its range.
    let overflow = message
        .strip_prefix("invalid value: integer `")
        .and_then(|rest| rest.split('`').next())
        .zip(integer_range(&key));
    let problem = match overflow {
        Some((value, allowed)) => format!("{value} is outside the allowed range {allowed}"),
        None => table_not_struct(&message),
    };
    ScenarioError {
        key,
        location,
        problem,
    }
}

/// serde's "expected struct ArenaSpec" (or "…with 2 elements") as "expected a table":
/// the file's word, not the program's type.
fn table_not_struct(message: &str) -> String {
    let Some(at) = message.find("expected struct ") else {
        return message.to_owned();
    };
    let rest = &message[at + "expected struct ".len()..];
    let name_end = rest
        .find(|c: char| !c.is_ascii_alphanumeric())
        .unwrap_or(rest.len());
    let mut after = &rest[name_end..];
    if let Some(elements) = after.strip_prefix(" with ") {
        if let Some(end) = elements.find(" elements") {
            after = &elements[end + " elements".len()..];
        }
    }
    format!("{}expected a table{after}", &message[..at])
}

/// `table.key[2].key`, None for the document itself. A key that is not a bare TOML key
/// (an empty one, or one with dots or spaces) is quoted, so that the path stays readable.
fn key_path(path: &serde_path_to_error::Path) -> Option<String> {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path {
        let key = match segment {
            Segment::Seq { index } => {
                out.push_str(&format!("[{index}]"));
                continue;
            }
            Segment::Map { key } => key.as_str(),
            Segment::Enum { variant } => variant.as_str(),
            Segment::Unknown => "?",
        };
        if !out.is_empty() {
            out.push('.');
        }
        let bare = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if bare {
            out.push_str(key);
        } else {
            out.push_str(&format!("{key:?}"));
        }
    }
    (!out.is_empty()).then_some(out)
}

/// The allowed range of an integer key, as `[min, max]`.
fn integer_range(key: &str) -> Option<String> {
    let text = |range: RangeInclusive<usize>| format!("[{}, {}]", range.start(), range.end());
    Some(match key {
        "seed" | "objects.seed" => format!("[0, {}]", u64::MAX),
        "objects.count" => text(1..=MAX_OBJECTS),
        "objects.clusters" => text(CLUSTERS),
        "physics.substeps" => format!("[{}, {}]", SUBSTEPS.start(), SUBSTEPS.end()),
        _ => return None,
    })
}
