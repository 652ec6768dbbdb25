//! CBBA's consensus phase (Choi, Brunet & How 2009, section IV-B, Table 1): what robot i
//! does with the winning bids `y`, winners `z` and timestamps `s` of a robot k it hears.
//!
//! For every task j, Table 1 picks one of three actions from who k thinks wins j (k
//! itself, i, a third robot m, or nobody) and who i thinks wins it: *update* (take k's
//! bid and winner), *reset* (nobody wins j) or *leave* (keep i's own). Where the two
//! disagree about a third robot's bid, the timestamps say whose information from that
//! robot is newer. Then i's timestamps are brought forward (eq. 5). Pure: no IO, no clock.

use protocol::team::{Bids, NO_WINNER};

/// What one robot knows of the auction: CBBA's `y_i`, `z_i` and `s_i`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tables {
    /// `y`: per task (object id), the highest bid known, 0 for none.
    pub winning_bids: Vec<f32>,
    /// `z`: per task, the robot known to win it, [`NO_WINNER`] for none.
    pub winners: Vec<u8>,
    /// `s`: per robot, the tick of the newest information from it.
    pub heard_at: Vec<u64>,
}

impl Tables {
    /// Nobody wins anything and nobody has been heard from.
    pub fn new(tasks: usize, robots: usize) -> Self {
        Self {
            winning_bids: vec![0.0; tasks],
            winners: vec![NO_WINNER; tasks],
            heard_at: vec![0; robots],
        }
    }

    pub fn tasks(&self) -> usize {
        self.winners.len()
    }

    /// Who wins task `j`, if anyone.
    pub fn winner(&self, j: usize) -> Option<usize> {
        winner_of(self.winners[j])
    }

    /// Task `j` won by `robot` with `bid`.
    pub fn set(&mut self, j: usize, robot: usize, bid: f32) {
        self.winning_bids[j] = bid;
        self.winners[j] = robot as u8;
    }

    /// Nobody wins task `j`.
    pub fn reset(&mut self, j: usize) {
        self.winning_bids[j] = 0.0;
        self.winners[j] = NO_WINNER;
    }

    /// This round as the robot sends it: the three vectors in full.
    pub fn to_bids(&self) -> Bids {
        Bids {
            winning_bids: self.winning_bids.clone(),
            winners: self.winners.clone(),
            heard_at: self.heard_at.clone(),
        }
    }

    /// Whether `bids` is a round of this auction: one entry per task and per robot, and
    /// winners among the robots. Anything else is another arena's, and is not acted on.
    pub fn fits(&self, bids: &Bids) -> bool {
        let robots = self.heard_at.len();
        bids.winning_bids.len() == self.tasks()
            && bids.winners.len() == self.tasks()
            && bids.heard_at.len() == robots
            && bids
                .winners
                .iter()
                .all(|&w| w == NO_WINNER || (w as usize) < robots)
    }
}

fn winner_of(code: u8) -> Option<usize> {
    (code != NO_WINNER).then_some(code as usize)
}

/// Table 1's three actions of the receiver on one task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Take the sender's bid and winner.
    Update,
    /// Nobody wins the task.
    Reset,
    /// Keep the receiver's own bid and winner.
    Leave,
}

/// Whether bid `a` of robot `by` beats bid `b` of robot `of` (or of nobody): the higher
/// bid wins, a tie goes to the lower robot id, so that every robot resolves it alike.
pub fn outbids(a: f32, by: usize, b: f32, of: Option<usize>) -> bool {
    a > b || (a == b && of.is_none_or(|other| by < other))
}

/// A winner as the receiver i sees it, relative to itself and the sender k.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Who {
    Receiver,
    Sender,
    Other(usize),
    Nobody,
}

/// One side's belief about one task: its winner and winning bid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Belief {
    pub winner: Option<usize>,
    pub bid: f32,
}

