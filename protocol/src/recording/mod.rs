//! An episode's recording: what crossed the world's boundary, tick by tick.
//!
//! A recording is a [`Header`] (the scenario, seed, versions and flags) followed by
//! [`Frame`]s in the order the world met them: each tick's sensation as published, every
//! command as received with the world's verdict, every team message as heard, the
//! world's announcements, deaths, rejoins and steps (with the state digest), and at the
//! end the summary. The world's referee writes the frames (`world_server::referee`), so
//! the world-server and the in-process episodes record the same things.
//!
//! The file format is in [`file`]: frames are streamed, each length-prefixed and
//! checksummed, so that a world killed mid-episode leaves a readable prefix.
//! Everything goes through [`crate::codec`]. Commands are recorded without their secret.

use serde::{Deserialize, Serialize};

use crate::limits::{MAX_OBJECTS, MAX_ROBOTS};
use crate::team::TeamMessage;
use crate::{Command, ObjectView, RobotView, Sensation, Stamp, WorldInfo};

pub mod file;

pub use file::{
    append_file, create_file, open_file, ReadError, RecordingReader, RecordingWriter, Tail,
    WriteError, FILE_BUFFER,
};

/// The recording format this build writes and reads.
pub const FORMAT_VERSION: u16 = 2;

/// Who recorded what, with which flags: enough to run it again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// thinkalike's version (the recording program's `CARGO_PKG_VERSION`).
    pub thinkalike: String,
    /// The program that recorded: `world-server` or `forage-lab episode`.
    pub recorded_by: String,
    pub scenario_name: String,
    pub seed: u64,
    pub robots: u32,
    pub objects: u32,
    /// `lockstep`, or `realtime` with its speedup.
    pub clock: String,
    /// The world's own flags, as given (for people; the world's setup is in `world`).
    pub world_args: Vec<String>,
    /// Every robot-agent's flags after `--id` and `--namespace`, if the recorder knew
    /// them (a world-server started by hand does not).
    pub robot_args: Option<Vec<String>>,
    /// The world's setup (scenario, clock, link faults, goal switch), encoded by the
    /// world (`world_server::recording`): opaque to the contract.
    pub world: Vec<u8>,
}

/// One thing the world met, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Frame {
    /// The sensation of a tick, once, as first published (its `monotonic_ns` is the
    /// publication's, 0 in-process).
    Sensation(SensationRecord),
    /// A team message the world said (a goal switch), before the tick's sensation.
    Announced(TeamMessage),
    /// A command as it arrived on robot `channel`'s service at world tick `tick`, and
    /// what the world did with it.
    Command {
        tick: u64,
        channel: u32,
        command: Command,
        verdict: Verdict,
    },
    /// A team message (or why it could not be decoded) as the world heard it at `tick`.
    Team {
        tick: u64,
        message: Result<TeamMessage, String>,
    },
    /// The world declared robot `robot` dead at `tick`.
    Died {
        tick: u64,
        robot: u32,
        reason: String,
    },
    /// Robot `robot`, declared dead, rejoined before tick `tick`.
    Rejoined { tick: u64, robot: u32 },
    /// The world stepped tick `tick`; its state digest after the step.
    Stepped { tick: u64, state_digest: u64 },
    /// A world restarted from its snapshot resumed here, at `tick`, in `epoch`.
    Restarted { tick: u64, epoch: u16 },
    /// The shell ended the episode as timed out at `tick` (an interrupt).
    TimedOut { tick: u64 },
    /// The episode's summary, as the world printed it (JSON).
    Ended { summary_json: String },
}

/// What the world did with a command.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    Admitted,
    /// Robot K's process, declared dead, asked to rejoin with it (`world_server`'s
    /// rejoin): not admitted, but a decision of its brain.
    RejoinAsked,
    /// Dropped: the reason's key in the summary's `rejected_commands`, and what was wrong.
    Rejected {
        reason: String,
        detail: String,
    },
}

/// A [`Sensation`] with only the robots and objects the arena holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensationRecord {
    pub stamp: Stamp,
    pub sim_time_s: f64,
    pub info: WorldInfo,
    pub episode: u8,
    pub objects_deposited: u16,
    pub epoch: u16,
    pub robots: Vec<RobotView>,
    pub objects: Vec<ObjectView>,
}

impl From<&Sensation> for SensationRecord {
    fn from(sensation: &Sensation) -> Self {
        Self {
            stamp: sensation.stamp,
            sim_time_s: sensation.sim_time_s,
            info: sensation.info,
            episode: sensation.episode,
            objects_deposited: sensation.objects_deposited,
            epoch: sensation.epoch,
            robots: sensation.robots().to_vec(),
            objects: sensation.objects().to_vec(),
        }
    }
}

