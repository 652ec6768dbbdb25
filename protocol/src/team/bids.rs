//! What a CBBA robot tells its team each round (`--policy cbba`, the talk-alike baseline).
//!
//! The Consensus-Based Bundle Algorithm (Choi, Brunet, How, 2009) has every robot
//! broadcast, each round, three vectors: the winning bid it knows for every task (`y`),
//! the winner it knows for every task (`z`), and when it last heard from every robot
//! (`s`). Receivers resolve conflicts with the algorithm's update table. These are those
//! vectors, in full, as the algorithm sends them; the tasks are the arena's objects, by id.

use serde::{Deserialize, Serialize};

use crate::limits::{MAX_OBJECTS, MAX_ROBOTS};
use crate::validate::Rejection;

/// The winner of a task nobody has won.
pub const NO_WINNER: u8 = u8::MAX;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bids {
    /// `y`: per object, the winning bid the sender knows (0 for none).
    pub winning_bids: Vec<f32>,
    /// `z`: per object, the winner the sender knows, or [`NO_WINNER`].
    pub winners: Vec<u8>,
    /// `s`: per robot, the tick of the newest information the sender has from it.
    pub heard_at: Vec<u64>,
}

impl Bids {
    /// Checks a decoded round: one bid and one winner per object, at most
    /// [`MAX_OBJECTS`] objects and [`MAX_ROBOTS`] robots, bids finite and not negative,
    /// winners robots of the team, and nobody heard of later than `sent_at`, the tick the
    /// round was sent at (news from the future would outrank every true round).
    pub fn validate(&self, sent_at: u64) -> Result<(), Rejection> {
        let objects = self.winning_bids.len();
        let problem = if objects > MAX_OBJECTS {
            Some((
                "bids.winning_bids",
                format!("{objects} objects, at most {MAX_OBJECTS}"),
            ))
        } else if self.winners.len() != objects {
            Some((
                "bids.winners",
                format!("{} winners for {objects} bids", self.winners.len()),
            ))
        } else if self.heard_at.len() > MAX_ROBOTS {
            Some((
                "bids.heard_at",
                format!("{} robots, at most {MAX_ROBOTS}", self.heard_at.len()),
            ))
        } else if let Some(tick) = self.heard_at.iter().find(|&&t| t > sent_at) {
            Some((
                "bids.heard_at",
                format!("tick {tick} is later than the round's tick {sent_at}"),
            ))
        } else if let Some(bid) = self
            .winning_bids
            .iter()
            .find(|b| !b.is_finite() || **b < 0.0)
        {
            Some(("bids.winning_bids", format!("{bid} is outside [0, ∞)")))
        } else {
            self.winners
                .iter()
                .find(|&&w| w != NO_WINNER && w as usize >= MAX_ROBOTS)
                .map(|w| {
                    (
                        "bids.winners",
                        format!("{w} is not a robot id below {MAX_ROBOTS}"),
                    )
                })
        };
        match problem {
            Some((field, problem)) => Err(Rejection {
                field: field.into(),
                problem,
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_malformed_round_names_what_is_wrong() {
        let good = Bids {
            winning_bids: vec![1.5, 0.0, 2.0, 0.0],
            winners: vec![0, NO_WINNER, 2, NO_WINNER],
            heard_at: vec![7, 6, 5],
        };
        assert!(good.validate(7).is_ok());
        let bad = |f: fn(&mut Bids), sent_at: u64| {
            let mut bids = good.clone();
            f(&mut bids);
            let rejection = bids.validate(sent_at).unwrap_err();
            format!("{}: {}", rejection.field, rejection.problem)
        };
        assert_eq!(
            bad(|b| b.winners.truncate(3), 7),
            "bids.winners: 3 winners for 4 bids"
        );
        assert_eq!(
            bad(|b| b.winning_bids = vec![0.0; MAX_OBJECTS + 1], 7),
            format!(
                "bids.winning_bids: {} objects, at most {MAX_OBJECTS}",
                MAX_OBJECTS + 1
            )
        );
        assert_eq!(
            bad(|b| b.winning_bids[1] = f32::NAN, 7),
            "bids.winning_bids: NaN is outside [0, ∞)"
        );
        assert_eq!(
            bad(|b| b.winning_bids[1] = -1.0, 7),
            "bids.winning_bids: -1 is outside [0, ∞)"
        );
        assert_eq!(
            bad(|b| b.winners[1] = 32, 7),
            "bids.winners: 32 is not a robot id below 32"
        );
        assert_eq!(
            bad(|b| b.heard_at = vec![0; MAX_ROBOTS + 1], 7),
            format!(
                "bids.heard_at: {} robots, at most {MAX_ROBOTS}",
                MAX_ROBOTS + 1
            )
        );
        assert_eq!(
            bad(|b| b.heard_at[1] = u64::MAX, 7),
            "bids.heard_at: tick 18446744073709551615 is later than the round's tick 7"
        );
        assert_eq!(
            bad(|_| {}, 6),
            "bids.heard_at: tick 7 is later than the round's tick 6"
        );
    }
}
