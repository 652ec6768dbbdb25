//! One planning pass of Table I: Q-learning over the hybrid state in the team model,
//! then Progressive Reschedule of the best policy π* into per-robot task lists.
//!
//! π*'s actions are replayed in the model to learn each action's role and cost. Role
//! switches stay with the flexible robot the model gave them to and come first in its
//! list. Every other task goes to a robot of its role by Least Workload (LPT on the
//! costs). The per-robot lists are then simulated in the model (sweeps before collects,
//! and a collect of a swept entity waits for its sweep) to predict the team completion
//! time. The plan's digest is what think-alike robots compare.

use protocol::Role;

use crate::learning_model::ScaledModel;
use crate::model::{PlanAction, TeamModel};
use crate::q_learning::{self, Learned, LearningConfig, QTable};
use crate::{regions, schedule};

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
    pub learning_episodes: u32,
    /// Q-value updates made while learning this plan.
    pub q_updates: u64,
    pub q_states: usize,
    pub best_actions: Vec<PlanAction>,
}

/// ES → NP happened upstream; this is DP → reschedule for the model's current state.
pub fn plan(
    model: &TeamModel,
    config: &LearningConfig,
    table: &mut QTable<crate::hybrid_state::StateKey, PlanAction>,
) -> Plan {
    let learned: Learned<PlanAction> = if !regions::beyond_the_paper(model.entities.len()) {
        q_learning::learn(&ScaledModel::whole(model), config, table)
    } else {
        // The regions learn in a table of their own: a table warm from a smaller field
        // would only hold memory.
        table.clear();
        regions::learn_by_region(model, config)
    };
    let (tasks, roles) = reschedule(model, &learned.best_actions);
    let (predicted_completion_s, sweeps_done_s) = timeline(model, &tasks);
    Plan {
        digest: digest(&tasks, &roles),
        predicted_completion_s,
        sweeps_done_s,
        tasks,
        roles,
        learning_episodes: learned.episodes,
        q_updates: learned.updates,
        q_states: learned.q_states,
        best_actions: learned.best_actions,
    }
}

/// Progressive Reschedule: π*'s tasks shared among each role's robots by Least Workload.
///
/// A robot that switches roles in π* keeps all its own tasks, in π*'s order: its sweeps
/// must happen while it is a sweeper and its collects once it is a picker, and the role
/// it ends in says nothing about the tasks it did before. The tasks of every robot that
/// keeps one role are pooled by role and shared among the robots of that role. So every
/// task of π* lands in exactly one list.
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
        for (slot, assigned) in allocation.assignment.iter().enumerate() {
            // LPT decides who, π* decides when: each robot takes its tasks in π*'s order
            // (which keeps a sweep's approach from where π* left the sweeper, and a
            // collect of a swept entity after its sweep).
            let mut mine: Vec<usize> = assigned.clone();
            mine.sort_unstable();
            tasks[members[slot]].extend(mine.into_iter().map(|t| work[t].1));
        }
    }
    (tasks, roles)
}

/// The team completion time of per-robot task lists in the model.
pub fn simulate(model: &TeamModel, tasks: &[Vec<PlanAction>]) -> f64 {
    timeline(model, tasks).0
}

