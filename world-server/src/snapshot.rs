//! World snapshots: a referee's whole state at a tick, as bytes, so that a world-server
//! restarted after a crash resumes the episode where its last snapshot left it.
//!
//! A snapshot is the [`Referee`]: the rapier world (bodies, colliders, islands, broad and
//! narrow phase, with the contacts' warm-start impulses), the objects and who carries
//! them, the robots and their roles, the pending commands, the team record, the counts
//! and the tick. The world draws no random numbers after its layout (the scenario, in the
//! snapshot too), so there is no RNG state to keep. It goes through the one codec
//! (`protocol::codec`, bincode 2 today) inside an envelope with a magic number, a format
//! version and an FNV-1a checksum of the state's bytes, so that a torn, foreign or older
//! file is refused with what is wrong, never half-read. Writing the file (atomically) is
//! the shell's job: this module does no IO.

use protocol::codec::{self, CodecError};
use protocol::digest;
use serde::{Deserialize, Serialize};

use crate::referee::Referee;

/// The snapshot format; a reader refuses any other.
pub const VERSION: u32 = 2;

/// The largest snapshot read or written: far above a full arena's (a few hundred KB).
pub const MAX_BYTES: usize = 64 << 20;

const MAGIC: [u8; 8] = *b"TLKWORLD";

#[derive(Serialize, Deserialize)]
struct Envelope {
    magic: [u8; 8],
    version: u32,
    checksum: u64,
    state: Vec<u8>,
}

/// Why bytes are not a snapshot this world-server can resume.
#[derive(Debug)]
pub enum SnapshotError {
    Codec(CodecError),
    Magic { found: [u8; 8] },
    Version { found: u32 },
    Checksum { found: u64, computed: u64 },
}

impl std::fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SnapshotError::Codec(e) => write!(f, "not a snapshot: {e}"),
            SnapshotError::Magic { found } => {
                write!(f, "not a world snapshot (its magic number is {found:?})")
            }
            SnapshotError::Version { found } => write!(
                f,
                "snapshot format version {found}, but this world-server reads version {VERSION}"
            ),
            SnapshotError::Checksum { found, computed } => write!(
                f,
                "the checksum is {found:016x} but the state's bytes give {computed:016x}: \
                 the file is damaged"
            ),
        }
    }
}

impl std::error::Error for SnapshotError {}

impl From<CodecError> for SnapshotError {
    fn from(e: CodecError) -> Self {
        SnapshotError::Codec(e)
    }
}

impl Referee {
    /// This referee's state as snapshot bytes.
    pub fn snapshot(&self) -> Result<Vec<u8>, SnapshotError> {
        let state = codec::encode::<_, MAX_BYTES>(self)?;
        let envelope = Envelope {
            magic: MAGIC,
            version: VERSION,
            checksum: digest::of_bytes(&state),
            state,
        };
        Ok(codec::encode::<_, MAX_BYTES>(&envelope)?)
    }

    /// The referee a restarted world resumes from `bytes`: the snapshot's state, one
    /// epoch on (every sensation says so).
    pub fn resume(bytes: &[u8]) -> Result<Referee, SnapshotError> {
        let envelope: Envelope = codec::decode::<_, MAX_BYTES>(bytes)?;
        if envelope.magic != MAGIC {
            return Err(SnapshotError::Magic {
                found: envelope.magic,
            });
        }
        if envelope.version != VERSION {
            return Err(SnapshotError::Version {
                found: envelope.version,
            });
        }
        let computed = digest::of_bytes(&envelope.state);
        if computed != envelope.checksum {
            return Err(SnapshotError::Checksum {
                found: envelope.checksum,
                computed,
            });
        }
        let referee: Referee = codec::decode::<_, MAX_BYTES>(&envelope.state)?;
        Ok(referee.restored())
    }
}

#[cfg(test)]
mod tests {
    use protocol::validate::validate_command;
    use protocol::{Command, Stamp};

    use super::*;
    use crate::referee::Pace;
    use crate::scenario::ScenarioSpec;

    fn referee() -> Referee {
        let spec = ScenarioSpec::from_toml(include_str!("../../scenarios/default.toml")).unwrap();
        Referee::new(spec.with_default_team(3).unwrap().build(5), Pace::Lockstep)
    }

    /// Drives every robot towards the arena's centre-ish, differently each tick.
    fn drive(referee: &mut Referee) {
        let tick = referee.tick();
        for robot in 0..3 {
            let angle = (tick as f32 * 0.05) + robot as f32 * 2.1;
            let mut command = Command::drive(robot, [angle.cos() * 0.8, angle.sin() * 0.8]);
            command.stamp = Stamp {
                tick,
                monotonic_ns: 0,
            };
            assert!(validate_command(&command, robot, 18).is_ok());
            referee.admit(robot, &command).unwrap();
        }
        referee.step();
    }

    #[test]
    fn a_resumed_world_steps_exactly_as_the_uninterrupted_one() {
        let mut uninterrupted = referee();
        for _ in 0..120 {
            drive(&mut uninterrupted);
        }
        let bytes = uninterrupted.snapshot().unwrap();
        let mut resumed = Referee::resume(&bytes).unwrap();
        assert_eq!(resumed.tick(), uninterrupted.tick());
        assert_eq!(resumed.epoch(), 1);
        for _ in 0..400 {
            drive(&mut uninterrupted);
            drive(&mut resumed);
            let (a, b) = (uninterrupted.sensation(), resumed.sensation());
            assert_eq!(a.robots, b.robots, "tick {}", a.stamp.tick);
            assert_eq!(a.objects, b.objects, "tick {}", a.stamp.tick);
        }
        let a = uninterrupted.finish(0.0, "lockstep");
        let b = resumed.finish(0.0, "lockstep");
        assert_eq!(a.state_digest, b.state_digest);
        assert_eq!(b.world_restarts, 1);
    }

    #[test]
    fn damaged_foreign_and_other_version_snapshots_are_refused() {
        let bytes = referee().snapshot().unwrap();
        let mut torn = bytes.clone();
        torn.truncate(bytes.len() / 2);
        assert!(matches!(
            Referee::resume(&torn),
            Err(SnapshotError::Codec(_))
        ));
        let mut flipped = bytes.clone();
        let last = flipped.len() - 1;
        flipped[last] ^= 0x40;
        assert!(matches!(
            Referee::resume(&flipped),
            Err(SnapshotError::Checksum { .. })
        ));
        let foreign = codec::encode::<_, MAX_BYTES>(&Envelope {
            magic: *b"NOTWORLD",
            version: VERSION,
            checksum: 0,
            state: Vec::new(),
        })
        .unwrap();
        assert!(matches!(
            Referee::resume(&foreign),
            Err(SnapshotError::Magic { .. })
        ));
        let future = codec::encode::<_, MAX_BYTES>(&Envelope {
            magic: MAGIC,
            version: VERSION + 1,
            checksum: 0,
            state: Vec::new(),
        })
        .unwrap();
        let Err(error) = Referee::resume(&future) else {
            panic!("a later version is refused");
        };
        let error = error.to_string();
        assert!(
            error.contains(&format!("version {}", VERSION + 1))
                && error.contains(&format!("reads version {VERSION}")),
            "{error}"
        );
    }
}
