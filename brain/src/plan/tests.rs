//! The planning pass's tests: a plan of the model, π* against the exact optimum,
//! Progressive Reschedule's lists and timeline, and the two passes beyond the paper's
//! sizes.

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

/// `n` entities of 2 objects each, 1.5 m apart, 6 to a row: beyond the paper's sizes
/// from 25.
fn grid(n: usize) -> TeamModel {
    model(&HERE_TEAM, &piles(n))
}

/// The piles of [`grid`].
fn piles(n: usize) -> Vec<([f64; 2], u32)> {
    (0..n)
        .map(|i| ([1.0 + 1.5 * (i % 6) as f64, 1.0 + 1.5 * (i / 6) as f64], 2))
        .collect()
}

/// `m`'s two passes beyond the paper's sizes, learned one after the other: with sweeps,
/// then without.
fn both_passes(m: &TeamModel, config: &LearningConfig) -> (Weighed, Weighed) {
    let sweeping = weighed(scheduled(m, regions::learn_by_region(m, config)));
    let collecting = regions::learn_by_region(&m.without_sweeps(), config);
    (sweeping, weighed(scheduled(m, collecting)))
}

fn sweeps(plan: &Plan) -> usize {
    let tasks = plan.tasks.iter().flatten();
    tasks
        .filter(|t| matches!(t, PlanAction::Sweep { .. }))
        .count()
}

#[test]
fn beyond_the_papers_sizes_the_better_of_two_passes_is_kept() {
    let m = grid(30);
    assert!(regions::beyond_the_paper(m.entities.len()));
    let config = LearningConfig {
        budget: Budget::Episodes(60),
        seed: 2,
        ..LearningConfig::default()
    };
    let kept = plan(&m, &config, &mut QTable::default());
    let (sweeping, collecting) = both_passes(&m, &config);
    assert_eq!(
        sweeps(&collecting.plan),
        0,
        "the second pass sweeps nothing"
    );
    assert!(
        sweeps(&sweeping.plan) > 0,
        "piles 1.5 m apart are worth a sweep here"
    );
    assert!(sweeping.complete && collecting.complete);
    let better = match collecting.objective < sweeping.objective {
        true => &collecting.plan,
        false => &sweeping.plan,
    };
    assert_eq!(kept.digest, better.digest);
    assert_eq!(kept.predicted_completion_s, better.predicted_completion_s);
    let updates = sweeping.plan.q_updates + collecting.plan.q_updates;
    assert_eq!(kept.q_updates, updates);
    assert_eq!(kept.learning_episodes, 2 * sweeping.plan.learning_episodes);
}

#[test]
fn a_large_team_keeps_the_plan_without_sweeps_and_it_collects_everything() {
    let team: Vec<(Capability, Role)> = (0..16).map(|i| HERE_TEAM[i % 3]).collect();
    let m = model(&team, &piles(30));
    let config = LearningConfig {
        budget: Budget::Episodes(100),
        seed: 1,
        ..LearningConfig::default()
    };
    let kept = plan(&m, &config, &mut QTable::default());
    let (sweeping, collecting) = both_passes(&m, &config);
    assert!(
        sweeps(&sweeping.plan) > 0,
        "the pass with sweeps does sweep here"
    );
    assert_eq!(
        kept.digest, collecting.plan.digest,
        "the plan without sweeps is kept"
    );
    assert_eq!(
        sweeps(&kept),
        0,
        "16 robots on 30 piles: collected where they lie"
    );
    let after = worked_through(&m, &kept.tasks);
    assert!(after.is_complete(), "the lists collect every object");
}

