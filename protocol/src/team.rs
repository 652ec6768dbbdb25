//! The minimal team channel between robots.
//!
//! Think-alike robots need almost no communication: each computes everyone's plan from
//! the same sensation. What they do send is tiny: a hello when they start, and the digest
//! of the plan they computed, so that disagreements between brains can be seen. Messages
//! travel bincode-encoded on a `[u8]` slice service, bounded by
//! [`MAX_TEAM_MESSAGE_BYTES`](crate::limits::MAX_TEAM_MESSAGE_BYTES).

use serde::{Deserialize, Serialize};

use crate::codec::{self, CodecError};
use crate::limits::{MAX_ROBOTS, MAX_TEAM_MESSAGE_BYTES};
use crate::messages::Stamp;
use crate::validate::Rejection;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TeamMessage {
    pub sender: u32,
    pub stamp: Stamp,
    pub body: TeamBody,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum TeamBody {
    /// The sender is up and uses this decision policy.
    Hello { policy: String },
    /// The digest of the plan the sender computed at `stamp.tick`.
    PlanDigest { digest: u64 },
    /// Every robot switches its team objective at `from_tick` (the paper's DP → RS path).
    /// Senders choose `from_tick` far enough ahead that every robot hears it in time.
    SetGoal { goal: TeamGoal, from_tick: u64 },
}

/// The team objective the brain optimizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TeamGoal {
    /// The shortest team completion time.
    Time,
    /// The least total distance driven (energy).
    Energy,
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
        if message.sender as usize >= MAX_ROBOTS {
            return Err(Rejection {
                field: "sender".into(),
                problem: format!("{} is out of range", message.sender),
            });
        }
        if let TeamBody::Hello { policy } = &message.body {
            if policy.len() > 32 {
                return Err(Rejection {
                    field: "policy".into(),
                    problem: "longer than 32 bytes".into(),
                });
            }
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
}