/// The team completion time of per-robot task lists, and when each entity's sweeps end.
///
/// Each robot works through its list in order. The next action applied is that of the
/// robot free first, except that a collect waits while a sweep onto its entity is still
/// to come, so that it takes what the sweep brings.
pub fn timeline(model: &TeamModel, tasks: &[Vec<PlanAction>]) -> (f64, Vec<f64>) {
    let mut m = model.clone();
    let mut next = vec![0; tasks.len()];
    let pending_sweep = |next: &[usize], entity: usize| {
        tasks.iter().zip(next).any(|(list, &from)| {
            list[from..]
                .iter()
                .any(|a| matches!(*a, PlanAction::Sweep { to, .. } if to == entity))
        })
    };
    loop {
        let ready = |robot: usize| match tasks[robot].get(next[robot]) {
            None => false,
            Some(PlanAction::Collect { entity, .. }) => !pending_sweep(&next, *entity),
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
        m.apply_by(robot, &tasks[robot][next[robot]]);
        next[robot] += 1;
    }
    (
        m.makespan(),
        m.entities.iter().map(|e| e.ready_at).collect(),
    )
}

fn digest(tasks: &[Vec<PlanAction>], roles: &[Role]) -> u64 {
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
mod tests {
    use super::*;
    use crate::model::tests::model;
    use crate::q_learning::Budget;
    use protocol::Capability;

    /// HeRe's robots: two P2 and a flexible sweeper.
    const HERE_TEAM: [(Capability, Role); 3] = [
        (Capability::P2, Role::P2),
        (Capability::P2, Role::P2),
        (Capability::SweepOrPick1, Role::S),
    ];

    fn heterogeneous() -> TeamModel {
        model(
            &HERE_TEAM,
            &[
                ([1.0, 1.0], 2),
                ([9.0, 1.0], 1),
                ([9.0, 9.0], 3),
                ([1.0, 9.0], 1),
                ([5.0, 9.5], 2),
            ],
        )
    }

    #[test]
    fn a_plan_collects_every_object_and_is_deterministic() {
        let config = LearningConfig {
            budget: Budget::Episodes(200),
            seed: 3,
            ..LearningConfig::default()
        };
        let m = heterogeneous();
        let a = plan(&m, &config, &mut QTable::default());
        let b = plan(&m, &config, &mut QTable::default());
        assert_eq!(a, b, "same view and seed, same plan");
        let mut after = m.clone();
        for action in &a.best_actions {
            after.apply(action);
        }
        assert!(after.is_complete(), "π* completes the task");
        assert!(a.predicted_completion_s > 0.0 && a.predicted_completion_s.is_finite());
        assert_eq!(a.learning_episodes, 200);
        assert!(a.q_states > 1);
        let collects: usize = a
            .tasks
            .iter()
            .flatten()
            .filter(|t| matches!(t, PlanAction::Collect { .. }))
            .count();
        assert!(collects >= 5, "every entity is collected at least once");
    }

    /// π*'s objective in the model: its actions replayed in order.
    fn objective_of(m: &TeamModel, actions: &[PlanAction]) -> f64 {
        let mut replay = m.clone();
        for action in actions {
            replay
                .apply(action)
                .expect("π* holds only possible actions");
        }
        assert!(replay.is_complete(), "π* collects every object");
        replay.objective()
    }

    #[test]
    fn learning_approaches_the_exact_optimum_and_beats_a_single_episode() {
        // Seven objects: small enough for the exhaustive search.
        let m = model(
            &HERE_TEAM,
            &[
                ([1.0, 1.0], 2),
                ([9.0, 1.0], 1),
                ([9.0, 9.0], 2),
                ([1.0, 9.0], 2),
            ],
        );
        let optimum = crate::exact::optimum(&m).expect("small instance").objective;
        let learned = |episodes| {
            let config = LearningConfig {
                budget: Budget::Episodes(episodes),
                seed: 1,
                ..LearningConfig::default()
            };
            let start = ScaledModel::whole(&m);
            let best = q_learning::learn(&start, &config, &mut QTable::default()).best_actions;
            objective_of(&m, &best)
        };
        let (one, full) = (learned(1), learned(400));
        assert!(
            full <= optimum * 1.05,
            "400 episodes: {full:.2} s against the optimum {optimum:.2} s"
        );
        assert!(
            full < one,
            "400 episodes ({full:.2} s) beat one ({one:.2} s)"
        );
    }

    #[test]
    fn lpt_shares_a_roles_tasks_between_its_robots() {
        let m = model(
            &[(Capability::P1, Role::P1), (Capability::P1, Role::P1)],
            &[([9.0, 5.0], 1), ([1.0, 5.0], 1)],
        );
        let best = vec![
            PlanAction::Collect {
                entity: 0,
                role: Role::P1,
            },
            PlanAction::Collect {
                entity: 1,
                role: Role::P1,
            },
        ];
        let (tasks, roles) = reschedule(&m, &best);
        assert_eq!(roles, vec![Role::P1, Role::P1]);
        assert_eq!(tasks[0].len(), 1);
        assert_eq!(tasks[1].len(), 1);
        let alone = simulate(&m, &[best.clone(), vec![]]);
        let shared = simulate(&m, &tasks);
        assert!(shared < alone);
    }

    fn sorted(mut actions: Vec<PlanAction>) -> Vec<PlanAction> {
        actions.sort();
        actions
    }

    #[test]
    fn a_flexible_robot_keeps_the_sweeps_it_made_before_switching() {
        let m = model(
            &HERE_TEAM,
            &[
                ([8.0, 8.0], 1),
                ([8.5, 8.0], 1),
                ([2.0, 2.0], 1),
                ([1.0, 8.0], 1),
            ],
        );
        let collect = |entity, role| PlanAction::Collect { entity, role };
        let best = vec![
            PlanAction::Sweep { from: 1, to: 0 },
            PlanAction::Switch { to: Role::P1 },
            collect(0, Role::P2),
            collect(2, Role::P1),
            collect(3, Role::P2),
        ];
        let (tasks, roles) = reschedule(&m, &best);
        assert_eq!(roles, vec![Role::P2, Role::P2, Role::P1]);
        assert_eq!(
            tasks[2],
            vec![best[0], best[1], best[3]],
            "the sweep stays before the switch"
        );
        assert_eq!(
            sorted(tasks.concat()),
            sorted(best.clone()),
            "nothing is lost"
        );
        let (_, sweeps_done) = timeline(&m, &tasks);
        assert!(
            sweeps_done[0] > 0.0,
            "the sweep onto entity 0 is in the timeline"
        );
    }
}
