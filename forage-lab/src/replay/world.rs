//! The world's half of a replay (`--world`): a fresh referee of the header's setup, fed
//! what the recorded world met (commands with their identity verdicts, team messages,
//! deaths, rejoins, steps), must publish the recorded sensations, reach the recorded
//! verdicts and state digests, and announce what it announced.

use protocol::recording::{Frame, Header, SensationRecord, Verdict};
use world_server::recording::WorldSetup;
use world_server::referee::Referee;

use super::{Checked, Divergence, ReplayError};

struct Replay<'a> {
    referee: Referee,
    /// Whether the current tick's announcement was recorded.
    announced: bool,
    checked: &'a mut Checked,
}

/// Re-simulates the world of a recording; the first divergence, if any.
pub fn replay(
    header: &Header,
    frames: impl Iterator<Item = Result<Frame, ReplayError>>,
    checked: &mut Checked,
) -> Result<Option<Divergence>, ReplayError> {
    let setup = WorldSetup::from_header(header).map_err(|e| format!("the header's world: {e}"))?;
    let mut replay = Replay {
        referee: setup.referee(false),
        announced: false,
        checked,
    };
    for frame in frames {
        if let Some(divergence) = replay.frame(frame?)? {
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

impl Replay<'_> {
    fn frame(&mut self, frame: Frame) -> Result<Option<Divergence>, ReplayError> {
        let tick = self.referee.tick();
        Ok(match frame {
            Frame::Announced(recorded) => {
                self.announced = true;
                let replayed = self.referee.announcement();
                (replayed.as_ref() != Some(&recorded))
                    .then(|| {
                        world(
                            tick,
                            "announcement",
                            format!("{recorded:?}"),
                            format!("{replayed:?}"),
                        )
                    })
                    .flatten()
            }
            Frame::Sensation(recorded) => self.sensation(&recorded),
            Frame::Command {
                channel,
                command,
                verdict,
                ..
            } => self.command(channel as usize, &command, &verdict),
            Frame::Team { message, .. } => {
                self.referee.record_team(vec![message]);
                None
            }
            Frame::Died { robot, reason, .. } => {
                self.referee.declare_dead(robot as usize, &reason);
                None
            }
            Frame::Rejoined { robot, .. } => {
                self.referee.rejoin(robot as usize);
                None
            }
            Frame::TimedOut { .. } => {
                self.referee.time_out();
                None
            }
            Frame::Stepped {
                tick: recorded_tick,
                state_digest,
            } => {
                if recorded_tick != tick {
                    return Ok(world(
                        tick,
                        "stepped tick",
                        recorded_tick.to_string(),
                        tick.to_string(),
                    ));
                }
                self.referee.step();
                self.announced = false;
                self.checked.world_steps += 1;
                let digest = self.referee.world().state_digest();
                (digest != state_digest)
                    .then(|| {
                        world(
                            tick,
                            "state digest",
                            format!("{state_digest:016x}"),
                            format!("{digest:016x}"),
                        )
                    })
                    .flatten()
            }
            Frame::Restarted { tick: at, epoch } => {
                if at != tick {
                    return Err(format!(
                        "the world restarted at tick {at} (epoch {epoch}) from a snapshot of an \
                         earlier tick: --world cannot re-simulate across that (the brains' \
                         replay can)"
                    ));
                }
                // Resumed where it stopped (in-process): as a snapshot round trip does.
                let snapshot = self.referee.snapshot().map_err(|e| e.to_string())?;
                self.referee = Referee::resume(&snapshot).map_err(|e| e.to_string())?;
                None
            }
            Frame::Ended { .. } => None,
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
        // The identity check is the shell's (secrets are never recorded): its verdict stands.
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
        let recorded = match verdict {
            Verdict::Admitted => "admitted".to_owned(),
            Verdict::Rejected { reason, .. } => format!("rejected ({reason})"),
        };
        (recorded != replayed).then(|| Divergence {
            tick,
            robot: Some(robot),
            field: "verdict".into(),
            recorded,
            replayed,
        })
    }
}
