//! The think-alike brain as a robot's policy (`--policy hybrid-q`).
//!
//! Each tick: ES turns the sensation into this robot's view (with object permanence: a
//! missed detection is not an object gone). If there is no plan yet, or
//! the perception is inconsistent with the one the plan was made on, the robot starts
//! relearning — on a worker thread, so it keeps executing its current task meanwhile.
//! A plan started at tick t is adopted at tick t + `plan_lag_ticks`, whatever the wall
//! clock says (the robot waits for the worker then if it must). Every robot that saw the
//! same view at t therefore adopts the same plan at the same tick: in lockstep, runs stay
//! deterministic across processes.
//!
//! The robot executes its own task list of the adopted plan: a collect becomes pick →
//! carry to the deposit → drop, a sweep becomes a push along a path with the plow down,
//! a switch becomes a role switch. It knows the other robots' lists without being told:
//! a collect of an entity that the sweeper gathers objects onto waits, off it and out of
//! the sweeper's way, until the swept objects have arrived and come to rest (as far as the
//! common sensation shows), and takes them too.
//!
//! A switch of the team goal (time ↔ energy, announced for a tick) takes effect at that
//! tick and relearns: the paper's DP → RS path.
//!
//! Relearning triggers: an object missing, appearing, or displaced beyond the tolerance
//! from where the plan saw it (compared with the plan's view, so that slow pushes add up)
//! and out of its entity (farther than the pick radius plus the tolerance from the
//! entity's centre: a nudge within its entity changes nothing the plan relies on; objects
//! the plan itself sweeps are exempt while its sweeps run), a swept pile that came to
//! rest off its target (pushed, still for a second, no sweeper at work near it, and
//! either not where the plan puts it, or the objects gathered there too scattered for
//! the picks the plan counts on: a sweep that did not land), a robot that died, a role
//! changed other than planned, and a plan overdue by half its predicted time plus 10 s
//! with objects still out. All of these are read off the common sensation, so
//! think-alike robots trigger together.

use std::collections::VecDeque;
use std::thread::JoinHandle;

use brain::hybrid_state::{Role, StateKey};
use brain::model::{distance, Goal, PlanAction};
use brain::object_memory::ObjectMemory;
use brain::pipeline::{perceive_and_plan, BrainConfig, TeamPlan};
use brain::q_learning::QTable;
use brain::relearn::{inconsistencies, Inconsistency};
use brain::sensation::{sense, wire_role, View};
use protocol::{Command, ObjectState, Sensation};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::motion::{to_f32, to_f64};
use crate::policy::{Activity, Decision, Intent, Policy};
use crate::settling::{Settling, AT_REST_S, STILL_WITHIN};
use crate::task::{self, Progress, Task};

type Table = QTable<StateKey, PlanAction>;

struct Pending {
    adopt_at: u64,
    worker: JoinHandle<(TeamPlan, Table, View)>,
}

struct Adopted {
    team: TeamPlan,
    view: View,
    at_time_s: f64,
    /// Until then, the objects the plan sweeps may be anywhere on their way.
    sweeps_due_s: f64,
}

/// When a sweep predicted to end `done_s` after a plan adopted at `start_s` is overdue:
/// half as long again, plus 5 s. Collects wait for a swept entity until then, and swept
/// objects are exempt from the displacement trigger until then.
fn sweep_deadline(start_s: f64, done_s: f64) -> f64 {
    start_s + done_s * 1.5 + 5.0
}

pub struct HybridQ {
    config: BrainConfig,
    plan_lag_ticks: u64,
    noise_rng: ChaCha8Rng,
    memory: ObjectMemory,
    table: Option<Table>,
    pending: Option<Pending>,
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
    goal_switch: Option<(Goal, u64)>,
    replan_requested: bool,
}

