//! The talk-alike baseline (`--policy cbba`): the Consensus-Based Bundle Algorithm of
//! Choi, Brunet & How, "Consensus-Based Decentralized Auctions for Robust Task
//! Allocation", IEEE T-RO 25(4), 2009.
//!
//! Where think-alike robots compute everyone's plan from a common perception, CBBA robots
//! agree on one by talking: each bids for tasks on its own (noisy) view and the team
//! resolves conflicts by exchanging its bid vectors. The tasks are the free objects. Each
//! tick is one CBBA round:
//!
//! 1. apply the rounds heard from the others that were sent at an earlier tick (a round
//!    sent at this tick waits: in lockstep every robot has heard it by the next), in
//!    sender id order, then tick order: Table 1 ([`consensus`]);
//! 2. forget tasks that left the auction (picked or deposited) and wins of robots that
//!    died: the sensation shows both to everyone, so nobody needs telling;
//! 3. release the tasks it was outbid for and rebuild its bundle ([`bundle`]);
//! 4. send its round (`TeamBody::Bids`: `y`, `z`, `s` in full, every object of the arena:
//!    about 5 bytes per object and 1–5 per robot, 112 bytes in the default arena) if its `y` or `z` differ from the round it last sent, if a round it heard changed
//!    them, or if a round sent after its own last one disagrees with them (the sender
//!    holds stale news, and silence would never correct it). Otherwise it stays silent:
//!    canonical CBBA repeats rounds until they converge, and once they have, a round
//!    tells nobody anything. Changes that the sensation shows everyone (step 2) are not
//!    news either.
//!
//! Robots that cannot pick (fixed sweepers) neither bid nor send; they still listen, so
//! their winners and plan digest follow the team's. Bids are made on the robot's noisy
//! view (`brain::sensation::sense` with object memory); execution (driving, picking)
//! follows the true sensation, as greedy does: a robot goes for the first task of its
//! path once it has won it for [`HOLD_ROUNDS`] rounds, delivers what it holds first,
//! and parks when it has nothing to do. The plan digest is that of its winners `z`, so
//! that the team's plan agreement is measured as for the brain.

mod bundle;
mod consensus;

use brain::object_memory::ObjectMemory;
use brain::pipeline::BrainConfig;
use brain::sensation::{noise_rng, sense, NoiseModel, View};
use protocol::team::{Bids, TeamBody, TeamMessage};
use protocol::{Capability, Role, Sensation};
use rand_chacha::ChaCha8Rng;

use crate::greedy::{command_for, picking_capacity, Claim};
use crate::policy::{Activity, Decision, Intent, Policy};
use crate::task::is_free;

use bundle::{Bundle, Point, RobotState, TripModel};
pub use bundle::{DISCOUNT_PER_S, MAX_BUNDLE};
use consensus::{disagree, receive, Tables};

/// Rounds a robot must have won the first task of its path before it goes for it. Two:
/// a task won at round t is still won at t + 1 only if no round sent at t outbid it, so
/// two robots that claim a task at once do not both set off for it. It costs one tick:
/// setting off at once (1) measures the same on the default scenario, seeds 1–5.
pub const HOLD_ROUNDS: u64 = 2;

/// The first tick a robot bids and sends a round at. At tick 0 a teammate's process may
/// still be starting, with no subscriber to hear a round yet; the world publishes tick 1
/// only once every robot has answered tick 0, so from then on every robot listens.
pub const FIRST_ROUND_TICK: u64 = 1;

pub struct Cbba {
    noise: NoiseModel,
    rng: ChaCha8Rng,
    memory: ObjectMemory,
    /// Sized for the arena at the first decision.
    auction: Option<Auction>,
    /// Rounds heard and not yet acted on.
    inbox: Vec<Heard>,
    /// Rounds still to be sent whatever they say, after the world rewound.
    resync_rounds: u64,
    /// Rounds in which this robot's bundle changed, reported as plans made.
    bundles_changed: u32,
    intent: Intent,
}

/// A round heard from another robot.
#[derive(Debug, Clone)]
struct Heard {
    sender: usize,
    tick: u64,
    seq: u64,
    bids: Bids,
}

/// One robot's side of the auction.
#[derive(Debug, Clone)]
struct Auction {
    tables: Tables,
    bundle: Bundle,
    /// The round this robot last sent, as the others hold it, and its tick.
    sent: Bids,
    sent_at: Option<u64>,
    /// Per task, the tick since which this robot has won it without a break.
    held_since: Vec<Option<u64>>,
    /// Per task, where this robot last perceived it (kept while it is out of view).
    positions: Vec<Option<Point>>,
}

impl Cbba {
    /// Robot `robot`'s policy; its noise RNG is seeded as the brain's is.
    pub fn new(config: &BrainConfig, robot: usize) -> Self {
        Self {
            noise: config.noise,
            rng: noise_rng(config.learning.seed, robot),
            memory: ObjectMemory::new(config.miss_memory_ticks),
            auction: None,
            inbox: Vec::new(),
            resync_rounds: 0,
            bundles_changed: 0,
            intent: Intent::default(),
        }
    }