#[test]
fn a_plan_whose_lists_leave_objects_out_is_weighed_with_them_fetched() {
    let m = heterogeneous();
    let learned = q_learning::learn(
        &ScaledModel::whole(&m),
        &LearningConfig::default(),
        &mut QTable::default(),
    );
    let (mut plan, _) = scheduled(&m, learned);
    // Lists that leave out the last robot's share: what it would have collected stays.
    let dropped = plan
        .tasks
        .iter()
        .rposition(|list| !list.is_empty())
        .expect("a list");
    plan.tasks[dropped].clear();
    let end = worked_through(&m, &plan.tasks);
    assert!(!end.is_complete(), "objects are left out");
    let left_out = end.objective();
    let fetched = weighed((plan, end));
    assert!(fetched.complete, "what the lists leave is fetched");
    assert!(fetched.objective > left_out, "and that takes time");
}

#[test]
fn of_two_plans_alike_by_the_goal_the_first_is_kept_and_a_complete_one_first() {
    let m = grid(30);
    let config = LearningConfig {
        budget: Budget::Episodes(5),
        ..LearningConfig::default()
    };
    let both = || {
        let (first, second) = both_passes(&m, &config);
        assert_ne!(
            first.plan.digest, second.plan.digest,
            "two plans to tell apart"
        );
        (first, second)
    };
    let (first, mut second) = both();
    let digests = (first.plan.digest, second.plan.digest);
    second.objective = first.objective;
    assert_eq!(better_of(first, second).digest, digests.0);
    let (first, mut second) = both();
    second.objective = first.objective - 0.01;
    assert_eq!(better_of(first, second).digest, digests.1);
    let (mut first, second) = both();
    first.objective = second.objective - 100.0;
    first.complete = false;
    assert_eq!(better_of(first, second).digest, digests.1);
    let (first, mut second) = both();
    second.objective = first.objective - 100.0;
    second.complete = false;
    assert_eq!(
        better_of(first, second).digest,
        digests.0,
        "a complete plan first"
    );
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

/// A collect by a P2 robot.
fn p2_collect(entity: usize) -> PlanAction {
    PlanAction::collect(entity, Role::P2)
}

#[test]
fn a_collect_of_a_pile_swept_on_first_collects_it_where_it_now_lies() {
    // π* took 2 of the 4 at x, swept the rest onto y, then collected y: Least Workload
    // gave the sweep to a robot that comes to it before the picker comes to x.
    let m = model(
        &[(Capability::S, Role::S), (Capability::P2, Role::P2)],
        &[([9.0, 9.0], 4), ([6.0, 6.0], 1)],
    );
    let (x, y) = (0, 1);
    let tasks = vec![
        vec![PlanAction::sweep(x, y)],
        vec![p2_collect(x), p2_collect(y), p2_collect(y)],
    ];
    let end = worked_through(&m, &tasks);
    assert!(
        end.is_complete(),
        "x's objects are collected on y, where the sweep left them"
    );
    // As if the picker's list had been y, y, y from the start.
    let mut on_y = m.clone();
    on_y.apply_by(0, &tasks[0][0]);
    for _ in 0..3 {
        on_y.apply_by(1, &p2_collect(y));
    }
    assert_eq!(
        end.robots[1].distance, on_y.robots[1].distance,
        "no trip to x"
    );
    assert_eq!(end.makespan(), on_y.makespan());
}

/// Every collect may be moved (no sweep touches it).
fn any_collect(action: &PlanAction) -> bool {
    matches!(action, PlanAction::Collect { .. })
}

#[test]
fn a_list_goes_to_the_robot_that_can_start_it_soonest() {
    let p2 = (Capability::P2, Role::P2);
    let mut m = model(&[p2, p2, p2], &piles(30));
    // Robot 1 stands by the grid's last pile, robot 2 by its first; robot 0 is no member.
    let (first, last) = (0, 29);
    m.robots[1].position = m.entities[last].position;
    m.robots[2].position = m.entities[first].position;
    let lists = vec![vec![p2_collect(first)], vec![p2_collect(last)]];
    let (_, takers) = deal(&m, &[1, 2], lists.clone(), &any_collect);
    assert_eq!(takers, vec![2, 1]);
    // An empty list goes to whoever is left.
    let (_, takers) = deal(&m, &[1, 2], vec![vec![], lists[1].clone()], &any_collect);
    assert_eq!(takers, vec![2, 1]);
    // Robot 2 still has a load to drop for a minute: robot 1, free, gets there first.
    m.robots[2].busy_until = 60.0;
    let (_, takers) = deal(&m, &[1, 2], vec![lists[0].clone(), vec![]], &any_collect);
    assert_eq!(takers, vec![1, 2], "robot 1 is {:.1} s away", {
        let way = geometry::distance(m.robots[1].position, m.entities[first].position);
        way / m.params.speed
    });
}

#[test]
fn a_list_of_collects_is_worked_farthest_first_from_the_one_its_robot_reaches_soonest() {
    let p2 = (Capability::P2, Role::P2);
    // Piles 1, 3 and 6 m east of the deposit at (5, 5); the robot stands by the middle one.
    let mut m = model(&[p2], &[([6.0, 5.0], 2), ([8.0, 5.0], 2), ([11.0, 5.0], 2)]);
    m.robots[0].position = [8.0, 5.0];
    let list = vec![p2_collect(0), p2_collect(1), p2_collect(2)];
    let (lists, _) = deal(&m, &[0], vec![list.clone()], &any_collect);
    assert_eq!(lists[0], [p2_collect(1), p2_collect(2), p2_collect(0)]);
    // From the deposit, the nearest pile first, then the rest farthest first.
    m.robots[0].position = [5.0, 5.0];
    let (lists, _) = deal(&m, &[0], vec![list.clone()], &any_collect);
    assert_eq!(lists[0], [p2_collect(0), p2_collect(2), p2_collect(1)]);
    // Worked either way, the model's robot takes as long but for the first way (the
    // piles lie on one ray from the deposit, so every load is dropped at one place).
    let first_ways = |m: &TeamModel, list: &[PlanAction]| {
        let mut worked = m.clone();
        for task in list {
            worked.apply_by(0, task);
        }
        let first = starts_at(m, &list[0]).expect("a collect");
        let way = geometry::distance(m.robots[0].position, first) / m.params.speed;
        worked.makespan() - way
    };
    assert!((first_ways(&m, &list) - first_ways(&m, &lists[0])).abs() < 1e-9);
    // Off one ray a load is dropped towards its pile: each later way differs by at most
    // the deposit zone's radius.
    let mut m = model(&[p2], &[([6.0, 5.0], 2), ([5.0, 8.0], 2), ([1.0, 5.0], 2)]);
    m.robots[0].position = [5.0, 8.0];
    let (lists, _) = deal(&m, &[0], vec![list.clone()], &any_collect);
    assert_eq!(lists[0], [p2_collect(1), p2_collect(2), p2_collect(0)]);
    let slack = 2.0 * m.params.deposit_radius / m.params.speed;
    assert!((first_ways(&m, &list) - first_ways(&m, &lists[0])).abs() <= slack);
}

#[test]
fn a_list_a_sweep_touches_keeps_pis_order() {
    let p2 = (Capability::P2, Role::P2);
    let mut m = model(&[p2], &[([6.0, 5.0], 2), ([8.0, 5.0], 2), ([11.0, 5.0], 2)]);
    m.robots[0].position = [8.0, 5.0];
    let swept = PlanAction::Sweep { from: 0, to: 2 };
    let with_sweep = vec![p2_collect(1), swept, p2_collect(2)];
    let (lists, _) = deal(&m, &[0], vec![with_sweep.clone()], &any_collect);
    assert_eq!(lists[0], with_sweep);
    // A collect of an entity swept onto, in a list of collects, holds it in order too.
    let onto_two = |a: &PlanAction| any_collect(a) && *a != p2_collect(2);
    let collects = vec![p2_collect(0), p2_collect(2), p2_collect(1)];
    let (lists, _) = deal(&m, &[0], vec![collects.clone()], &onto_two);
    assert_eq!(lists[0], collects);
}

#[test]
fn a_list_with_a_collect_of_a_swept_pile_keeps_pis_order_through_reschedule() {
    let p2 = (Capability::P2, Role::P2);
    let sweeper = (Capability::SweepOrPick1, Role::S);
    // Four robots on twelve piles: the sweeper pushes pile 0 onto pile 1.
    let m = model(&[sweeper, p2, p2, p2], &piles(12));
    let mut best = vec![PlanAction::Sweep { from: 0, to: 1 }];
    best.extend((1..12).map(p2_collect));
    best.push(p2_collect(1));
    let (tasks, _) = reschedule(&m, &best);
    assert_eq!(sorted(tasks.concat()), sorted(best.clone()));
    // In π*'s order: a subsequence of π* (pile 1 is collected twice).
    let in_pis_order = |list: &[PlanAction]| {
        let mut rest = best.iter();
        list.iter().all(|task| rest.any(|b| b == task))
    };
    let with_swept = tasks[1..].iter().filter(|l| l.contains(&p2_collect(1)));
    for list in with_swept {
        assert!(in_pis_order(list), "{list:?} is in π*'s order");
    }
    // Lists of untouched piles are worked farthest first after their first task.
    let far = |task: &PlanAction| {
        let at = starts_at(&m, task).expect("a collect");
        geometry::distance(at, m.params.deposit)
    };
    let untouched = tasks[1..].iter().filter(|l| !l.contains(&p2_collect(1)));
    for list in untouched.filter(|l| l.len() > 2) {
        let rest: Vec<f64> = list[1..].iter().map(far).collect();
        assert!(rest.windows(2).all(|w| w[0] >= w[1]), "{list:?}");
    }
}

#[test]
fn a_team_larger_than_the_papers_is_dealt_at_scale_even_on_the_papers_fields() {
    let p2 = (Capability::P2, Role::P2);
    let piles = piles(12);
    assert!(!regions::beyond_the_paper(piles.len()));
    let best: Vec<PlanAction> = (0..12).map(p2_collect).collect();
    // The last robot of the team stands by the grid's last pile.
    let first_task_of_last_robot = |robots: usize| {
        let mut m = model(&vec![p2; robots], &piles);
        m.robots[robots - 1].position = m.entities[11].position;
        let (tasks, _) = reschedule(&m, &best);
        assert_eq!(sorted(tasks.concat()), sorted(best.clone()));
        tasks[robots - 1][0]
    };
    assert_eq!(first_task_of_last_robot(4), p2_collect(11));
    assert_ne!(
        first_task_of_last_robot(3),
        p2_collect(11),
        "three robots are dealt as the paper deals them"
    );
}

#[test]
fn after_a_relearning_each_robot_starts_by_the_pile_of_its_list_nearest_it() {
    let p2 = (Capability::P2, Role::P2);
    // The team spread over the field: robot 0 by the grid's last pile, robot 1 by its
    // first; π* collects the piles in order.
    let mut m = model(&[p2, p2], &piles(30));
    m.robots[0].position = m.entities[29].position;
    m.robots[1].position = m.entities[0].position;
    let best: Vec<PlanAction> = (0..30).map(p2_collect).collect();
    let (tasks, _) = reschedule(&m, &best);
    assert_eq!(
        sorted(tasks.concat()),
        sorted(best),
        "every task in exactly one list"
    );
    let way = |robot: usize, task: &PlanAction| {
        let at = starts_at(&m, task).expect("a collect");
        geometry::distance(m.robots[robot].position, at)
    };
    for (robot, list) in tasks.iter().enumerate() {
        let nearest = list
            .iter()
            .map(|t| way(robot, t))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(way(robot, &list[0]), nearest, "robot {robot}");
        assert!(
            nearest <= 1.5,
            "robot {robot} stands by a pile of its own list"
        );
    }
}
