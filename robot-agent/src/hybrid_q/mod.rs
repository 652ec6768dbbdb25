//! The think-alike brain as a robot's policy (`--policy hybrid-q`).
//!
//! Each tick: ES turns the sensation into this robot's view (with object permanence: a
//! missed detection is not an object gone). If there is no plan yet, or
//! the perception is inconsistent with the one the plan was made on ([`triggers`]), the
//! robot starts relearning — by default on a worker thread ([`planner`]), so it keeps
//! executing its current task meanwhile. A plan started at tick t is adopted at tick
//! t + `plan_lag_ticks`, whatever the wall clock says (the robot waits for the worker then
//! if it must). Every robot that saw the same view at t therefore adopts the same plan at
//! the same tick: in lockstep, runs stay deterministic across processes.
//!
//! The robot executes its own task list of the adopted plan ([`steps`]): a collect becomes
//! pick → carry to the deposit → drop, a sweep becomes a push along a path with the plow
//! down, a switch becomes a role switch. It knows the other robots' lists without being
//! told: a collect of an entity that the sweeper gathers objects onto waits, off it and
//! out of the sweeper's way, until the swept objects have arrived and come to rest (as far
//! as the common sensation shows; [`gathering`]), and takes them too ([`picks`]).
//!
//! A switch of the team goal (time ↔ energy, announced for a tick) takes effect at that
//! tick and relearns: the paper's DP → RS path.
//!
//! Under perception noise the robot's [`Consensus`] mode decides what it plans on: its
//! own view (`none`, the paper's), its own view filtered over time (`filter`,
//! `brain::tracking`), or the lead robot's filtered view, sent on the team channel when
//! the leader relearns (`leader`, [`leading`]).

mod gathering;
mod hand_over;
mod leading;
mod picks;
pub mod planner;
mod steps;
mod triggers;
mod work_left;

use std::collections::VecDeque;

use brain::object_memory::ObjectMemory;
use brain::pipeline::BrainConfig;
use brain::regions::team_beyond_the_paper;
use brain::sensation::{noise_rng, sense, View};
use brain::tracking::Tracker;
use geometry::distance;
use protocol::team::{TeamBody, TeamGoal, TeamMessage};
use protocol::{Command, Sensation};
use rand_chacha::ChaCha8Rng;

use crate::consensus::Consensus;
use crate::policy::{Activity, Decision, Intent, Policy};
use crate::settling::Settling;
use crate::task::{self, Progress, Task};

pub use planner::{InlinePlanner, Planner, PlannerKind, Table, ThreadPlanner};

use picks::{choose, pick_radius};
use steps::{expand, share, Step};
use triggers::{sweep_deadline, Adopted};

/// With noise on, the `filter` and `leader` modes watch this many ticks before they plan,
/// from their start and after the world rewinds: the filter has that many detections of
/// every object, and an object missed at the first tick is in the view by then (0.5 s at
/// the default 20 Hz).
pub const WARM_UP_TICKS: u64 = 10;
/// A follower that has heard no leader's view this many ticks after its warm-up plans
/// alone: a leader that died before its first view is declared dead only after a
/// timeout, and in realtime the team moves meanwhile.
pub const LEADER_PATIENCE_TICKS: u64 = 100;

pub struct HybridQ {
    config: BrainConfig,
    plan_lag_ticks: u64,
    noise_rng: ChaCha8Rng,
    memory: ObjectMemory,
    table: Option<Table>,
    /// Where the plans are computed.
    planner: Box<dyn Planner>,
    /// The tick the plan under way is adopted at, while one is.
    adopt_at: Option<u64>,
    adopted: Option<Adopted>,
    previous: Option<View>,
    /// Which objects lie still and which sweepers work, view by view.
    settling: Settling,
    queue: VecDeque<Step>,
    current: Option<Task>,
    /// The rest of the current collect, if one pick cannot take all of its share.
    after_pick: Option<Step>,
    /// The collect the current pick serves, retried if someone else takes its objects.
    collecting: Option<Step>,
    replans: u32,
    /// A goal switch announced for a future tick.
    goal_switch: Option<(TeamGoal, u64)>,
    replan_requested: bool,
    /// Each robot's (alive, incarnation) in the last sensation decided on.
    membership: Vec<(u8, u8)>,
    consensus: Consensus,
    /// The filtered perception (`filter`, `leader`); `memory` serves `none`.
    tracker: Tracker,
    /// Views heard from a leader (`leader`).
    inbox: leading::Inbox,
    /// The tick of the view the newest plan started on.
    plan_tick: Option<u64>,
    /// Whether the newest plan was made alone, on this robot's own view, for want of a
    /// leader's: any leader's view from then on replaces it.
    planned_alone: bool,
    /// The first tick this brain decided (a respawned robot's is late).
    first_tick: Option<u64>,
    /// The tick the team last changed (a robot rejoined): a view perceived before it
    /// was planned for another team, and the others dropped their plans at it.
    team_changed_at: u64,
    /// The goal before the last switch, and the tick the switch took effect: a view
    /// perceived before it is planned for the old goal, as its leader planned it.
    goal_before: Option<(TeamGoal, u64)>,
}