impl SensationRecord {
    /// The sensation as published, or which count is beyond the protocol's limits.
    pub fn to_sensation(&self) -> Result<Sensation, String> {
        if self.robots.len() > MAX_ROBOTS {
            return Err(format!(
                "sensation of tick {}: {} robots (at most {MAX_ROBOTS})",
                self.stamp.tick,
                self.robots.len()
            ));
        }
        if self.objects.len() > MAX_OBJECTS {
            return Err(format!(
                "sensation of tick {}: {} objects (at most {MAX_OBJECTS})",
                self.stamp.tick,
                self.objects.len()
            ));
        }
        let mut sensation = Sensation {
            stamp: self.stamp,
            sim_time_s: self.sim_time_s,
            info: self.info,
            episode: self.episode,
            robot_count: self.robots.len() as u8,
            object_count: self.objects.len() as u16,
            objects_deposited: self.objects_deposited,
            epoch: self.epoch,
            ..Sensation::default()
        };
        sensation.robots[..self.robots.len()].copy_from_slice(&self.robots);
        sensation.objects[..self.objects.len()].copy_from_slice(&self.objects);
        Ok(sensation)
    }

    /// The first field in which `other` differs, ignoring the publication time, as
    /// `(field, this, other)`.
    pub fn first_difference(&self, other: &SensationRecord) -> Option<(String, String, String)> {
        let shown = |value: &dyn std::fmt::Debug| format!("{value:?}");
        let scalar: [(&str, String, String); 6] = [
            (
                "stamp.tick",
                shown(&self.stamp.tick),
                shown(&other.stamp.tick),
            ),
            (
                "sim_time_s",
                shown(&self.sim_time_s.to_bits()),
                shown(&other.sim_time_s.to_bits()),
            ),
            ("info", shown(&self.info), shown(&other.info)),
            ("episode", shown(&self.episode), shown(&other.episode)),
            (
                "objects_deposited",
                shown(&self.objects_deposited),
                shown(&other.objects_deposited),
            ),
            ("epoch", shown(&self.epoch), shown(&other.epoch)),
        ];
        if let Some((field, a, b)) = scalar.into_iter().find(|(_, a, b)| a != b) {
            return Some((field.into(), a, b));
        }
        if self.robots.len() != other.robots.len() {
            return Some((
                "robot_count".into(),
                shown(&self.robots.len()),
                shown(&other.robots.len()),
            ));
        }
        if self.objects.len() != other.objects.len() {
            return Some((
                "object_count".into(),
                shown(&self.objects.len()),
                shown(&other.objects.len()),
            ));
        }
        let robots = self.robots.iter().zip(&other.robots).enumerate();
        if let Some((i, (a, b))) = robots.into_iter().find(|(_, (a, b))| a != b) {
            return Some((format!("robots[{i}]"), shown(a), shown(b)));
        }
        let objects = self.objects.iter().zip(&other.objects).enumerate();
        objects
            .into_iter()
            .find(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| (format!("objects[{i}]"), shown(a), shown(b)))
    }
}

/// The first field in which two commands differ, ignoring what only the sending
/// process knows (its send time, its pid): `(field, recorded, replayed)`. Velocities
/// compare bit for bit.
pub fn command_difference(
    recorded: &Command,
    replayed: &Command,
) -> Option<(String, String, String)> {
    let (a, b) = (recorded, replayed);
    let picked = |c: &Command| c.pick[..(c.pick_count as usize).min(c.pick.len())].to_vec();
    let differs = |field: &str, same: bool, shown: &dyn Fn(&Command) -> String| {
        (!same).then(|| (field.to_owned(), shown(a), shown(b)))
    };
    differs("robot_id", a.robot_id == b.robot_id, &|c| {
        c.robot_id.to_string()
    })
    .or_else(|| {
        differs("stamp.tick", a.stamp.tick == b.stamp.tick, &|c| {
            c.stamp.tick.to_string()
        })
    })
    .or_else(|| differs("action", a.action == b.action, &|c| c.action.to_string()))
    .or_else(|| {
        let same = a.velocity.map(f32::to_bits) == b.velocity.map(f32::to_bits);
        differs("velocity", same, &|c| format!("{:?}", c.velocity))
    })
    .or_else(|| differs("role", a.role == b.role, &|c| c.role.to_string()))
    .or_else(|| {
        differs("pick", picked(a) == picked(b), &|c| {
            format!("{:?}", picked(c))
        })
    })
}

#[cfg(test)]
mod tests;