    /// The rounds that may be acted on at `tick` (sent before it), in sender id order,
    /// then tick order; later ones stay in the inbox.
    fn due(&mut self, tick: u64) -> Vec<Heard> {
        let (mut due, later): (Vec<Heard>, Vec<Heard>) =
            self.inbox.drain(..).partition(|h| h.tick < tick);
        self.inbox = later;
        due.sort_by_key(|h| (h.sender, h.tick, h.seq));
        due
    }

    /// The auction for this arena, new if there is none yet (or the arena changed).
    fn auction_for(&mut self, sensation: &Sensation) -> &mut Auction {
        let (tasks, robots) = (
            sensation.object_count as usize,
            sensation.robot_count as usize,
        );
        let fits = self
            .auction
            .as_ref()
            .is_some_and(|a| a.tables.tasks() == tasks && a.tables.heard_at.len() == robots);
        if !fits {
            self.auction = Some(Auction::new(tasks, robots));
        }
        self.auction.as_mut().expect("just made")
    }
}

impl Auction {
    fn new(tasks: usize, robots: usize) -> Self {
        let tables = Tables::new(tasks, robots);
        Self {
            sent: tables.to_bids(),
            tables,
            bundle: Bundle::default(),
            sent_at: None,
            held_since: vec![None; tasks],
            positions: vec![None; tasks],
        }
    }

    fn locate(&mut self, view: &View) {
        for object in &view.objects {
            self.positions[object.id] = Some(object.position);
        }
    }

    /// Steps 1 and 2: the rounds heard, then what everyone sees. Returns whether the
    /// rounds changed this robot's `y` or `z` on a task still open.
    fn listen(&mut self, heard: &[Heard], sensation: &Sensation, me: usize) -> bool {
        let mut before = self.tables.to_bids();
        for h in heard {
            let teammate = h.sender != me && h.sender < self.tables.heard_at.len();
            if teammate && self.tables.fits(&h.bids) {
                receive(&mut self.tables, me, h.sender, h.tick, &h.bids);
            }
        }
        for j in 0..self.tables.tasks() {
            if closed(sensation, self.tables.winner(j), j)
                || stray(&self.bundle, me, &self.tables, j)
            {
                self.bundle.forget(j);
                self.tables.reset(j);
            }
        }
        settle(&mut before, sensation);
        settle(&mut self.sent, sensation);
        disagree(&before, &self.tables.to_bids())
    }

    /// Step 3: releases what it was outbid for and rebuilds its bundle on its view.
    /// Returns whether the bundle changed.
    fn bid(&mut self, view: &View, sensation: &Sensation, me: usize) -> bool {
        let released = self.bundle.release_outbid(&mut self.tables, me);
        let model = TripModel::for_world(&sensation.info);
        let start = model.start(&robot_state(view, me), sensation.sim_time_s);
        let candidates: Vec<usize> = view
            .objects
            .iter()
            .map(|o| o.id)
            .filter(|&j| is_free(sensation, j))
            .collect();
        let added = self.bundle.build(
            &mut self.tables,
            me,
            &model,
            start,
            &candidates,
            &self.positions,
        );
        released || added
    }

    fn note_holds(&mut self, me: usize, tick: u64) {
        for (j, since) in self.held_since.iter_mut().enumerate() {
            if self.tables.winner(j) == Some(me) {
                since.get_or_insert(tick);
            } else {
                *since = None;
            }
        }
    }

    /// Step 4: this round, if it tells the team something (see the module's send rule),
    /// or if `must_send` (the rounds heard changed `y` or `z`, or a resync is due).
    fn round_to_send(
        &mut self,
        heard: &[Heard],
        must_send: bool,
        sensation: &Sensation,
        me: usize,
    ) -> Option<Bids> {
        let tick = sensation.stamp.tick;
        self.tables.heard_at[me] = tick;
        let now = self.tables.to_bids();
        let stale_sender = heard
            .iter()
            .filter(|h| self.sent_at.is_none_or(|at| h.tick > at) && self.tables.fits(&h.bids))
            .any(|h| {
                let mut theirs = h.bids.clone();
                settle(&mut theirs, sensation);
                disagree(&theirs, &now)
            });
        let changed = disagree(&self.sent, &now);
        if !(changed || must_send || stale_sender) {
            return None;
        }
        self.sent = now.clone();
        self.sent_at = Some(tick);
        Some(now)
    }

    /// The task to go for: the first of its path won for [`HOLD_ROUNDS`] rounds.
    fn target(&self, sensation: &Sensation, tick: u64) -> Option<usize> {
        self.bundle.path.iter().copied().find(|&j| {
            is_free(sensation, j)
                && self.held_since[j].is_some_and(|since| tick >= since + (HOLD_ROUNDS - 1))
        })
    }
}