impl HybridQ {
    /// `seed` seeds NP and DP and must be the same for the whole team; the robot's own
    /// noise RNG is derived from it and `robot`. Plans on a worker thread.
    pub fn new(config: BrainConfig, robot: usize, plan_lag_ticks: u64) -> Self {
        Self::with_planner(
            config,
            robot,
            plan_lag_ticks,
            PlannerKind::default().build(),
        )
    }

    /// As [`HybridQ::new`], with plans computed by `planner`.
    pub fn with_planner(
        config: BrainConfig,
        robot: usize,
        plan_lag_ticks: u64,
        planner: Box<dyn Planner>,
    ) -> Self {
        Self {
            plan_lag_ticks,
            noise_rng: noise_rng(config.learning.seed, robot),
            memory: ObjectMemory::new(config.miss_memory_ticks),
            table: Some(Table::default()),
            planner,
            adopt_at: None,
            adopted: None,
            previous: None,
            settling: Settling::default(),
            queue: VecDeque::new(),
            current: None,
            after_pick: None,
            collecting: None,
            replans: 0,
            goal_switch: None,
            replan_requested: false,
            membership: Vec::new(),
            consensus: Consensus::None,
            tracker: Tracker::new(config.noise, config.miss_memory_ticks),
            inbox: leading::Inbox::default(),
            plan_tick: None,
            planned_alone: false,
            first_tick: None,
            team_changed_at: 0,
            goal_before: None,
            config,
        }
    }

    /// The same brain, agreeing with its team by `consensus`.
    pub fn with_consensus(mut self, consensus: Consensus) -> Self {
        debug_assert!(
            consensus != Consensus::Leader || self.plan_lag_ticks >= leading::MIN_PLAN_LAG_TICKS,
            "a follower could not adopt the leader's plan at its tick"
        );
        self.consensus = consensus;
        self
    }

    /// How many plans (first plan and relearnings) this robot has made.
    pub fn plans_made(&self) -> u32 {
        self.replans
    }

    /// Plans anew on `view`, whatever asked for it: a pending request is met.
    fn start_planning(&mut self, view: View) {
        self.replan_requested = false;
        let mut config = self.config.clone();
        if let Some((goal, from_tick)) = self.goal_before {
            if view.tick < from_tick {
                config.goal = goal;
            }
        }
        self.plan_tick = Some(view.tick);
        self.planned_alone = false;
        // A warm table is kept while it is small: by its states (the bound on its memory
        // between plans), and with room under the learner's cap, which would otherwise
        // end the plan's learning after one episode.
        let table = self
            .table
            .take()
            .filter(|t| {
                t.states() <= self.config.max_warm_states
                    && t.pairs() < self.config.learning.max_pairs / 2
            })
            .unwrap_or_default();
        self.adopt_at = Some(view.tick + self.plan_lag_ticks);
        self.planner.start(view, config, table);
        self.replans += 1;
    }

