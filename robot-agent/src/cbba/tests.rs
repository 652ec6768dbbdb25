//! Teams of CBBA robots exchanging rounds by hand, on a still field.

use super::*;
use crate::fixtures::sensation;
use crate::motion::Vec2;
use protocol::team::NO_WINNER;
use protocol::{Action, Stamp};

/// Robots deciding on one shared, still sensation, in id order each tick; what one says
/// reaches the others at once, as in-process (so later robots hear it within the tick).
struct Team {
    robots: Vec<Cbba>,
    sensation: Sensation,
    seq: Vec<u64>,
}

impl Team {
    fn new(robots: &[(Vec2, Capability)], objects: &[Vec2]) -> Self {
        let config = BrainConfig::default();
        Self {
            robots: (0..robots.len()).map(|r| Cbba::new(&config, r)).collect(),
            sensation: sensation(robots, objects),
            seq: vec![0; robots.len()],
        }
    }

    /// One tick; returns each robot's decision.
    fn tick(&mut self, tick: u64) -> Vec<Decision> {
        self.sensation.stamp.tick = tick;
        self.sensation.sim_time_s = tick as f64 * self.sensation.info.tick_s as f64;
        let mut decisions = Vec::new();
        for me in 0..self.robots.len() {
            let decision = self.robots[me].decide(&self.sensation, me);
            for body in &decision.say {
                let message = TeamMessage {
                    sender: me as u32,
                    seq: self.seq[me],
                    stamp: Stamp {
                        tick,
                        monotonic_ns: 0,
                    },
                    body: body.clone(),
                };
                self.seq[me] += 1;
                let bytes = message.encode().expect("a round fits a team message");
                let message = TeamMessage::decode(&bytes).expect("and is valid");
                for (other, robot) in self.robots.iter_mut().enumerate() {
                    if other != me {
                        robot.hear(&message);
                    }
                }
            }
            decisions.push(decision);
        }
        decisions
    }

    /// Ticks from `from` until a tick in which nobody sends; returns that tick.
    fn run_until_quiet(&mut self, from: u64, ticks: u64) -> Option<u64> {
        (from..from + ticks).find(|&t| self.tick(t).iter().all(|d| d.say.is_empty()))
    }

    fn auction(&self, robot: usize) -> &Auction {
        self.robots[robot].auction.as_ref().expect("decided once")
    }

    /// Every robot holds the same winners, and every task won is in its winner's bundle
    /// and in nobody else's.
    fn assert_agreed(&self) {
        let winners = &self.auction(0).tables.winners;
        for robot in 0..self.robots.len() {
            assert_eq!(
                &self.auction(robot).tables.winners,
                winners,
                "robot {robot}"
            );
        }
        for (j, &winner) in winners.iter().enumerate() {
            let holders: Vec<usize> = (0..self.robots.len())
                .filter(|&r| self.auction(r).bundle.holds(j))
                .collect();
            if winner == NO_WINNER {
                assert!(holders.is_empty(), "task {j} held by {holders:?}");
            } else {
                assert_eq!(holders, vec![winner as usize], "task {j}");
            }
        }
    }

    fn assigned(&self) -> usize {
        let winners = &self.auction(0).tables.winners;
        winners.iter().filter(|&&w| w != NO_WINNER).count()
    }
}

const P1: Capability = Capability::P1;

#[test]
fn two_robots_converge_to_disjoint_winners_and_then_fall_silent() {
    let mut team = Team::new(
        &[([4.0, 5.0], P1), ([6.0, 5.0], P1)],
        &[[2.0, 5.0], [3.0, 6.5], [8.0, 5.0], [7.5, 3.0]],
    );
    let quiet = team.run_until_quiet(1, 10).expect("converges");
    assert!(quiet <= 5, "quiet from tick {quiet}");
    team.assert_agreed();
    assert_eq!(team.assigned(), 4, "six places for four tasks");
    assert_eq!(team.auction(0).tables.winner(0), Some(0), "the near side");
    assert_eq!(team.auction(1).tables.winner(2), Some(1), "the far side");
    for t in quiet + 1..quiet + 6 {
        assert!(team.tick(t).iter().all(|d| d.say.is_empty()), "tick {t}");
    }
    let digests: Vec<u64> = team.tick(quiet + 6).iter().map(|d| d.plan_digest).collect();
    assert_eq!(digests[0], digests[1], "the same winners, the same digest");
}

#[test]
fn three_robots_fill_their_bundles_with_disjoint_tasks() {
    let objects: Vec<Vec2> = (0..10)
        .map(|k| {
            let angle = k as f32 * 0.628;
            [5.0 + 3.5 * angle.cos(), 5.0 + 3.5 * angle.sin()]
        })
        .collect();
    let mut team = Team::new(
        &[([4.0, 4.0], P1), ([6.0, 4.0], P1), ([5.0, 6.0], P1)],
        &objects,
    );
    let quiet = team.run_until_quiet(1, 20).expect("converges");
    assert!(quiet <= 10, "quiet from tick {quiet}");
    team.assert_agreed();
    assert_eq!(team.assigned(), 3 * MAX_BUNDLE);
    for robot in 0..3 {
        assert_eq!(team.auction(robot).bundle.added.len(), MAX_BUNDLE);
    }
    assert!(team.tick(quiet + 1).iter().all(|d| d.say.is_empty()));
}