/// Whether task `j`, won by `winner`, left the auction as everyone sees it: the object is
/// no longer free, or its winner died.
fn closed(sensation: &Sensation, winner: Option<usize>, j: usize) -> bool {
    !is_free(sensation, j) || winner.is_some_and(|w| sensation.robots[w].alive == 0)
}

/// A win of this robot's for a task outside its bundle (none should be): a stale belief.
fn stray(bundle: &Bundle, me: usize, tables: &Tables, j: usize) -> bool {
    tables.winner(j) == Some(me) && !bundle.holds(j)
}

/// A round as everyone holds it after step 2: closed tasks reset.
fn settle(bids: &mut Bids, sensation: &Sensation) {
    for j in 0..bids.winners.len() {
        let winner =
            (bids.winners[j] != protocol::team::NO_WINNER).then_some(bids.winners[j] as usize);
        let gone = winner.is_some_and(|w| w >= sensation.robot_count as usize);
        if gone || closed(sensation, winner, j) {
            bids.winners[j] = protocol::team::NO_WINNER;
            bids.winning_bids[j] = 0.0;
        }
    }
}

/// Robot `me` as its view shows it, for the start of its path.
fn robot_state(view: &View, me: usize) -> RobotState {
    let robot = &view.robots[me];
    RobotState {
        position: robot.position,
        busy_s: robot.busy_s,
        carrying: robot.carrying > 0,
        must_switch: robot.capability == Capability::SweepOrPick1 && robot.role == Role::S,
    }
}

fn digest(winners: &[u8]) -> u64 {
    protocol::digest::of_words(winners.iter().map(|&w| w as u64))
}

impl Policy for Cbba {
    fn name(&self) -> &'static str {
        "cbba"
    }

    fn decide(&mut self, sensation: &Sensation, me: usize) -> Decision {
        let tick = sensation.stamp.tick;
        let view = self
            .memory
            .recall(sense(sensation, &self.noise, &mut self.rng));
        let heard = self.due(tick);
        let over = sensation.status().is_over();
        let bidder = !over && tick >= FIRST_ROUND_TICK && picking_capacity(sensation, me) > 0;
        let resync = std::mem::replace(&mut self.resync_rounds, 0);
        let auction = self.auction_for(sensation);
        auction.locate(&view);
        let heard_changed = auction.listen(&heard, sensation, me);
        let bundle_changed = bidder && auction.bid(&view, sensation, me);
        auction.note_holds(me, tick);
        let say = if bidder {
            auction.round_to_send(&heard, heard_changed || resync > 0, sensation, me)
        } else {
            None
        };
        let target = auction.target(sensation, tick);
        let claim = target.map(|j| Claim { objects: vec![j] });
        let command = command_for(sensation, me, claim.as_ref());
        let plan_digest = digest(&auction.tables.winners);
        let claimed = auction.bundle.added.clone();
        let waiting = !auction.bundle.path.is_empty();
        self.resync_rounds = resync.saturating_sub(1);
        self.bundles_changed += bundle_changed as u32;
        self.intent = intent(
            sensation,
            me,
            target,
            claimed,
            waiting,
            self.bundles_changed,
        );
        Decision {
            command,
            plan_digest,
            say: say
                .into_iter()
                .map(|bids| TeamBody::Bids { bids })
                .collect(),
        }
    }

    fn hear(&mut self, message: &TeamMessage) {
        if let TeamBody::Bids { bids } = &message.body {
            self.inbox.push(Heard {
                sender: message.sender as usize,
                tick: message.stamp.tick,
                seq: message.seq,
                bids: bids.clone(),
            });
        }
    }

    /// The world went back in time: rounds and wins refer to ticks that will come again,
    /// and rounds heard would pass for newer than those to come. Every robot is told at
    /// once and starts the auction afresh. A round sent in the first tick after the rewind
    /// may reach a robot that has yet to learn of it, and be cleared with the old ones, so
    /// the first [`HOLD_ROUNDS`] rounds are sent whatever they say.
    fn world_rewound(&mut self, _resumed_at: u64) {
        self.auction = None;
        self.inbox.clear();
        self.resync_rounds = HOLD_ROUNDS;
    }

    fn intent(&self) -> Intent {
        self.intent.clone()
    }
}

/// What robot `me` is doing, for the experiments' conduct accounts.
fn intent(
    sensation: &Sensation,
    me: usize,
    target: Option<usize>,
    claimed: Vec<usize>,
    waiting: bool,
    plans_made: u32,
) -> Intent {
    let robot = &sensation.robots[me];
    let carrying = robot.carrying > 0;
    let activity = if carrying {
        Activity::Delivering
    } else if robot.role != robot.target_role {
        Activity::Switching
    } else if target.is_some() {
        Activity::Fetching
    } else if waiting {
        Activity::Planning
    } else {
        Activity::Idle
    };
    Intent {
        heading_for: target.filter(|_| !carrying).into_iter().collect(),
        claimed,
        plans_made,
        activity,
    }
}

#[cfg(test)]
mod tests;