    fn adopt_if_due(&mut self, sensation: &Sensation, seen: &View, me: usize) {
        let due = self
            .adopt_at
            .is_some_and(|adopt_at| sensation.stamp.tick >= adopt_at);
        if !due {
            return;
        }
        self.adopt_at = None;
        let (team, table, planned_on) = self.planner.take().expect("due implies a plan under way");
        self.table = Some(table);
        let start_s = sensation.sim_time_s;
        self.queue = team
            .tasks_of(me)
            .iter()
            .flat_map(|action| expand(action, &team, start_s))
            .collect();
        self.current = None;
        self.after_pick = None;
        self.collecting = None;
        if sensation.robots[me].carrying > 0 {
            // The plan counted on this robot delivering what it holds first.
            self.queue.push_front(Step::Then(Task::Drop));
            self.queue.push_front(Step::Then(Task::CarryToDeposit));
        }
        tracing::debug!(
            robot = me,
            tick = sensation.stamp.tick,
            predicted_s = team.plan.predicted_completion_s,
            "adopted: {:?} (entities' objects: {:?})",
            team.tasks_of(me),
            team.object_ids
        );
        let last_sweep = team.plan.sweeps_done_s.iter().copied().fold(0.0, f64::max);
        self.adopted = Some(Adopted {
            sweeps_due_s: sweep_deadline(start_s, last_sweep),
            takes: work_left::Takes::of(&team),
            team,
            view: planned_on,
            roles_at_adoption: seen.robots.iter().map(|r| r.role).collect(),
            at_time_s: start_s,
        });
    }

    /// A robot that rejoined (alive again, or one incarnation on) changes the team: every
    /// brain drops the plan under way and its learned table and plans anew, from scratch,
    /// at this tick. Its own brain (fresh after a respawn, or stale after a stop) starts
    /// from nothing too, so the team still thinks alike.
    fn follow_membership(&mut self, sensation: &Sensation) {
        let now: Vec<(u8, u8)> = sensation
            .robots()
            .iter()
            .map(|r| (r.alive, r.incarnation))
            .collect();
        let rejoined = self.membership.len() == now.len()
            && self
                .membership
                .iter()
                .zip(&now)
                .any(|(&(was_alive, was), &(alive, is))| {
                    alive == 1 && (was_alive == 0 || was != is)
                });
        if rejoined {
            self.team_changed_at = sensation.stamp.tick;
            self.table = Some(Table::default());
            self.adopt_at = None;
            self.replan_requested = true;
        }
        self.membership = now;
    }

    /// Whether a plan may start: after the filter's warm-up, where there is one (the
    /// tracker has observed this tick's view too).
    fn warmed_up(&self) -> bool {
        !self.consensus.filters()
            || self.config.noise.is_off()
            || self.tracker.observed() > WARM_UP_TICKS
    }

    /// The `leader` mode's turn: follow a leader's view that is due, or, leading, relearn
    /// when the triggers say so and tell the team what on; returns what to say.
    fn lead_or_follow(&mut self, view: &View, sensation: &Sensation, me: usize) -> Vec<TeamBody> {
        let now = sensation.stamp.tick;
        let over = sensation.status().is_over();
        let robots = sensation.robot_count as usize;
        if let Some((tick, compact)) = self.inbox.take_due(now, robots) {
            let newer = self
                .plan_tick
                .is_none_or(|planned| tick > planned || (self.planned_alone && tick >= planned));
            if !over && newer && tick >= self.team_changed_at {
                self.start_planning(leading::expand(&compact, tick, sensation));
                return Vec::new();
            }
        }
        let wants = !over && self.warmed_up() && self.needs_relearning(view, sensation);
        if !wants {
            return Vec::new();
        }
        if leading::leader(sensation) == Some(me) {
            let compact = leading::compact(view);
            self.start_planning(leading::expand(&compact, now, sensation));
            return vec![TeamBody::PlanView { view: compact }];
        }
        let alone = self.adopted.is_none() && self.adopt_at.is_none();
        let first = self.first_tick.unwrap_or(now);
        if alone && now >= first + WARM_UP_TICKS + LEADER_PATIENCE_TICKS {
            tracing::warn!(
                robot = me,
                tick = now,
                "no view from a leader: planning alone"
            );
            self.start_planning(view.clone());
            self.planned_alone = true;
        }
        Vec::new()
    }

    fn needs_relearning(&self, view: &View, sensation: &Sensation) -> bool {
        let Some(adopted) = &self.adopted else {
            return self.adopt_at.is_none(); // no plan yet
        };
        if self.adopt_at.is_some() {
            return false;
        }
        if self.replan_requested {
            return true;
        }
        triggers::inconsistent(
            adopted,
            self.previous.as_ref(),
            view,
            sensation.sim_time_s,
            &self.settling,
            &self.config,
        )
    }