#[test]
fn a_round_sent_at_this_tick_is_acted_on_only_at_the_next() {
    // Robot 1 (far away) claims the one object with a bid nobody can beat, at tick 3.
    let mut s = sensation(&[([5.0, 5.0], P1), ([9.0, 9.0], P1)], &[[6.0, 5.0]]);
    let mut robot = Cbba::new(&BrainConfig::default(), 0);
    let claim = TeamMessage {
        sender: 1,
        seq: 0,
        stamp: Stamp {
            tick: 3,
            monotonic_ns: 0,
        },
        body: TeamBody::Bids {
            bids: Bids {
                winning_bids: vec![1.0],
                winners: vec![1],
                heard_at: vec![0, 3],
            },
        },
    };
    robot.hear(&claim);
    s.stamp.tick = 3;
    let first = robot.decide(&s, 0);
    assert_eq!(first.say.len(), 1, "it bids, not knowing of the claim yet");
    assert_eq!(robot.auction.as_ref().unwrap().tables.winner(0), Some(0));
    s.stamp.tick = 4;
    let second = robot.decide(&s, 0);
    let auction = robot.auction.as_ref().unwrap();
    assert_eq!(auction.tables.winner(0), Some(1), "outbid at the next tick");
    assert!(auction.bundle.added.is_empty(), "and released");
    assert_eq!(second.say.len(), 1, "it tells the team it changed");
    assert_eq!(auction.tables.heard_at, vec![4, 3]);
}

#[test]
fn fixed_sweepers_do_not_bid_but_follow_the_team() {
    let mut team = Team::new(
        &[([5.0, 5.5], Capability::S), ([4.0, 5.0], P1)],
        &[[2.0, 5.0], [8.0, 8.0]],
    );
    let mut sweeper_said = 0;
    for t in 1..8 {
        let decisions = team.tick(t);
        sweeper_said += decisions[0].say.len();
        assert_eq!(decisions[0].command.action, Action::Move as u8, "it parks");
    }
    assert_eq!(sweeper_said, 0);
    assert!(team.auction(0).bundle.added.is_empty());
    assert_eq!(team.assigned(), 2, "the picker holds both");
    team.assert_agreed();
}

#[test]
fn a_robot_sets_off_once_it_has_held_its_task_for_two_rounds() {
    let mut team = Team::new(&[([5.0, 5.0], P1)], &[[8.0, 5.0]]);
    team.tick(1);
    let intent = team.robots[0].intent();
    assert_eq!(intent.claimed, vec![0]);
    assert!(intent.heading_for.is_empty(), "won at this round only");
    assert_eq!(intent.activity, Activity::Planning);
    let command = team.tick(2)[0].command;
    assert_eq!(team.robots[0].intent().heading_for, vec![0]);
    assert!(command.velocity[0] > 0.0, "towards the object");
}

#[test]
fn a_robot_answers_a_later_round_that_holds_stale_news() {
    let mut team = Team::new(&[([4.0, 5.0], P1), ([6.0, 5.0], P1)], &[[2.0, 5.0]]);
    let quiet = team.run_until_quiet(1, 10).expect("converges");
    assert_eq!(team.auction(0).tables.winner(0), Some(0));
    // A round of robot 1's, sent after robot 0's last one, that says nobody wins the task.
    let mut stale = team.auction(1).tables.to_bids();
    stale.winners[0] = NO_WINNER;
    stale.winning_bids[0] = 0.0;
    stale.heard_at[1] = quiet;
    team.robots[0].hear(&TeamMessage {
        sender: 1,
        seq: 99,
        stamp: Stamp {
            tick: quiet,
            monotonic_ns: 0,
        },
        body: TeamBody::Bids { bids: stale },
    });
    let decisions = team.tick(quiet + 1);
    assert_eq!(
        team.auction(0).tables.winner(0),
        Some(0),
        "Table 1 leaves it"
    );
    assert_eq!(decisions[0].say.len(), 1, "and robot 0 says so");
    assert!(decisions[1].say.is_empty(), "robot 1 knew already");
    assert!(team.tick(quiet + 2).iter().all(|d| d.say.is_empty()));
}

#[test]
fn a_picked_task_leaves_every_table_without_a_word() {
    let mut team = Team::new(
        &[([4.0, 5.0], P1), ([6.0, 5.0], P1)],
        &[[2.0, 5.0], [8.0, 5.0], [8.5, 6.0], [1.5, 6.0]],
    );
    let quiet = team.run_until_quiet(1, 10).expect("converges");
    let winner = team.auction(0).tables.winner(0).expect("won");
    team.sensation.objects[0].state = protocol::ObjectState::Carried as u8;
    team.sensation.objects[0].carrier = winner as u8;
    team.sensation.robots[winner].carrying = 1;
    let decisions = team.tick(quiet + 1);
    assert!(
        decisions.iter().all(|d| d.say.is_empty()),
        "everyone sees it, and nothing is left to bid for"
    );
    for robot in 0..2 {
        assert_eq!(team.auction(robot).tables.winner(0), None);
        assert!(!team.auction(robot).bundle.holds(0));
    }
    team.assert_agreed();
}

#[test]
fn after_the_world_rewinds_a_robot_starts_afresh_and_sends_two_rounds() {
    let mut team = Team::new(&[([5.0, 5.0], P1)], &[[8.0, 5.0]]);
    assert_eq!(team.tick(1)[0].say.len(), 1);
    assert!(
        team.tick(2)[0].say.is_empty(),
        "alone, it has nothing more to say"
    );
    team.robots[0].world_rewound(1);
    assert_eq!(team.tick(1)[0].say.len(), 1, "a fresh bid");
    assert_eq!(
        team.tick(2)[0].say.len(),
        1,
        "the same round again, in case it was lost"
    );
    assert!(team.tick(3)[0].say.is_empty());
}