/// Receiver `me`'s action on one task, hearing `sender` (Table 1, row by row). `theirs`
/// and `their_heard` are the sender's belief and timestamps, `mine` and `my_heard` the
/// receiver's, before this message.
pub fn action(
    me: usize,
    sender: usize,
    theirs: Belief,
    mine: Belief,
    their_heard: &[u64],
    my_heard: &[u64],
) -> Action {
    use Action::{Leave, Reset, Update};
    let who = |winner: Option<usize>| match winner {
        None => Who::Nobody,
        Some(r) if r == me => Who::Receiver,
        Some(r) if r == sender => Who::Sender,
        Some(r) => Who::Other(r),
    };
    // The sender's information from robot m is newer than the receiver's (s_km > s_im).
    let newer = |m: usize| their_heard[m] > my_heard[m];
    let older = |m: usize| their_heard[m] < my_heard[m];
    let their_bid_wins = |of: Option<usize>| {
        theirs
            .winner
            .is_some_and(|by| outbids(theirs.bid, by, mine.bid, of))
    };
    let update_if = |condition: bool| if condition { Update } else { Leave };
    match (who(theirs.winner), who(mine.winner)) {
        // k thinks k wins j.
        (Who::Sender, Who::Receiver) => update_if(their_bid_wins(Some(me))),
        (Who::Sender, Who::Sender) => Update,
        (Who::Sender, Who::Other(m)) => update_if(newer(m) || their_bid_wins(Some(m))),
        (Who::Sender, Who::Nobody) => Update,
        // k thinks i wins j.
        (Who::Receiver, Who::Receiver) => Leave,
        (Who::Receiver, Who::Sender) => Reset,
        (Who::Receiver, Who::Other(m)) => {
            if newer(m) {
                Reset
            } else {
                Leave
            }
        }
        (Who::Receiver, Who::Nobody) => Leave,
        // k thinks a third robot m wins j.
        (Who::Other(m), Who::Receiver) => update_if(newer(m) && their_bid_wins(Some(me))),
        (Who::Other(m), Who::Sender) => {
            if newer(m) {
                Update
            } else {
                Reset
            }
        }
        (Who::Other(m), Who::Other(n)) if m == n => update_if(newer(m)),
        (Who::Other(m), Who::Other(n)) => {
            if newer(m) && (newer(n) || their_bid_wins(Some(n))) {
                Update
            } else if newer(n) && older(m) {
                Reset
            } else {
                Leave
            }
        }
        (Who::Other(m), Who::Nobody) => update_if(newer(m)),
        // k thinks nobody wins j.
        (Who::Nobody, Who::Receiver) => Leave,
        (Who::Nobody, Who::Sender) => Update,
        (Who::Nobody, Who::Other(m)) => update_if(newer(m)),
        (Who::Nobody, Who::Nobody) => Leave,
    }
}

/// Applies `sender`'s round, stamped `tick`, to receiver `me`'s tables: Table 1 on every
/// task with the timestamps as they were before this message, then the timestamps (eq. 5:
/// `s_ik` is the message's tick, the others the newer of the two). Returns whether `y` or
/// `z` changed. The caller has checked the round [`Tables::fits`].
pub fn receive(tables: &mut Tables, me: usize, sender: usize, tick: u64, bids: &Bids) -> bool {
    let mut changed = false;
    for j in 0..tables.tasks() {
        let theirs = Belief {
            winner: winner_of(bids.winners[j]),
            bid: bids.winning_bids[j],
        };
        let mine = Belief {
            winner: tables.winner(j),
            bid: tables.winning_bids[j],
        };
        let after = match action(me, sender, theirs, mine, &bids.heard_at, &tables.heard_at) {
            Action::Update => theirs,
            Action::Reset => Belief {
                winner: None,
                bid: 0.0,
            },
            Action::Leave => mine,
        };
        if after != mine {
            changed = true;
            tables.winning_bids[j] = after.bid;
            tables.winners[j] = after.winner.map_or(NO_WINNER, |w| w as u8);
        }
    }
    for (m, heard) in tables.heard_at.iter_mut().enumerate() {
        if m == sender {
            *heard = (*heard).max(tick);
        } else if m != me {
            *heard = (*heard).max(bids.heard_at[m]);
        }
    }
    changed
}

/// Whether two rounds disagree on any task's winner or winning bid.
pub fn disagree(a: &Bids, b: &Bids) -> bool {
    a.winners != b.winners || a.winning_bids != b.winning_bids
}

#[cfg(test)]
mod tests {
    use super::*;

    fn belief(winner: Option<usize>, bid: f32) -> Belief {
        Belief { winner, bid }
    }