impl HybridQ {
    /// `seed` seeds NP and DP and must be the same for the whole team; the robot's own
    /// noise RNG is derived from it and `robot`.
    pub fn new(config: BrainConfig, robot: usize, plan_lag_ticks: u64) -> Self {
        let noise_seed =
            config.learning.seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(robot as u64 + 1));
        Self {
            plan_lag_ticks,
            noise_rng: ChaCha8Rng::seed_from_u64(noise_seed),
            memory: ObjectMemory::new(config.miss_memory_ticks),
            table: Some(Table::default()),
            pending: None,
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
            config,
        }
    }

    /// How many plans (first plan and relearnings) this robot has made.
    pub fn plans_made(&self) -> u32 {
        self.replans
    }

    fn start_planning(&mut self, view: View) {
        let config = self.config.clone();
        let mut table = self
            .table
            .take()
            .filter(|t| t.states() <= self.config.max_warm_states)
            .unwrap_or_default();
        let adopt_at = view.tick + self.plan_lag_ticks;
        let worker = std::thread::spawn(move || {
            let team = perceive_and_plan(&view, &config, &mut table);
            (team, table, view)
        });
        self.pending = Some(Pending { adopt_at, worker });
        self.replans += 1;
    }

    fn adopt_if_due(&mut self, sensation: &Sensation, me: usize) {
        let due = self
            .pending
            .as_ref()
            .is_some_and(|p| sensation.stamp.tick >= p.adopt_at);
        if !due {
            return;
        }
        let pending = self.pending.take().expect("due implies pending");
        let (team, table, view) = pending.worker.join().expect("the planner does not panic");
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
            team,
            view,
            at_time_s: start_s,
        });
    }

    fn needs_relearning(&self, view: &View, sensation: &Sensation) -> bool {
        let Some(adopted) = &self.adopted else {
            return self.pending.is_none(); // no plan yet
        };
        if self.pending.is_some() {
            return false;
        }
        if self.replan_requested {
            return true;
        }
        let planned_roles = planned_roles(&adopted.team, view);
        let tolerance = self.config.relearn_tolerance;
        let sweeping = sensation.sim_time_s < adopted.sweeps_due_s;
        let swept = if sweeping {
            swept_objects(&adopted.team)
        } else {
            Vec::new()
        };
        let slack = self.config.pick_radius_factor * view.info.reach as f64 + tolerance;
        let drifted = inconsistencies(&adopted.view, view, &planned_roles, tolerance)
            .into_iter()
            .any(|i| match i {
                Inconsistency::Displaced { object, .. } => {
                    !swept.contains(&object)
                        && !where_the_plan_puts_it(&adopted.team, view, object, slack)
                }
                _ => true,
            });
        let landed_off = self.landed_off(&adopted.team, view, sensation.sim_time_s, slack);
        let changed = self.previous.as_ref().is_some_and(|previous| {
            inconsistencies(previous, view, &planned_roles, f64::INFINITY)
                .iter()
                .any(|i| !matches!(i, Inconsistency::Displaced { .. }))
        });
        let predicted = adopted.team.plan.predicted_completion_s;
        let overdue = sensation.sim_time_s - adopted.at_time_s > predicted * 1.5 + 10.0;
        let overdue = overdue && !view.objects.is_empty();
        if drifted || landed_off || changed || overdue {
            tracing::debug!(
                tick = view.tick,
                drifted,
                landed_off,
                changed,
                overdue,
                "relearning: {:?}",
                inconsistencies(&adopted.view, view, &planned_roles, tolerance)
            );
        }
        drifted || landed_off || changed || overdue
    }

    /// Whether a pile the plan sweeps has come to rest where the plan does not put it, or
    /// the objects swept onto an entity lie too scattered for the picks the plan counts
    /// on: a sweep that did not land. Replanning then lets the team sweep again or fetch
    /// the objects as they lie, instead of making each collect pick what it finds.
    fn landed_off(&self, team: &TeamPlan, view: &View, now: f64, slack: f64) -> bool {
        let seen = |object: usize| {
            view.objects
                .iter()
                .find(|o| o.id == object)
                .map(|o| o.position)
        };
        let settled = |object: usize, origin: [f64; 2]| {
            seen(object).is_some_and(|p| {
                distance(p, origin) > PUSHED_BEYOND as f64
                    && self.settling.at_rest(object, now)
                    && !self.settling.sweeper_at_work_near(p, SWEEPER_CLEAR as f64)
            })
        };
        let sweeps = plan_sweeps(team);
        let strayed = sweeps.iter().any(|&(from, _)| {
            let origin = team.entities[from].center;
            team.object_ids[from]
                .iter()
                .any(|&o| settled(o, origin) && !where_the_plan_puts_it(team, view, o, slack))
        });
        let radius = self.pick_radius_of(view.info.reach);
        let scattered = sweeps
            .iter()
            .map(|&(_, to)| to)
            .filter(|&to| !sweeps.iter().any(|&(from, _)| from == to))
            .any(|to| {
                let swept = swept_into(team, to);
                let free: Vec<[f32; 2]> = swept
                    .iter()
                    .map(|&(o, _)| o)
                    .chain(team.object_ids[to].iter().copied())
                    .filter_map(|o| seen(o).map(to_f32))
                    .collect();
                let all_landed = swept
                    .iter()
                    .filter(|&&(o, _)| seen(o).is_some())
                    .all(|&(o, origin)| settled(o, to_f64(origin)));
                all_landed && !swept.is_empty() && !in_full_picks(&free, radius)
            });
        strayed || scattered
    }

    /// NP's pick radius in this world: what one pick takes, m.
    fn pick_radius(&self, sensation: &Sensation) -> f32 {
        self.pick_radius_of(sensation.info.reach)
    }

    fn pick_radius_of(&self, reach: f32) -> f32 {
        reach * self.config.pick_radius_factor as f32
    }

    fn execute(&mut self, sensation: &Sensation, me: usize) -> Command {
        let pick_radius = self.pick_radius(sensation);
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
}

