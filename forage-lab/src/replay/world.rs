//! The world's half of a replay (`--world`): a fresh referee of the header's setup, fed
//! what the recorded world met (commands with their identity verdicts, team messages,
//! deaths, rejoins, steps), must publish the recorded sensations, reach the recorded
//! verdicts and state digests, announce what it announced and end as the summary says.
//! A world restarted from an older snapshot ends it: the snapshot is not recorded.

use protocol::recording::{Frame, Header, SensationRecord, Verdict};
use world_server::recording::WorldSetup;
use world_server::referee::Referee;

use super::{Checked, Divergence, ReplayError};

struct Replay<'a> {
    referee: Referee,
    /// Whether the current tick's announcement was recorded.
    announced: bool,
    /// Whether the last frame ended a tick (a step, or a rejoin after it): a world can
    /// only be resumed in-process there.
    between_ticks: bool,
    checked: &'a mut Checked,
}

/// Re-simulates the world of a recording; the first divergence, if any.
pub fn replay(
    header: &Header,
    frames: impl Iterator<Item = Result<Frame, ReplayError>>,
    checked: &mut Checked,
) -> Result<Option<Divergence>, ReplayError> {
    let setup = WorldSetup::from_header(header)?;
    let mut replay = Replay {
        referee: setup.referee(false),
        announced: false,
        between_ticks: true,
        checked,
    };
    for frame in frames {
        let frame = frame?;
        if let Frame::Restarted { tick, epoch } = frame {
            // A process world died somewhere in a tick (and its buffer with it) and
            // resumed an older snapshot: only a world resumed where it stood, between
            // two ticks (in-process), is re-simulated on.
            if tick != replay.referee.tick() || !replay.between_ticks {
                replay.checked.stopped = Some(format!(
                    "the world restarted at tick {tick} (epoch {epoch}) from a snapshot of an \
                     earlier tick, which the recording does not hold: the replay checked up \
                     to there"
                ));
                return Ok(None);
            }
        }
        replay.between_ticks = matches!(frame, Frame::Stepped { .. })
            || (replay.between_ticks && matches!(frame, Frame::Rejoined { .. }));
        if let Some(divergence) = replay.frame(frame)? {
            return Ok(Some(divergence));
        }
    }
    Ok(None)
}

fn world(tick: u64, field: &str, recorded: String, replayed: String) -> Option<Divergence> {
    Some(Divergence {
        tick,
        robot: None,
        field: field.into(),
        recorded,
        replayed,
    })
}

/// A difference if `recorded` and `replayed` differ.
fn unless_equal<T: PartialEq + std::fmt::Debug>(
    tick: u64,
    field: &str,
    recorded: T,
    replayed: T,
) -> Option<Divergence> {
    (recorded != replayed)
        .then(|| {
            world(
                tick,
                field,
                format!("{recorded:?}"),
                format!("{replayed:?}"),
            )
        })
        .flatten()
}