    const SAME: [u64; 4] = [5, 5, 5, 5];

    #[test]
    fn a_higher_bid_of_the_sender_updates_and_a_lower_one_is_left() {
        // i = 0 wins j with 0.5; k = 1 says it wins j.
        let mine = belief(Some(0), 0.5);
        let higher = belief(Some(1), 0.6);
        let lower = belief(Some(1), 0.4);
        assert_eq!(action(0, 1, higher, mine, &SAME, &SAME), Action::Update);
        assert_eq!(action(0, 1, lower, mine, &SAME, &SAME), Action::Leave);
        // A tie goes to the lower id: robot 0 keeps it against 1, robot 2 loses it to 1.
        let tie = belief(Some(1), 0.5);
        assert_eq!(action(0, 1, tie, mine, &SAME, &SAME), Action::Leave);
        assert_eq!(
            action(2, 1, tie, belief(Some(2), 0.5), &SAME, &SAME),
            Action::Update
        );
    }

    #[test]
    fn a_sender_that_no_longer_wins_resets_the_task() {
        // i thinks k wins j; k says nobody does (it released j): update to nobody.
        let mine = belief(Some(1), 0.5);
        assert_eq!(
            action(0, 1, belief(None, 0.0), mine, &SAME, &SAME),
            Action::Update
        );
        // k says i wins j, i thinks k does: nobody knows, reset.
        assert_eq!(
            action(0, 1, belief(Some(0), 0.5), mine, &SAME, &SAME),
            Action::Reset
        );
    }

    #[test]
    fn stale_information_about_a_third_robot_is_left() {
        // i thinks 2 wins j; k says 3 wins it with a higher bid, but k's news from 3 is
        // older than i's and its news from 2 no newer: leave.
        let mine = belief(Some(2), 0.5);
        let theirs = belief(Some(3), 0.9);
        let their_heard = [5, 5, 4, 3];
        let my_heard = [5, 5, 4, 6];
        assert_eq!(
            action(0, 1, theirs, mine, &their_heard, &my_heard),
            Action::Leave
        );
        // With k's news from 3 newer, its higher bid wins.
        let fresh = [5, 5, 4, 7];
        assert_eq!(
            action(0, 1, theirs, mine, &fresh, &my_heard),
            Action::Update
        );
        // k's news from 2 is newer, from 3 older: neither can be trusted, reset.
        let mixed = [5, 5, 6, 3];
        assert_eq!(action(0, 1, theirs, mine, &mixed, &my_heard), Action::Reset);
        // Both think 2 wins: only newer news from 2 updates.
        let same_winner = belief(Some(2), 0.7);
        assert_eq!(
            action(0, 1, same_winner, mine, &their_heard, &my_heard),
            Action::Leave
        );
        assert_eq!(
            action(0, 1, same_winner, mine, &[5, 5, 9, 3], &my_heard),
            Action::Update
        );
    }

    #[test]
    fn receiving_updates_the_tables_and_the_timestamps() {
        let mut tables = Tables::new(2, 3);
        tables.set(0, 0, 0.5);
        tables.heard_at = [7, 2, 4].to_vec();
        let bids = Bids {
            winning_bids: vec![0.6, 0.3],
            winners: vec![1, 1],
            heard_at: vec![6, 9, 8],
        };
        assert!(tables.fits(&bids));
        assert!(receive(&mut tables, 0, 1, 10, &bids));
        assert_eq!(tables.winners, vec![1, 1]);
        assert_eq!(tables.winning_bids, vec![0.6, 0.3]);
        assert_eq!(
            tables.heard_at,
            vec![7, 10, 8],
            "s_ik = the tick, else the max"
        );
        assert!(!receive(&mut tables, 0, 1, 11, &bids), "nothing new");
    }

    #[test]
    fn rounds_of_another_arena_do_not_fit() {
        let tables = Tables::new(2, 3);
        let mut bids = tables.to_bids();
        assert!(tables.fits(&bids));
        bids.winners[0] = 3;
        assert!(!tables.fits(&bids), "robot 3 is not in the team");
        bids.winners[0] = NO_WINNER;
        bids.heard_at.pop();
        assert!(!tables.fits(&bids));
    }
}
