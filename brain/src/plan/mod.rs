//! One planning pass of Table I: Q-learning over the hybrid state in the team model,
//! then Progressive Reschedule of the best policy π* into per-robot task lists. Beyond
//! the paper's sizes DP learns by region (`regions`), twice: with sweeps and without,
//! and the better plan by the team's goal is kept ([`plan`]).
//!
//! π*'s actions are replayed in the model to learn each action's role and cost. Role
//! switches stay with the flexible robot the model gave them to and come first in its
//! list. Every other task goes to a robot of its role by Least Workload (LPT on the
//! costs; beyond the paper's sizes, of the field or of the team, a list of collects that
//! no sweep touches is then worked farthest first, and each list goes to the robot that
//! can start it soonest; then, while the list that ends last ends with a collect that a
//! picker of either role can make in one trip and finish sooner, it moves to that
//! picker: `ends`). The per-robot lists are then simulated in the model (a collect
//! of an entity waits for the sweeps onto it, and a collect of one already swept on takes
//! its objects where they now lie) to predict the team completion time. The plan's
//! digest is what think-alike robots compare.

use protocol::Role;

use crate::learning_model::ScaledModel;
use crate::model::{PlanAction, TeamModel};
use crate::q_learning::{self, Learned, LearningConfig, QTable};
use crate::{regions, schedule};

mod ends;

#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub digest: u64,
    pub predicted_completion_s: f64,
    /// `tasks[robot]`, in execution order.
    pub tasks: Vec<Vec<PlanAction>>,
    /// Each robot's role once its switches are done.
    pub roles: Vec<Role>,
    /// `sweeps_done_s[entity]`: when, from the plan's start, the last sweep onto that
    /// entity is predicted to end (0 if none): how long a collect of it should wait.
    pub sweeps_done_s: Vec<f64>,
    /// Episodes, updates and states learned for this plan: beyond the paper's sizes, those
    /// of both passes (with and without sweeps).
    pub learning_episodes: u32,
    /// Q-value updates made while learning this plan.
    pub q_updates: u64,
    pub q_states: usize,
    pub best_actions: Vec<PlanAction>,
}

/// ES → NP happened upstream; this is DP → reschedule for the model's current state.
///
/// Beyond the paper's sizes the field is learned region by region twice, with sweeps and
/// without (`learn_both_ways`), and the plan better by the team's goal in the model is
/// kept. It keeps its own timeline's prediction, which leaves out what the weighing
/// fetches naively (`weighed`).
pub fn plan(
    model: &TeamModel,
    config: &LearningConfig,
    table: &mut QTable<crate::hybrid_state::StateKey, PlanAction>,
) -> Plan {
    if !regions::beyond_the_paper(model.entities.len()) {
        let learned = q_learning::learn(&ScaledModel::whole(model), config, table);
        return scheduled(model, learned).0;
    }
    // The regions learn in tables of their own: a table warm from a smaller field
    // would only hold memory.
    table.clear();
    let (sweeping, collecting) = learn_both_ways(model, config);
    let sweeping = weighed(scheduled(model, sweeping));
    better_of(sweeping, weighed(scheduled(model, collecting)))
}

/// The field learned region by region as the paper learns it, and once more without
/// sweeps. Sweeps add up to three actions per entity to every state, and with many
/// robots per region the learner does not find, within its budget, the plan that
/// collects everything where it lies, although its action space holds it: at 16 and 32
/// robots that plan is predicted sooner, while 3 robots plan better with sweeps
/// (docs/PERFORMANCE.md, "Whole episodes against greedy"). Both passes learn models built
/// from the same view, with the same seeds, so under an episode budget think-alike robots
/// learn the same two plans. They run side by side, each under the whole budget (a
/// wall-clock limit is the plan's either way, though where the cores are busy each pass
/// then learns about half of what one pass would); if no thread can be had, one after the
/// other, each under half of a wall-clock limit.
fn learn_both_ways(
    model: &TeamModel,
    config: &LearningConfig,
) -> (Learned<PlanAction>, Learned<PlanAction>) {
    let collecting_model = model.without_sweeps();
    std::thread::scope(|scope| {
        let beside = std::thread::Builder::new()
            .name("plan without sweeps".into())
            .spawn_scoped(scope, || {
                regions::learn_by_region(&collecting_model, config)
            });
        match beside {
            Ok(collecting) => {
                let sweeping = regions::learn_by_region(model, config);
                let collecting = collecting
                    .join()
                    .unwrap_or_else(|p| std::panic::resume_unwind(p));
                (sweeping, collecting)
            }
            Err(_) => {
                let pass = LearningConfig {
                    budget: config.budget.shared_by(2),
                    ..config.clone()
                };
                let sweeping = regions::learn_by_region(model, &pass);
                (sweeping, regions::learn_by_region(&collecting_model, &pass))
            }
        }
    })
}

