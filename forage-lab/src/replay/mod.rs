//! `forage-lab replay FILE`: runs a recording again and proves that it reproduces it.
//!
//! [`brains`] gives fresh robot brains, built from the flags the recording names, the
//! recorded sensations in the order the robots answered them, and compares every
//! command and every team message (plan digests among them) with the recorded ones.
//! With `--world`, [`world`] also re-simulates the world from the header, feeds it the
//! recorded commands, team messages, deaths and rejoins, and compares every sensation,
//! verdict and state digest. The replay names the first tick, robot and field that
//! differ: with both, the earlier of the two (an altered sensation shows in the world at
//! its tick, in the brains perhaps only ticks later).
//!
//! Both read the recording frame by frame, holding only a window of recent sensations;
//! a recording cut mid-frame (a world killed while writing) replays up to the cut.

use std::fmt;
use std::path::Path;

use protocol::recording::{self, Frame, Header, Tail};
use serde::Serialize;

pub mod brains;
pub mod world;

/// The first thing a replay did differently from the recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Divergence {
    /// The tick it concerns (a command's or message's stamp, a sensation's tick).
    pub tick: u64,
    /// The robot, if one.
    pub robot: Option<usize>,
    pub field: String,
    pub recorded: String,
    pub replayed: String,
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "first difference at tick {}", self.tick)?;
        if let Some(robot) = self.robot {
            write!(f, ", robot {robot}")?;
        }
        write!(
            f,
            ", {}: recorded {}, replayed {}",
            self.field, self.recorded, self.replayed
        )
    }
}

/// What a replay checked.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Checked {
    pub ticks: u64,
    pub sensations: u64,
    pub commands: u64,
    pub team_messages: u64,
    pub plan_digests: u64,
    /// Sensations and state digests the re-simulated world compared (`--world`).
    pub world_sensations: u64,
    pub world_steps: u64,
    /// Whether the replay reached the recording's end, the episode's summary (a cut
    /// recording has none; a divergence or a world restart stops it earlier).
    pub complete: bool,
    /// Why the replay stopped before the end without a difference (a world restart).
    pub stopped: Option<String>,
    /// Team messages the brains said that the world never heard (lost on the way, or
    /// said after the world's last look): counted, not a difference.
    pub unheard_team_messages: u64,
    /// Where the readable part ends inside a frame (a writer stopped mid-frame): the
    /// replay checked the prefix before it.
    pub cut_at_byte: Option<u64>,
}

/// Why a replay could not run (not a difference: the recording or its flags).
pub type ReplayError = String;

/// The outcome of a replay.
#[derive(Debug)]
pub enum Outcome {
    Identical(Checked),
    Differs(Checked, Divergence),
}

/// Replays the recording at `path`; with `world`, the world too. `robot_args` stands
/// in for a header that names no robot flags (a world-server started by hand).
pub fn run(
    path: &Path,
    world: bool,
    robot_args: Option<Vec<String>>,
) -> Result<Outcome, ReplayError> {
    let (header, frames) = read(path)?;
    let mut checked = Checked::default();
    let robot_args = robot_args
        .or_else(|| header.robot_args.clone())
        .ok_or_else(|| {
            format!(
                "{}: the recording names no robot flags (its world-server was started by hand): \
             give them with --robot-args",
                path.display()
            )
        })?;
    let brains = brains::replay(&header, &robot_args, frames.pass(), &mut checked)?;
    let world = match world {
        true => world::replay(&header, frames.pass(), &mut checked)?,
        false => None,
    };
    // The earlier of the two; on a tie the world's, which the brains answered.
    let divergence = match (brains, world) {
        (Some(brains), Some(world)) if brains.tick < world.tick => Some(brains),
        (brains, None) => brains,
        (_, world) => world,
    };
    checked.cut_at_byte = frames.cut.get().map(|(_, offset)| offset);
    Ok(match divergence {
        Some(divergence) => Outcome::Differs(checked, divergence),
        None => Outcome::Identical(checked),
    })
}

/// The frames of a recording file, read from the start on each pass.
struct Frames {
    path: std::path::PathBuf,
    /// Where the readable part ended inside a frame, if it did (seen by the last pass).
    cut: std::rc::Rc<std::cell::Cell<Option<(u64, u64)>>>,
}

impl Frames {
    /// One pass: frames until the readable part ends, or the error that ends it.
    fn pass(&self) -> Box<dyn Iterator<Item = Result<Frame, ReplayError>>> {
        let shown = self.path.display().to_string();
        match recording::open_file(&self.path) {
            Err(e) => Box::new(std::iter::once(Err(format!("{shown}: {e}")))),
            Ok((mut reader, _)) => {
                let cut = self.cut.clone();
                Box::new(std::iter::from_fn(move || match reader.next_frame() {
                    Ok(Some(frame)) => Some(Ok(frame)),
                    Ok(None) => {
                        if let Some(Tail::Cut { frame, offset }) = reader.tail() {
                            cut.set(Some((frame, offset)));
                        }
                        None
                    }
                    Err(e) => Some(Err(format!("{shown}: {e}"))),
                }))
            }
        }
    }
}

/// The frames of the recording at `path`, read one by one up to its readable end.
pub fn frames_of(
    path: &Path,
) -> Result<impl Iterator<Item = Result<Frame, ReplayError>>, ReplayError> {
    let (_, frames) = read(path)?;
    Ok(frames.pass())
}

fn read(path: &Path) -> Result<(Header, Frames), ReplayError> {
    let (_, header) = recording::open_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let frames = Frames {
        path: path.to_owned(),
        cut: Default::default(),
    };
    Ok((header, frames))
}

#[cfg(test)]
mod tests;