impl Policy for HybridQ {
    fn name(&self) -> &'static str {
        "hybrid-q"
    }

    fn decide(&mut self, sensation: &Sensation, me: usize) -> Decision {
        let view = self
            .memory
            .recall(sense(sensation, &self.config.noise, &mut self.noise_rng));
        self.settling.observe(&view, sensation.sim_time_s);
        self.adopt_if_due(sensation, me);
        if let Some((goal, from_tick)) = self.goal_switch {
            if sensation.stamp.tick >= from_tick {
                self.config.goal = goal;
                self.goal_switch = None;
                self.replan_requested = true;
            }
        }
        if self.needs_relearning(&view, sensation) && !sensation.status().is_over() {
            self.replan_requested = false;
            self.start_planning(view.clone());
        }
        self.previous = Some(view);
        let command = self.execute(sensation, me);
        Decision {
            command,
            plan_digest: self.adopted.as_ref().map_or(0, |a| a.team.plan.digest),
        }
    }

    fn switch_goal(&mut self, goal: Goal, from_tick: u64) {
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
}

impl HybridQ {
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
                None if self.pending.is_some() => Activity::Planning,
                None => Activity::Idle,
            },
        }
    }
}

/// Each robot's expected role: the plan's, for robots in it; as seen, for the rest.
fn planned_roles(team: &TeamPlan, view: &View) -> Vec<Role> {
    view.robots
        .iter()
        .map(|r| {
            team.robot_ids
                .iter()
                .position(|&id| id == r.id)
                .map_or(r.role, |slot| team.plan.roles[slot])
        })
        .collect()
}