/// `learned`'s π* shared out by Progressive Reschedule and its timeline, and the model
/// once the lists are worked through.
fn scheduled(model: &TeamModel, learned: Learned<PlanAction>) -> (Plan, TeamModel) {
    let (mut tasks, roles) = reschedule(model, &learned.best_actions);
    let end = if regions::team_beyond_the_paper(model.entities.len(), model.robots.len()) {
        let movable = untouched_by_sweeps(model, &learned.best_actions);
        ends::even_out(model, &mut tasks, &movable)
    } else {
        worked_through(model, &tasks)
    };
    let (predicted_completion_s, sweeps_done_s) = predicted(&end);
    let plan = Plan {
        digest: digest(&tasks, &roles),
        predicted_completion_s,
        sweeps_done_s,
        tasks,
        roles,
        learning_episodes: learned.episodes,
        q_updates: learned.updates,
        q_states: learned.q_states,
        best_actions: learned.best_actions,
    };
    (plan, end)
}

/// A plan, and the team's objective once its lists are worked through in the model and
/// whatever they leave is collected.
struct Weighed {
    plan: Plan,
    objective: f64,
    complete: bool,
}

/// A scheduled plan weighed on the whole field. A sweeping plan's lists, worked through
/// in the timeline's order, can still leave objects out, mostly where π* chains two
/// sweeps (x onto y, then y onto z) and Least Workload gives them to two sweepers: if y
/// is swept on first, the sweep of x finds it gone (14 objects over the first plans of
/// seeds 1–4 on the 256-object field at 3, 8, 16 and 32 robots, none at 3 and 32; 5 and
/// 1 of 1024 at 32 robots, seeds 1–2). Those are fetched afterwards the naive way, so
/// that two plans are weighed on the same work.
fn weighed((plan, mut end): (Plan, TeamModel)) -> Weighed {
    if !end.is_complete() {
        // Only collects and switches complete it: no sweep targets to compute.
        let geometry = crate::plan_geometry::PlanGeometry::of(&end.without_sweeps());
        crate::learning_model::complete_naively(&mut end, &geometry);
    }
    Weighed {
        plan,
        objective: end.objective(),
        complete: end.is_complete(),
    }
}

/// Of two plans of one model, the complete one, else the one better by the team's goal
/// (`first` on a tie); its learning counts are both plans'.
fn better_of(first: Weighed, second: Weighed) -> Plan {
    let second_better = match (first.complete, second.complete) {
        (false, true) => true,
        (true, false) => false,
        _ => second.objective < first.objective,
    };
    let (other, mut kept) = match second_better {
        true => (first.plan, second.plan),
        false => (second.plan, first.plan),
    };
    kept.learning_episodes += other.learning_episodes;
    kept.q_updates += other.q_updates;
    kept.q_states += other.q_states;
    kept
}

