//! The minimal team channel between robots.
//!
//! Think-alike robots need almost no communication: each computes everyone's plan from
//! the same sensation. What they do send is tiny: a hello when they start, and the digest
//! of the plan they computed, so that disagreements between brains can be seen. Under
//! perception noise the `leader` consensus mode adds the lead robot's view at each plan
//! ([`view`]); the talk-alike baseline, CBBA, sends its bid vectors every round
//! ([`bids`]). Every message is counted, by type, in the world's summary. Messages
//! travel bincode-encoded on a `[u8]` slice service, bounded by
//! [`MAX_TEAM_MESSAGE_BYTES`](crate::limits::MAX_TEAM_MESSAGE_BYTES).
//!
//! The world-server speaks on the channel too, as [`WORLD_SENDER`]: it announces goal
//! switches ([`TeamBody::SetGoal`]), and only it may. Every sender numbers its messages
//! (`seq`, from 0), so that a receiver sees the messages it lost when the channel
//! overwrote its oldest (the channel's buffers overflow safely, dropping the oldest).
//! The channel is not authenticated: any process of the namespace can publish on it.

pub mod bids;
pub mod view;

use serde::{Deserialize, Serialize};

pub use bids::{Bids, NO_WINNER};
pub use view::{CompactView, ViewObject, ViewRobot};

use crate::codec::{self, CodecError};
use crate::limits::{MAX_ROBOTS, MAX_TEAM_MESSAGE_BYTES};
use crate::messages::Stamp;
use crate::validate::Rejection;

/// The sender id of the world-server on the team channel (robots are 0..MAX_ROBOTS).
pub const WORLD_SENDER: u32 = u32::MAX;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamMessage {
    /// A robot id, or [`WORLD_SENDER`].
    pub sender: u32,
    /// The sender's count of the messages it sent before this one: a gap in a sender's
    /// sequence is messages lost on the way.
    pub seq: u64,
    pub stamp: Stamp,
    pub body: TeamBody,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TeamBody {
    /// The sender is up and uses this decision policy.
    Hello { policy: String },
    /// The digest of the plan the sender computed at `stamp.tick`.
    PlanDigest { digest: u64 },
    /// Every robot switches its team objective at `from_tick` (the paper's DP → RS path).
    /// Only the world sends it ([`WORLD_SENDER`]), ahead of `from_tick` so that every
    /// robot hears it in time; one heard when `from_tick` is already past is dropped.
    SetGoal { goal: TeamGoal, from_tick: u64 },
    /// The lead robot plans on this view, perceived at `stamp.tick`, and so does every
    /// robot that hears it (consensus mode `leader`).
    PlanView { view: CompactView },
    /// One CBBA round of the sender (`--policy cbba`).
    Bids { bids: Bids },
}

impl TeamBody {
    /// The message type's name, as the summary counts bytes by type.
    pub fn kind(&self) -> &'static str {
        match self {
            TeamBody::Hello { .. } => "hello",
            TeamBody::PlanDigest { .. } => "plan_digest",
            TeamBody::SetGoal { .. } => "set_goal",
            TeamBody::PlanView { .. } => "plan_view",
            TeamBody::Bids { .. } => "bids",
        }
    }
}

/// The team objective the brain optimizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TeamGoal {
    /// The shortest team completion time.
    Time,
    /// The least total distance driven (energy).
    Energy,
}

impl TeamGoal {
    /// The name used on command lines and in summaries.
    pub fn label(self) -> &'static str {
        match self {
            TeamGoal::Time => "time",
            TeamGoal::Energy => "energy",
        }
    }

    pub fn from_label(label: &str) -> Option<Self> {
        [TeamGoal::Time, TeamGoal::Energy]
            .into_iter()
            .find(|g| g.label() == label)
    }
}

impl TeamMessage {
    pub fn encode(&self) -> Result<Vec<u8>, CodecError> {
        codec::encode::<_, MAX_TEAM_MESSAGE_BYTES>(self)
    }

    /// Decodes and validates a received team message.
    pub fn decode(bytes: &[u8]) -> Result<Self, Rejection> {
        let message: Self =
            codec::decode::<_, MAX_TEAM_MESSAGE_BYTES>(bytes).map_err(|e| Rejection {
                field: "team message".into(),
                problem: e.to_string(),
            })?;
        let from_world = message.sender == WORLD_SENDER;
        if message.sender as usize >= MAX_ROBOTS && !from_world {
            return Err(Rejection {
                field: "sender".into(),
                problem: format!("{} is out of range", message.sender),
            });
        }
        let world_body = matches!(message.body, TeamBody::SetGoal { .. });
        if from_world != world_body {
            return Err(Rejection {
                field: "sender".into(),
                problem: if from_world {
                    "the world sends only goal switches".into()
                } else {
                    format!("robot {} may not switch the team goal", message.sender)
                },
            });
        }
        match &message.body {
            TeamBody::Hello { policy } if policy.len() > 32 => {
                return Err(Rejection {
                    field: "policy".into(),
                    problem: "longer than 32 bytes".into(),
                });
            }
            TeamBody::PlanView { view } => view.validate()?,
            TeamBody::Bids { bids } => bids.validate(message.stamp.tick)?,
            _ => {}
        }
        Ok(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_bad_senders_are_rejected() {
        let message = TeamMessage {
            sender: 2,
            seq: 7,
            stamp: Stamp {
                tick: 10,
                monotonic_ns: 5,
            },
            body: TeamBody::PlanDigest { digest: 0xfeed },
        };
        let bytes = message.encode().unwrap();
        assert!(bytes.len() <= MAX_TEAM_MESSAGE_BYTES);
        assert_eq!(TeamMessage::decode(&bytes).unwrap(), message);

        let spoofed = TeamMessage {
            sender: 9999,
            ..message
        };
        let rejection = TeamMessage::decode(&spoofed.encode().unwrap()).unwrap_err();
        assert_eq!(rejection.field, "sender");
        assert_eq!(
            TeamMessage::decode(&[0xff; 3]).unwrap_err().field,
            "team message"
        );
    }

    #[test]
    fn only_the_world_switches_the_goal_and_it_says_nothing_else() {
        let goal = TeamBody::SetGoal {
            goal: TeamGoal::Energy,
            from_tick: 40,
        };
        let message = |sender, body| TeamMessage {
            sender,
            seq: 0,
            stamp: Stamp::default(),
            body,
        };
        let from_world = message(WORLD_SENDER, goal.clone());
        assert_eq!(
            TeamMessage::decode(&from_world.encode().unwrap()).unwrap(),
            from_world
        );
        let from_robot = message(1, goal);
        let rejection = TeamMessage::decode(&from_robot.encode().unwrap()).unwrap_err();
        assert!(rejection.problem.contains("may not switch"), "{rejection}");
        let world_digest = message(WORLD_SENDER, TeamBody::PlanDigest { digest: 1 });
        let rejection = TeamMessage::decode(&world_digest.encode().unwrap()).unwrap_err();
        assert!(
            rejection.problem.contains("only goal switches"),
            "{rejection}"
        );
        assert_eq!(TeamGoal::from_label("energy"), Some(TeamGoal::Energy));
        assert_eq!(
            TeamGoal::from_label(TeamGoal::Time.label()),
            Some(TeamGoal::Time)
        );
        assert_eq!(TeamGoal::from_label("speed"), None);
    }
}