impl Replay<'_> {
    fn frame(&mut self, frame: Frame) -> Result<Option<Divergence>, ReplayError> {
        let tick = self.referee.tick();
        Ok(match frame {
            Frame::Announced(recorded) => {
                self.announced = true;
                unless_equal(
                    tick,
                    "announcement",
                    Some(recorded),
                    self.referee.announcement(),
                )
            }
            Frame::Sensation(recorded) => self.sensation(&recorded),
            Frame::Command {
                tick: at,
                channel,
                command,
                verdict,
            } => match unless_equal(tick, "command received at tick", at, tick) {
                Some(divergence) => Some(divergence),
                None => self.command(channel as usize, &command, &verdict),
            },
            Frame::Team { message, .. } => {
                self.referee.record_team(vec![message]);
                None
            }
            Frame::Died { robot, reason, .. } => {
                let declared = self.referee.declare_dead(robot as usize, &reason);
                unless_equal(
                    tick,
                    &format!("robot {robot} declared dead"),
                    true,
                    declared,
                )
            }
            Frame::Rejoined { robot, .. } => {
                let rejoined = self.referee.rejoin(robot as usize);
                unless_equal(tick, &format!("robot {robot} rejoined"), true, rejoined)
            }
            Frame::TimedOut { .. } => {
                self.referee.time_out();
                None
            }
            Frame::Stepped {
                tick: recorded_tick,
                state_digest,
            } => match unless_equal(tick, "stepped tick", recorded_tick, tick) {
                Some(divergence) => Some(divergence),
                None => {
                    self.referee.step();
                    self.announced = false;
                    self.checked.world_steps += 1;
                    let digest = self.referee.world().state_digest();
                    unless_equal(
                        tick,
                        "state digest",
                        format!("{state_digest:016x}"),
                        format!("{digest:016x}"),
                    )
                }
            },
            Frame::Restarted { epoch, .. } => {
                // Resumed where it stopped (in-process; see `replay`): as a snapshot round
                // trip does.
                let snapshot = self.referee.snapshot().map_err(|e| e.to_string())?;
                self.referee = Referee::resume(&snapshot).map_err(|e| e.to_string())?;
                unless_equal(tick, "epoch", epoch, self.referee.epoch())
            }
            Frame::Ended { summary_json } => self.ended(&summary_json),
        })
    }

    fn sensation(&mut self, recorded: &SensationRecord) -> Option<Divergence> {
        let tick = self.referee.tick();
        if !self.announced {
            if let Some(message) = self.referee.announcement() {
                return world(tick, "announcement", "none".into(), format!("{message:?}"));
            }
        }
        self.checked.world_sensations += 1;
        let replayed = SensationRecord::from(&self.referee.publish(0));
        let (field, a, b) = recorded.first_difference(&replayed)?;
        world(tick, &format!("sensation {field}"), a, b)
    }

    fn command(
        &mut self,
        robot: usize,
        command: &protocol::Command,
        verdict: &Verdict,
    ) -> Option<Divergence> {
        let tick = self.referee.tick();
        let recorded = match verdict {
            // The shell's rejoin took it, not the referee.
            Verdict::RejoinAsked => return None,
            Verdict::Admitted => "admitted".to_owned(),
            Verdict::Rejected { reason, .. } => format!("rejected ({reason})"),
        };
        // The identity check is the shell's (secrets are never recorded): its verdict
        // stands.
        let impostor = match verdict {
            Verdict::Rejected { reason, detail } if reason == "impostor" => Some(detail.clone()),
            _ => None,
        };
        let result = self.referee.admit_if(robot, command, |_| match &impostor {
            Some(detail) => Err(detail.clone()),
            None => Ok(()),
        });
        if let Ok(admitted) = &result {
            self.referee.record_pid(robot, admitted.pid);
        }
        let replayed = match &result {
            Ok(_) => "admitted".to_owned(),
            Err(rejected) => format!("rejected ({})", rejected.reason()),
        };
        (recorded != replayed).then(|| Divergence {
            tick,
            robot: Some(robot),
            field: "verdict".into(),
            recorded,
            replayed,
        })
    }

    /// The summary's end state against the re-simulated world's.
    fn ended(&mut self, summary_json: &str) -> Option<Divergence> {
        let tick = self.referee.tick();
        let summary: serde_json::Value = match serde_json::from_str(summary_json) {
            Ok(summary) => summary,
            Err(e) => {
                return world(
                    tick,
                    "summary",
                    format!("unreadable ({e})"),
                    "a summary".into(),
                )
            }
        };
        let digest = format!("{:016x}", self.referee.world().state_digest());
        unless_equal(
            tick,
            "summary state_digest",
            summary["state_digest"].as_str(),
            Some(digest.as_str()),
        )
        .or_else(|| unless_equal(tick, "summary ticks", summary["ticks"].as_u64(), Some(tick)))
    }
}