/// Whether `object` lies within `slack` of the centre of an entity the plan puts it in:
/// the one it was perceived in, or one its sweeps push it onto. The plan is about
/// entities, so a nudge inside its entity changes nothing the plan relies on (the pick
/// goes to where the object is), and a pile that a sweep landed on its target is where
/// the plan wants it.
fn where_the_plan_puts_it(team: &TeamPlan, view: &View, object: usize, slack: f64) -> bool {
    let Some(position) = view
        .objects
        .iter()
        .find(|o| o.id == object)
        .map(|o| o.position)
    else {
        return false;
    };
    let Some(mut entity) = team.object_ids.iter().position(|ids| ids.contains(&object)) else {
        return false;
    };
    let sweeps = plan_sweeps(team);
    // Follow the object along its sweeps (each entity is swept away at most once).
    for _ in 0..=sweeps.len() {
        if distance(team.entities[entity].center, position) <= slack {
            return true;
        }
        match sweeps.iter().find(|(from, _)| *from == entity) {
            Some(&(_, to)) => entity = to,
            None => return false,
        }
    }
    false
}

/// The plan's sweeps, as (from, to) entity pairs.
fn plan_sweeps(team: &TeamPlan) -> Vec<(usize, usize)> {
    team.plan
        .tasks
        .iter()
        .flatten()
        .filter_map(|a| match *a {
            PlanAction::Sweep { from, to } => Some((from, to)),
            _ => None,
        })
        .collect()
}

/// The objects a sweep of the plan moves, while the sweeps run: those pushed, and those
/// of the entity they are pushed onto, which the arriving pile nudges.
fn swept_objects(team: &TeamPlan) -> Vec<usize> {
    plan_sweeps(team)
        .into_iter()
        .flat_map(|(from, to)| team.object_ids[from].iter().chain(&team.object_ids[to]))
        .copied()
        .collect()
}

/// One entry of the robot's list: a task, or a collect whose objects are chosen when it
/// starts (the entity's free members nearest the robot, up to the role's capacity).
enum Step {
    Collect {
        members: Vec<usize>,
        capacity: usize,
        wait: Option<Gathering>,
    },
    Then(Task),
}

/// A collect of an entity that the plan sweeps other objects onto waits for them: until
/// the swept objects still free have come to rest, and either one pick would take a full
/// load, or all swept ones were pushed and no sweeper is at work near them (a pile that
/// landed off the centre is as gathered as it will get); or until the deadline. Objects
/// NP saw apart may lie just beyond one pick before any sweep: near is not enough.
struct Gathering {
    center: [f32; 2],
    swept: Vec<usize>,
    /// Where each swept object lay when planned: the centre of its entity.
    origins: Vec<[f32; 2]>,
    deadline_s: f64,
    /// The swept objects' positions at the previous check, and since when none moved.
    last: Vec<[f32; 2]>,
    still_since_s: Option<f64>,
}

/// A swept object farther than this from where it was planned has been pushed, m.
const PUSHED_BEYOND: f32 = 0.3;
/// How far from the entity a collect waits for its sweeps, m.
const WAIT_OFF_ENTITY: f32 = 1.0;
/// A pushed pile with no sweeper at work this close is left alone by the sweepers, m.
const SWEEPER_CLEAR: f32 = 1.0;
/// A sweeper moving faster than this is at work, m/s.
const SWEEPER_AT_WORK: f32 = 0.05;

impl Gathering {
    fn new(center: [f32; 2], swept: Vec<usize>, origins: Vec<[f32; 2]>, deadline_s: f64) -> Self {
        Self {
            center,
            swept,
            origins,
            deadline_s,
            last: Vec::new(),
            still_since_s: None,
        }
    }