/// Progressive Reschedule: π*'s tasks shared among each role's robots by Least Workload.
///
/// A robot that switches roles in π* keeps all its own tasks, in π*'s order: its sweeps
/// must happen while it is a sweeper and its collects once it is a picker, and the role
/// it ends in says nothing about the tasks it did before. The tasks of every robot that
/// keeps one role are pooled by role and shared among the robots of that role. Beyond
/// the paper's sizes, of the field or of the team, a list of collects that no sweep
/// touches is worked farthest first, and each list goes to the robot that can start it
/// soonest ([`deal`]). So every task of π* lands in exactly one list.
pub fn reschedule(model: &TeamModel, best: &[PlanAction]) -> (Vec<Vec<PlanAction>>, Vec<Role>) {
    let mut replay = model.clone();
    let mut done: Vec<(usize, PlanAction, f64)> = Vec::new();
    for action in best {
        if let Some(outcome) = replay.apply(action) {
            done.push((outcome.robot, *action, outcome.cost));
        }
    }
    let roles: Vec<Role> = replay.robots.iter().map(|r| r.role).collect();
    let switches = |robot: usize| {
        done.iter()
            .any(|(r, a, _)| *r == robot && matches!(a, PlanAction::Switch { .. }))
    };
    let switching: Vec<bool> = (0..roles.len()).map(switches).collect();
    let untouched_by_sweeps = untouched_by_sweeps(model, best);
    let mut tasks: Vec<Vec<PlanAction>> = vec![Vec::new(); model.robots.len()];
    for (robot, action, _) in done.iter().filter(|t| switching[t.0]) {
        tasks[*robot].push(*action);
    }
    for role in crate::hybrid_state::ROLES {
        let members: Vec<usize> = (0..roles.len())
            .filter(|&r| !switching[r] && roles[r] == role)
            .collect();
        let work: Vec<&(usize, PlanAction, f64)> =
            done.iter().filter(|t| members.contains(&t.0)).collect();
        if work.is_empty() {
            continue;
        }
        let costs: Vec<f64> = work.iter().map(|t| t.2).collect();
        let allocation = schedule::least_workload(members.len(), &costs)
            .expect("costs from the model are finite and non-negative");
        // LPT decides which tasks go together, π* their order: each list takes its
        // tasks in π*'s order (which keeps a collect of a swept entity after its sweep).
        // At the paper's sizes list k goes to the role's k-th robot; beyond them `deal`
        // chooses the robot, and reorders only lists that no sweep touches.
        let lists: Vec<Vec<PlanAction>> = allocation
            .assignment
            .iter()
            .map(|assigned| {
                let mut mine: Vec<usize> = assigned.clone();
                mine.sort_unstable();
                mine.into_iter().map(|t| work[t].1).collect()
            })
            .collect();
        let (lists, takers) =
            if regions::team_beyond_the_paper(model.entities.len(), model.robots.len()) {
                deal(model, &members, lists, &untouched_by_sweeps)
            } else {
                (lists, members)
            };
        for (list, robot) in lists.into_iter().zip(takers) {
            tasks[robot].extend(list);
        }
    }
    (tasks, roles)
}

/// Whether a task is a collect of an entity that no sweep of `best` touches: one whose
/// list may be reordered, and which may move to another list.
fn untouched_by_sweeps(model: &TeamModel, best: &[PlanAction]) -> impl Fn(&PlanAction) -> bool {
    let swept = swept_entities(model.entities.len(), best);
    move |action: &PlanAction| match *action {
        PlanAction::Collect { entity, .. } => !swept[entity as usize],
        _ => false,
    }
}

/// `swept[e]`: whether a sweep of `best` moves objects from or onto entity `e`.
fn swept_entities(entities: usize, best: &[PlanAction]) -> Vec<bool> {
    let mut swept = vec![false; entities];
    for action in best {
        if let PlanAction::Sweep { from, to } = *action {
            for e in [from, to] {
                if let Some(s) = swept.get_mut(e as usize) {
                    *s = true;
                }
            }
        }
    }
    swept
}