    /// Beyond the paper's sizes, without perception noise and while no plan is under
    /// way, moves a teammate's last collect to a robot done with its list nearer to it
    /// ([`hand_over`]): in the team's copy of the plan, and in this robot's own list if
    /// it gives or takes one.
    fn hand_over_if_due(&mut self, view: &View, sensation: &Sensation, me: usize) {
        let Some(adopted) = &self.adopted else {
            return;
        };
        let team = &adopted.team;
        let at_scale = team_beyond_the_paper(team.entities.len(), team.robot_ids.len());
        let alike = self.config.noise.is_off();
        if self.adopt_at.is_some() || !at_scale || !alike || sensation.status().is_over() {
            return;
        }
        let sweeping = sensation.sim_time_s < adopted.sweeps_due_s;
        let moves = hand_over::due(team, &adopted.takes, view, sweeping);
        for moved in moves {
            tracing::debug!(robot = me, tick = view.tick, ?moved, "handed over");
            if moved.from == me {
                let objects = team_objects(&self.adopted, moved.entity);
                self.give_up(&objects);
            }
            let Some(adopted) = self.adopted.as_mut() else {
                return;
            };
            if moved.to == me {
                let steps = expand(&moved.collect(), &adopted.team, sensation.sim_time_s);
                self.queue.extend(steps);
            }
            hand_over::apply(&mut adopted.team, &moved);
        }
    }

    /// Drops this robot's collects of `objects` alone from its list, and its way to them
    /// if it is on it: a collect it handed over.
    fn give_up(&mut self, objects: &[usize]) {
        self.queue.retain(|step| !step.collects_only(objects));
        let heading_there = matches!(
            &self.current,
            Some(Task::Pick { objects: heading_for }) if heading_for.iter().all(|o| objects.contains(o))
        );
        if heading_there {
            self.current = None;
            self.after_pick = None;
            self.collecting = None;
        }
    }

    fn execute(&mut self, sensation: &Sensation, me: usize) -> Command {
        let pick_radius = pick_radius(&self.config, sensation.info.reach);
        loop {
            if self.current.is_none() {
                if let Some(Step::Collect {
                    members,
                    capacity,
                    wait: Some(gathering),
                }) = self.queue.front_mut()
                {
                    let load = choose(members, *capacity, pick_radius, sensation, me);
                    let full_load = load.len() >= share(members, *capacity, sensation);
                    if !gathering.ready(sensation, full_load) {
                        let target = gathering.waiting_point(sensation);
                        return task::travel(sensation, me, target, 0.0, task::SPARE_NONE);
                    }
                }
                match self.queue.pop_front() {
                    Some(step) => {
                        self.collecting = step.retry();
                        let (task, rest) = step.into_task(sensation, me, pick_radius);
                        self.current = Some(task);
                        self.after_pick = rest;
                    }
                    None => return idle(sensation, me),
                }
            }
            let task = self.current.as_mut().expect("set above");
            let (command, progress) = task::step(task, sensation, me);
            if progress == Progress::Working {
                return command;
            }
            tracing::debug!(
                robot = me,
                tick = sensation.stamp.tick,
                ?progress,
                "task ended: {task:?}"
            );
            let picked = matches!(task, Task::Pick { .. }) && progress == Progress::Done;
            self.current = None;
            let rest = self.after_pick.take();
            let retry = self.collecting.take();
            if progress == Progress::Failed {
                // Another robot took the chosen objects first (two collects of one
                // entity); the collect goes on with what is left of the entity.
                if let Some(retry) = retry.filter(|r| r.any_free(sensation)) {
                    self.queue.push_front(retry);
                }
            }
            if picked {
                // What one pick could not take of this collect is fetched on a next trip.
                if let Some(rest) = rest {
                    self.queue.push_front(rest);
                }
                self.queue.push_front(Step::Then(Task::Drop));
                self.queue.push_front(Step::Then(Task::CarryToDeposit));
            }
        }
    }

    fn activity(&self) -> Activity {
        match &self.current {
            Some(Task::Pick { .. }) => Activity::Fetching,
            Some(Task::CarryToDeposit | Task::Drop) => Activity::Delivering,
            Some(Task::Sweep { .. }) => Activity::Sweeping,
            Some(Task::SwitchRole { .. }) => Activity::Switching,
            Some(Task::GoTo { .. }) => Activity::Fetching,
            None if self.adopted.is_none() => Activity::Planning,
            None => match self.queue.front() {
                Some(Step::Collect { wait: Some(_), .. }) => Activity::WaitingForSweep,
                Some(_) => Activity::Fetching,
                None if self.adopt_at.is_some() => Activity::Planning,
                None => Activity::Idle,
            },
        }
    }
}