    /// `full_load`: whether one pick would now take the collect's full share.
    fn ready(&mut self, sensation: &Sensation, full_load: bool) -> bool {
        use crate::motion::distance as planar;
        let now = sensation.sim_time_s;
        let free: Vec<(usize, [f32; 2])> = self
            .swept
            .iter()
            .enumerate()
            .filter(|&(_, &o)| is_free(sensation, o))
            .map(|(i, &o)| (i, sensation.objects[o].position))
            .collect();
        let positions: Vec<[f32; 2]> = free.iter().map(|&(_, p)| p).collect();
        let moved = positions.len() != self.last.len()
            || positions
                .iter()
                .zip(&self.last)
                .any(|(p, q)| planar(*p, *q) >= STILL_WITHIN as f32);
        self.last = positions;
        if moved {
            self.still_since_s = None;
        } else {
            self.still_since_s.get_or_insert(now);
        }
        if now >= self.deadline_s {
            return true;
        }
        // Only a pile at rest: the pick chooses its objects where they lie when the
        // collect starts, and a pile still sliding in would leave its target out.
        let at_rest = self
            .still_since_s
            .is_some_and(|since| now - since >= AT_REST_S);
        if !at_rest {
            return false;
        }
        let pushed = free
            .iter()
            .all(|&(i, p)| planar(p, self.origins[i]) > PUSHED_BEYOND);
        // An idle sweeper may wait beside the pile it pushed last; only one at work counts.
        let sweeper_near = sensation.robots().iter().any(|r| {
            r.alive == 1
                && r.role == protocol::Role::S as u8
                && crate::motion::length(r.velocity) > SWEEPER_AT_WORK
                && free
                    .iter()
                    .any(|&(_, p)| planar(p, r.position) <= SWEEPER_CLEAR)
        });
        full_load || (pushed && !sweeper_near)
    }

    /// Wait a little off the entity, on the side away from the piles swept onto it: the
    /// sweeper lines up behind each pile and pushes it towards the entity, so the deposit's
    /// side may lie right on its way (a sweeper then shoves the waiting picker instead of
    /// the pile).
    fn waiting_point(&self, sensation: &Sensation) -> [f32; 2] {
        use crate::motion::{add, along, scale, sub, unit};
        let info = &sensation.info;
        let towards_piles = self
            .origins
            .iter()
            .fold([0.0, 0.0], |sum, &o| add(sum, unit(sub(o, self.center))));
        let away = if crate::motion::length(towards_piles) > 0.1 {
            scale(unit(towards_piles), -1.0)
        } else {
            // Piles on all sides: wait beside the first one's way.
            let first = unit(sub(self.origins[0], self.center));
            [-first[1], first[0]]
        };
        let point = along(self.center, away, WAIT_OFF_ENTITY);
        let margin = info.robot_radius + 0.1;
        [
            point[0].clamp(margin, info.arena[0] - margin),
            point[1].clamp(margin, info.arena[1] - margin),
        ]
    }
}

impl Step {
    /// The task this step starts now, and for a collect whose share one pick cannot take
    /// (its objects lie too far apart), the collect of the rest.
    fn into_task(self, sensation: &Sensation, me: usize, pick_radius: f32) -> (Task, Option<Step>) {
        match self {
            Step::Then(task) => (task, None),
            Step::Collect {
                members, capacity, ..
            } => {
                let objects = choose(&members, capacity, pick_radius, sensation, me);
                let share = share(&members, capacity, sensation);
                let rest = (objects.len() < share && !objects.is_empty()).then(|| Step::Collect {
                    members: members
                        .iter()
                        .copied()
                        .filter(|o| !objects.contains(o))
                        .collect(),
                    capacity: share - objects.len(),
                    wait: None,
                });
                (Task::Pick { objects }, rest)
            }
        }
    }

    /// The same collect, without its wait, to retry after a failed pick.
    fn retry(&self) -> Option<Step> {
        match self {
            Step::Collect {
                members, capacity, ..
            } => Some(Step::Collect {
                members: members.clone(),
                capacity: *capacity,
                wait: None,
            }),
            Step::Then(_) => None,
        }
    }

    fn any_free(&self, sensation: &Sensation) -> bool {
        self.claimed().iter().any(|&o| is_free(sensation, o))
    }

    fn claimed(&self) -> &[usize] {
        match self {
            Step::Collect { members, .. } => members,
            Step::Then(_) => &[],
        }
    }
}

/// How many of a collect's free members its robot takes: its capacity, or what is left.
fn share(members: &[usize], capacity: usize, sensation: &Sensation) -> usize {
    let free = members.iter().filter(|&&o| is_free(sensation, o)).count();
    capacity.max(1).min(free)
}