/// Beyond the paper's sizes, each of a role's Least Workload `lists` in the order it is
/// worked, with the robot of `members` that takes it.
///
/// - **Order.** A list of collects that no sweep touches (`movable`) is worked farthest
///   first from the deposit ([`farthest_first`]), and starts with the collect its robot
///   reaches soonest. Every collect after the first starts where the one before dropped
///   its load, half the deposit zone's radius from its centre towards that load's pile,
///   so the order changes the list's time in the model by its first way, and by at most
///   the zone's radius a trip after it. In the field the trips run longer than the
///   model's and the lists end unevenly; ending each list with its short trips is what
///   LPT does for the team (longest first), and leaves short trips for the end game,
///   where a list that runs late holds up the whole team. A list with a sweep, or with
///   a collect of a swept entity, keeps π*'s order.
/// - **Robot.** The (list, robot) pair that can start soonest goes first: when the robot
///   is free in the model plus the way from where it then stands to where the list's
///   first task starts (its entity as π* found it); ties by list, then by robot. An empty
///   list goes to whoever is left.
///
/// Why: Least Workload balances the loads without regard to where each robot stands or
/// how long it is still busy, and each list takes its share in π*'s order, so every list
/// started in the plan's first regions. At the start the whole team drove to one corner;
/// after a relearning a robot drove across the field for a task a teammate stood next
/// to, or a robot still carrying a load took a pile a teammate was free to fetch
/// (docs/PERFORMANCE.md, "Farthest first, to whoever starts soonest").
fn deal(
    model: &TeamModel,
    members: &[usize],
    mut lists: Vec<Vec<PlanAction>>,
    movable: &dyn Fn(&PlanAction) -> bool,
) -> (Vec<Vec<PlanAction>>, Vec<usize>) {
    let reorderable: Vec<bool> = lists.iter().map(|l| l.iter().all(movable)).collect();
    for (list, _) in lists.iter_mut().zip(&reorderable).filter(|(_, &r)| r) {
        farthest_first(model, list);
    }
    let mut pairs: Vec<(f64, usize, usize, usize)> =
        Vec::with_capacity(lists.len() * members.len());
    for (l, list) in lists.iter().enumerate() {
        // Where a list may start: any of its collects, or its first task.
        let firsts = if reorderable[l] {
            list.len()
        } else {
            list.len().min(1)
        };
        for (m, &robot) in members.iter().enumerate() {
            let (soonest, first) = soonest_start(model, robot, &list[..firsts]);
            pairs.push((soonest, l, m, first));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut taker: Vec<Option<usize>> = vec![None; lists.len()];
    let mut taken = vec![false; members.len()];
    for (_, l, m, first) in pairs {
        if taker[l].is_none() && !taken[m] {
            taker[l] = Some(members[m]);
            taken[m] = true;
            // Its first task to the front; the rest keep their order.
            if let Some(ahead) = lists[l].get_mut(..=first) {
                ahead.rotate_right(1);
            }
        }
    }
    let takers = taker
        .into_iter()
        .map(|t| t.expect("as many lists as robots"))
        .collect();
    (lists, takers)
}

/// Of `candidates`, the task `robot` can start soonest (when it is free in the model,
/// plus its way there at top speed) and its index; the first on a tie; infinitely late
/// (and index 0) if there is none.
fn soonest_start(model: &TeamModel, robot: usize, candidates: &[PlanAction]) -> (f64, usize) {
    let r = &model.robots[robot];
    candidates
        .iter()
        .enumerate()
        .filter_map(|(i, task)| starts_at(model, task).map(|at| (i, at)))
        .map(|(i, at)| {
            let way = geometry::distance(r.position, at);
            (r.busy_until + way / model.params.speed, i)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .unwrap_or((f64::INFINITY, 0))
}

/// Where `task` starts: its entity (a sweep's source) as π* found it; a switch starts
/// wherever its robot is.
fn starts_at(model: &TeamModel, task: &PlanAction) -> Option<geometry::Point> {
    match *task {
        PlanAction::Collect { entity, .. } => Some(model.entities[entity as usize].position),
        PlanAction::Sweep { from, .. } => Some(model.entities[from as usize].position),
        PlanAction::Switch { .. } => None,
    }
}

/// `list` (collects only) sorted by how far each entity lies from the deposit, farthest
/// first; equally far ones keep their order.
fn farthest_first(model: &TeamModel, list: &mut [PlanAction]) {
    let far = |task: &PlanAction| from_deposit(model, task);
    list.sort_by(|a, b| far(b).total_cmp(&far(a)));
}

/// How far from the deposit `task` starts (0 for a switch): what farthest first orders by.
fn from_deposit(model: &TeamModel, task: &PlanAction) -> f64 {
    starts_at(model, task).map_or(0.0, |at| geometry::distance(at, model.params.deposit))
}

/// The team completion time of per-robot task lists in the model.
pub fn simulate(model: &TeamModel, tasks: &[Vec<PlanAction>]) -> f64 {
    timeline(model, tasks).0
}

/// The team completion time of per-robot task lists, and when each entity's sweeps end.
///
/// Each robot works through its list in order. The next action applied is that of the
/// robot free first, except that a collect waits while a sweep onto its entity is still
/// to come, so that it takes what the sweep brings; a collect of an entity already swept
/// on collects it where the sweep left it.
pub fn timeline(model: &TeamModel, tasks: &[Vec<PlanAction>]) -> (f64, Vec<f64>) {
    predicted(&worked_through(model, tasks))
}

/// The team completion time and when each entity's sweeps end, read off the model once
/// the lists are worked through.
fn predicted(end: &TeamModel) -> (f64, Vec<f64>) {
    let sweeps_done = end.entities.iter().map(|e| e.ready_at).collect();
    (end.makespan(), sweeps_done)
}

/// The model once each robot has worked through its list, as [`timeline`] orders them.
///
/// A collect of an entity already swept away collects it where its objects now lie, as a
/// robot in the field does (it picks the entity's objects by id, wherever they are): π*
/// may collect part of a pile before sweeping the rest on, and Least Workload may give
/// the sweep to a robot that comes to it first.
fn worked_through(model: &TeamModel, tasks: &[Vec<PlanAction>]) -> TeamModel {
    let mut m = model.clone();
    let mut next = vec![0; tasks.len()];
    // `swept_onto[e]`: the entity that a sweep in the timeline moved `e`'s objects onto.
    let mut swept_onto: Vec<Option<usize>> = vec![None; model.entities.len()];
    // `sweeps_onto[e]`: the sweeps onto `e` that the timeline has not come to yet, kept
    // as it goes rather than looked for in every list at every step (the ends are
    // evened out on many timelines of a plan: `ends`).
    let mut sweeps_onto = vec![0u32; model.entities.len()];
    for action in tasks.iter().flatten() {
        if let PlanAction::Sweep { to, .. } = *action {
            if let Some(pending) = sweeps_onto.get_mut(to as usize) {
                *pending += 1;
            }
        }
    }
    loop {
        let as_done = |robot: usize| {
            tasks[robot]
                .get(next[robot])
                .map(|action| where_it_lies(&swept_onto, action))
        };
        let ready = |robot: usize| match as_done(robot) {
            None => false,
            Some(PlanAction::Collect { entity, .. }) => {
                sweeps_onto.get(entity as usize).is_none_or(|&n| n == 0)
            }
            Some(_) => true,
        };
        let waiting: Vec<usize> = (0..tasks.len())
            .filter(|&r| next[r] < tasks[r].len())
            .collect();
        let earliest = |candidates: &mut dyn Iterator<Item = usize>| {
            candidates.min_by(|&a, &b| {
                m.robots[a]
                    .busy_until
                    .total_cmp(&m.robots[b].busy_until)
                    .then(a.cmp(&b))
            })
        };
        // Lists in π*'s order never all wait on each other; other lists may, and then
        // the robot free first goes ahead.
        let Some(robot) = earliest(&mut waiting.iter().copied().filter(|&r| ready(r)))
            .or_else(|| earliest(&mut waiting.iter().copied()))
        else {
            break;
        };
        let Some(action) = as_done(robot) else {
            break;
        };
        if m.apply_by(robot, &action).is_some() {
            if let PlanAction::Sweep { from, to } = action {
                swept_onto[from as usize] = Some(to as usize);
            }
        }
        if let Some(&PlanAction::Sweep { to, .. }) = tasks[robot].get(next[robot]) {
            if let Some(pending) = sweeps_onto.get_mut(to as usize) {
                *pending -= 1;
            }
        }
        next[robot] += 1;
    }
    m
}

/// `action` as done once the timeline's sweeps so far have moved objects: a collect of a
/// swept entity is a collect of the entity its objects were swept onto, along the chain.
/// A sweep empties its entity and never lands on an empty one, so a chain has no cycle.
fn where_it_lies(swept_onto: &[Option<usize>], action: &PlanAction) -> PlanAction {
    match *action {
        PlanAction::Collect { entity, role } => {
            let mut entity = entity as usize;
            while let Some(&Some(onto)) = swept_onto.get(entity) {
                entity = onto;
            }
            PlanAction::collect(entity, role)
        }
        other => other,
    }
}

/// The digest of per-robot task lists and the roles they leave: what think-alike robots
/// compare, so equal lists give equal digests however they came about (learned, or
/// changed while executed: `robot_agent::hybrid_q::hand_over`).
pub fn digest(tasks: &[Vec<PlanAction>], roles: &[Role]) -> u64 {
    let mut hash = protocol::digest::Fnv1a::default();
    for (robot, list) in tasks.iter().enumerate() {
        hash.u64(robot as u64);
        hash.u64(roles[robot].index() as u64);
        for action in list {
            let words: &[u64] = match *action {
                PlanAction::Collect { entity, role } => &[1, entity as u64, role.index() as u64],
                PlanAction::Sweep { from, to } => &[2, from as u64, to as u64],
                PlanAction::Switch { to } => &[3, to.index() as u64],
            };
            words.iter().for_each(|&w| hash.u64(w));
        }
    }
    hash.finish()
}

#[cfg(test)]
mod tests;