impl Policy for HybridQ {
    fn name(&self) -> &'static str {
        "hybrid-q"
    }

    fn decide(&mut self, sensation: &Sensation, me: usize) -> Decision {
        self.first_tick.get_or_insert(sensation.stamp.tick);
        let view = {
            let _span = telemetry::profile::span("perceive");
            let seen = sense(sensation, &self.config.noise, &mut self.noise_rng);
            if self.consensus.filters() {
                self.tracker.observe(seen)
            } else {
                self.memory.recall(seen)
            }
        };
        self.settling.observe(&view, sensation.sim_time_s);
        self.follow_membership(sensation);
        self.adopt_if_due(sensation, &view, me);
        if let Some((goal, from_tick)) = self.goal_switch {
            if sensation.stamp.tick >= from_tick {
                self.goal_before = Some((self.config.goal, from_tick));
                self.config.goal = goal;
                self.goal_switch = None;
                self.replan_requested = true;
            }
        }
        // Without noise every robot perceives the same numbers: the leader has nothing to
        // tell, and the team thinks alike as in the paper.
        let says_views = self.consensus == Consensus::Leader && !self.config.noise.is_off();
        let say = if says_views {
            self.lead_or_follow(&view, sensation, me)
        } else {
            let over = sensation.status().is_over();
            if !over && self.warmed_up() && self.needs_relearning(&view, sensation) {
                self.start_planning(view.clone());
            }
            Vec::new()
        };
        self.hand_over_if_due(&view, sensation, me);
        self.previous = Some(view);
        let command = self.execute(sensation, me);
        Decision {
            command,
            plan_digest: self.adopted.as_ref().map_or(0, |a| a.team.plan.digest),
            say,
        }
    }

    fn world_rewound(&mut self, resumed_at: u64) {
        // The views since the snapshot never happened: no comparison with them. The
        // leader's next view comes after the filter's warm-up, later than `resumed_at`,
        // so a view of `resumed_at` or later in the inbox is one of the run undone.
        self.previous = None;
        self.settling = Settling::default();
        self.tracker.reset();
        self.inbox.forget_from(resumed_at);
        self.plan_tick = None;
        self.replan_requested = true;
    }

    fn hear(&mut self, message: &TeamMessage) {
        if let (Consensus::Leader, TeamBody::PlanView { view }) = (self.consensus, &message.body) {
            self.inbox
                .hear(message.stamp.tick, message.sender, view.clone());
        }
    }

    fn switch_goal(&mut self, goal: TeamGoal, from_tick: u64) {
        self.goal_switch = Some((goal, from_tick));
    }

    fn intent(&self) -> Intent {
        let heading_for = match &self.current {
            Some(Task::Pick { objects }) => objects.clone(),
            _ => Vec::new(),
        };
        let mut claimed = heading_for.clone();
        for step in self.queue.iter().chain(&self.after_pick) {
            claimed.extend(step.claimed());
        }
        claimed.sort_unstable();
        claimed.dedup();
        Intent {
            heading_for,
            claimed,
            plans_made: self.replans,
            activity: self.activity(),
        }
    }

    fn plan_entities(&self) -> Vec<Vec<usize>> {
        self.adopted
            .as_ref()
            .map(|adopted| adopted.team.object_ids.clone())
            .unwrap_or_default()
    }
}

/// The objects a collect of `entity` takes in the adopted plan (none without one).
fn team_objects(adopted: &Option<Adopted>, entity: usize) -> Vec<usize> {
    adopted
        .as_ref()
        .map_or(Vec::new(), |a| a.takes.objects_of(entity).to_vec())
}

fn idle(sensation: &Sensation, me: usize) -> Command {
    let robot = &sensation.robots[me];
    if robot.carrying > 0 {
        let mut carry = Task::CarryToDeposit;
        return match task::step(&mut carry, sensation, me) {
            (_, Progress::Done) => Command::drop_all(me),
            (command, _) => command,
        };
    }
    let info = &sensation.info;
    let sweeper = robot.role == protocol::Role::S as u8;
    let in_the_way = distance(robot.position, info.deposit_center) <= info.deposit_radius;
    if sweeper && !in_the_way {
        // With its plow down, a sweeper driving to its parking spot would push whatever
        // lies on the way; out of the deposit zone it waits where it is.
        return Command::drive(me, [0.0, 0.0]);
    }
    let mut park = Task::GoTo {
        target: task::parking_spot(sensation, me),
        tolerance: 0.1,
    };
    task::step(&mut park, sensation, me).0
}