fn is_free(sensation: &Sensation, object: usize) -> bool {
    object < sensation.object_count as usize
        && sensation.objects[object].state == ObjectState::Free as u8
}

/// A plan action as the robot's steps. A collect's carry and drop follow its pick only
/// if the pick succeeds (see `execute`).
fn expand(action: &PlanAction, team: &TeamPlan, start_s: f64) -> Vec<Step> {
    match *action {
        PlanAction::Switch { to } => vec![Step::Then(Task::SwitchRole {
            role: wire_role(to),
        })],
        PlanAction::Collect { entity, role } => {
            let (swept, origins): (Vec<usize>, Vec<[f32; 2]>) =
                swept_into(team, entity).into_iter().unzip();
            let members = team.object_ids[entity]
                .iter()
                .chain(&swept)
                .copied()
                .collect();
            let wait = (!swept.is_empty()).then(|| {
                Gathering::new(
                    to_f32(team.entities[entity].center),
                    swept,
                    origins,
                    sweep_deadline(start_s, team.plan.sweeps_done_s[entity]),
                )
            });
            vec![Step::Collect {
                members,
                capacity: role.capacity() as usize,
                wait,
            }]
        }
        PlanAction::Sweep { from, to } => vec![Step::Then(Task::sweep(
            to_f32(team.entities[from].center),
            to_f32(team.entities[to].center),
        ))],
    }
}

/// Every object the plan's sweeps bring onto `entity`, directly or along a chain of
/// sweeps (a pile swept onto a pile that is swept on), each with the centre of the
/// entity it was planned in.
fn swept_into(team: &TeamPlan, entity: usize) -> Vec<(usize, [f32; 2])> {
    let sweeps = plan_sweeps(team);
    let mut found = Vec::new();
    let mut frontier = vec![entity];
    let mut seen = vec![entity];
    while let Some(onto) = frontier.pop() {
        for &(from, _) in sweeps.iter().filter(|&&(_, to)| to == onto) {
            if seen.contains(&from) {
                continue;
            }
            seen.push(from);
            frontier.push(from);
            let origin = to_f32(team.entities[from].center);
            found.extend(team.object_ids[from].iter().map(|&o| (o, origin)));
        }
    }
    found
}

/// Whether objects lying at `p` can go in picks of two (the largest capacity) as the
/// plan counts on: ⌈n / 2⌉ picks, each [`one_pick`]. Checked for up to four objects;
/// more are let be.
fn in_full_picks(p: &[[f32; 2]], radius: f32) -> bool {
    let fits = |points: &[[f32; 2]]| one_pick(points, radius);
    match p.len() {
        0 | 1 => true,
        2 => fits(p),
        3 => (0..3).any(|i| fits(&[p[(i + 1) % 3], p[(i + 2) % 3]])),
        4 => [(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2)]
            .iter()
            .any(|&(a, b, c, d)| fits(&[p[a], p[b]]) && fits(&[p[c], p[d]])),
        _ => true,
    }
}

/// The free members nearest the robot that one pick can take together, up to
/// `capacity`: starting from the nearest, each next-nearest joins if every chosen object
/// still lies within NP's pick radius of their centroid, where the pick
/// stops; so a pair NP saw as one entity is one trip, as the plan assumed.
fn choose(
    members: &[usize],
    capacity: usize,
    pick_radius: f32,
    sensation: &Sensation,
    me: usize,
) -> Vec<usize> {
    use crate::motion::distance as planar;
    let here = sensation.robots[me].position;
    let mut free: Vec<(f32, usize)> = members
        .iter()
        .filter(|&&o| is_free(sensation, o))
        .map(|&o| (planar(here, sensation.objects[o].position), o))
        .collect();
    free.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let position = |o: usize| sensation.objects[o].position;
    let mut chosen: Vec<usize> = Vec::new();
    for (_, o) in free {
        if chosen.len() >= capacity.max(1) {
            break;
        }
        let mut trial = chosen.clone();
        trial.push(o);
        let points: Vec<[f32; 2]> = trial.iter().map(|&t| position(t)).collect();
        if one_pick(&points, pick_radius) {
            chosen = trial;
        }
    }
    chosen
}

/// Whether one pick takes every point: all lie within NP's pick radius of their
/// centroid, where the pick stops.
fn one_pick(points: &[[f32; 2]], pick_radius: f32) -> bool {
    let centre = task::centroid(points);
    points
        .iter()
        .all(|&p| crate::motion::distance(p, centre) <= pick_radius)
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
    let in_the_way =
        crate::motion::distance(robot.position, info.deposit_center) <= info.deposit_radius;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use protocol::Capability;

    /// Objects 0 and 1 lie 0.58 m apart: near each other, but beyond one pick (NP's pick
    /// radius is 0.28 m, so one pick spans 0.56 m). The plan sweeps 1 onto 0.
    fn a_pair_just_beyond_one_pick() -> (Sensation, Gathering) {
        let s = sensation(
            &[([2.0, 8.0], Capability::P2), ([9.0, 9.0], Capability::S)],
            &[[7.0, 8.0], [7.58, 8.0]],
        );
        let gathering = Gathering::new([7.0, 8.0], vec![1], vec![[7.58, 8.0]], 100.0);
        (s, gathering)
    }

    fn full_load(s: &Sensation) -> bool {
        let members = [0, 1];
        choose(&members, 2, 0.28, s, 0).len() >= share(&members, 2, s)
    }

    /// Checks readiness over `seconds` of an unchanging world, tick by tick.
    fn ready_after(gathering: &mut Gathering, s: &mut Sensation, seconds: f64) -> bool {
        let mut ready = false;
        for _ in 0..(seconds / 0.05) as usize {
            s.sim_time_s += 0.05;
            ready = gathering.ready(s, full_load(s));
        }
        ready
    }

    #[test]
    fn a_collect_waits_for_a_sweep_onto_objects_just_beyond_one_pick() {
        let (mut s, mut gathering) = a_pair_just_beyond_one_pick();
        assert!(!full_load(&s));
        assert!(
            !ready_after(&mut gathering, &mut s, 5.0),
            "near is not one pick: the sweep has yet to come"
        );
        // The sweep lands: the pair now fits one pick, and is ready once at rest.
        s.objects[1].position = [7.1, 8.0];
        assert!(!gathering.ready(&s, full_load(&s)), "just moved");
        assert!(ready_after(&mut gathering, &mut s, 1.5));
    }

    #[test]
    fn a_pile_pushed_off_its_target_is_ready_once_no_sweeper_works_near_it() {
        let (mut s, mut gathering) = a_pair_just_beyond_one_pick();
        // Pushed, but landed beside the target, and the sweeper stopped next to it.
        s.objects[1].position = [7.3, 8.6];
        s.robots[1].position = [7.3, 8.3];
        assert!(ready_after(&mut gathering, &mut s, 1.5), "an idle sweeper");
        s.robots[1].velocity = [0.3, 0.0];
        assert!(
            !ready_after(&mut gathering, &mut s, 1.5),
            "a sweeper at work"
        );
    }

    /// The brain's plan for a P2 and an S in a 20 m field, with two objects 0.58 m
    /// apart far from the deposit, and the plan's sweep (from, to) as object ids.
    fn a_planned_sweep() -> (TeamPlan, Sensation, (usize, usize)) {
        let mut s = sensation(
            &[([2.0, 2.5], Capability::P2), ([2.5, 2.0], Capability::S)],
            &[[15.0, 15.0], [15.58, 15.0]],
        );
        s.info.arena = [20.0, 20.0];
        s.info.deposit_center = [2.0, 2.0];
        let config = BrainConfig::default();
        let view = sense(&s, &config.noise, &mut ChaCha8Rng::seed_from_u64(0));
        let team = perceive_and_plan(&view, &config, &mut Table::default());
        let (from, to) = plan_sweeps(&team)[0];
        let sweep = (team.object_ids[from][0], team.object_ids[to][0]);
        (team, s, sweep)
    }

    /// Whether `landed_off` fires after the objects have lain as in `s` for 1.5 s, with
    /// robot 1 (the sweeper) creeping along meanwhile if `sweeper_at_work`.
    fn landed_off_after_rest(team: &TeamPlan, mut s: Sensation, sweeper_at_work: bool) -> bool {
        let mut brain = HybridQ::new(BrainConfig::default(), 0, 4);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut view = sense(&s, &brain.config.noise, &mut rng);
        for _ in 0..30 {
            s.sim_time_s += 0.05;
            if sweeper_at_work {
                s.robots[1].position[0] += 0.01;
            }
            view = sense(&s, &brain.config.noise, &mut rng);
            brain.settling.observe(&view, s.sim_time_s);
        }
        let slack = brain.config.pick_radius_factor * 0.35 + brain.config.relearn_tolerance;
        brain.landed_off(team, &view, s.sim_time_s, slack)
    }

    #[test]
    fn a_sweep_that_did_not_land_triggers_relearning_once_the_pile_is_at_rest() {
        let (team, mut s, (pile, target)) = a_planned_sweep();
        assert_eq!(
            plan_sweeps(&team).len(),
            1,
            "the plan sweeps the pair together"
        );
        let [tx, ty] = s.objects[target].position;
        let [px, py] = s.objects[pile].position;
        // Pushed half way: 0.29 m from where it lay, 0.29 m short of its target.
        s.objects[pile].position = [(px + tx) / 2.0, (py + ty) / 2.0];
        assert!(
            !landed_off_after_rest(&team, s, false),
            "not pushed beyond 0.3 m yet: the sweep may still come"
        );
        // Pushed past its target, off to the side: pushed, at rest, and too far.
        s.objects[pile].position = [tx + 0.3, ty + 0.5];
        assert!(landed_off_after_rest(&team, s, false));
        s.robots[1].position = [tx + 0.3, ty + 0.9];
        assert!(
            !landed_off_after_rest(&team, s, true),
            "the sweeper is still at work beside it"
        );
        // Landed: on its target, within one pick.
        s.objects[pile].position = [tx - 0.1, ty];
        assert!(!landed_off_after_rest(&team, s, false));
    }

    #[test]
    fn full_picks_pair_the_objects_within_the_pick_radius() {
        assert!(in_full_picks(&[[0.0, 0.0], [0.5, 0.0]], 0.28));
        assert!(!in_full_picks(&[[0.0, 0.0], [0.6, 0.0]], 0.28));
        assert!(in_full_picks(&[[0.0, 0.0], [5.0, 0.0], [0.5, 0.0]], 0.28));
        let two_strays = [[0.0, 0.0], [5.0, 0.0], [0.5, 0.0], [9.0, 0.0]];
        assert!(!in_full_picks(&two_strays, 0.28));
        let two_pairs = [[0.0, 0.0], [5.0, 0.0], [5.5, 0.0], [0.5, 0.0]];
        assert!(in_full_picks(&two_pairs, 0.28));
    }

    #[test]
    fn a_collect_waits_on_the_far_side_from_the_piles_swept_in() {
        let (s, _) = a_pair_just_beyond_one_pick();
        let from_the_east = Gathering::new([7.0, 8.0], vec![1], vec![[8.0, 8.0]], 100.0);
        let point = from_the_east.waiting_point(&s);
        assert!(
            (point[0] - 6.0).abs() < 1e-4 && (point[1] - 8.0).abs() < 1e-4,
            "west of the entity, got {point:?}"
        );
        let by_a_wall = Gathering::new([9.5, 8.0], vec![1], vec![[8.5, 8.0]], 100.0);
        let point = by_a_wall.waiting_point(&s);
        assert!(point[0] <= 10.0 - 0.25, "inside the arena, got {point:?}");
    }
}
