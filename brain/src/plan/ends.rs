//! Beyond the paper's sizes, the lists' ends evened out: while the list that ends last
//! ends with a collect that another picker can make in one trip and finish sooner, that
//! collect moves into that picker's list (section IV's goal, the team's completion time,
//! read off the plan's own timeline).
//!
//! Why: Progressive Reschedule shares each role's tasks among that role's robots only,
//! and Least Workload balances the model's costs along π*, not the times the lists end
//! once each robot starts from where it stands and when it is free. In a large team's end
//! game that left the farthest object to a robot still delivering a load, while pickers
//! of the other role had nothing to do: on one 32-robot layout the last plan, at 287 s,
//! gave the farthest object left to a P1 robot 25 s from its drop, with seven P2 robots'
//! lists empty; it delivered that object at 399 s, the team's last, 21 s after greedy's
//! team had finished (docs/PERFORMANCE.md, "The lists' ends evened out"). A collect that
//! either picking role makes in one trip is the same trip whoever drives it.

use protocol::team::TeamGoal;
use protocol::Role;

use super::worked_through;
use crate::model::{PlanAction, TeamModel};

/// Evens out the ends of `tasks` (per-robot lists, as Progressive Reschedule deals them):
/// at most as many moves as robots, each taking the last task of the list that ends last
/// in the timeline (the first robot on a tie) to the robot that would finish it soonest
/// (as if it came last in that robot's list; it goes where [`insert_farthest_first`] puts
/// it), and kept only if the team's completion time falls. A task moves only if `movable`
/// (a collect that no sweep touches) and if both its role and the taker's collect its
/// entity whole. Returns the model once the lists are worked through.
pub(super) fn even_out(
    model: &TeamModel,
    tasks: &mut [Vec<PlanAction>],
    movable: &dyn Fn(&PlanAction) -> bool,
) -> TeamModel {
    let mut end = worked_through(model, tasks);
    if model.goal != TeamGoal::Time {
        return end;
    }
    for _ in 0..tasks.len() {
        let Some((from, to, moved)) = candidate_move(model, &end, tasks, movable) else {
            break;
        };
        let mut trial = tasks.to_vec();
        trial[from].pop();
        insert_farthest_first(model, &mut trial[to], moved, movable);
        let trial_end = worked_through(model, &trial);
        if trial_end.makespan() >= end.makespan() {
            break;
        }
        tasks.swap_with_slice(&mut trial);
        end = trial_end;
    }
    end
}

/// The move to try: the last task of the list that ends last, as the collect of the
/// robot that would finish it soonest by the timeline's `end`, if that is sooner than the
/// list ends now.
fn candidate_move(
    model: &TeamModel,
    end: &TeamModel,
    tasks: &[Vec<PlanAction>],
    movable: &dyn Fn(&PlanAction) -> bool,
) -> Option<(usize, usize, PlanAction)> {
    let last = ends_last(end, tasks)?;
    let task = *tasks[last].last()?;
    let PlanAction::Collect { entity, role } = task else {
        return None;
    };
    let objects = model.entities[entity as usize].count as usize;
    if !movable(&task) || objects == 0 || objects > role.capacity() {
        return None;
    }
    let finishes = |robot: usize| {
        let taker = end.robots[robot].role;
        if robot == last || taker == Role::S || objects > taker.capacity() {
            return None;
        }
        let collect = PlanAction::collect(entity as usize, taker);
        Some((end.collect_ends(robot, entity as usize), robot, collect))
    };
    let (finish, to, collect) = (0..tasks.len())
        .filter_map(finishes)
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))?;
    (finish < end.robots[last].busy_until).then_some((last, to, collect))
}

/// `collect` into `list` where its farthest-first order keeps it (after the list's
/// first task, which its robot reaches soonest, `super::deal`), if every task of the
/// list is `movable`; at its end otherwise (a list a sweep touches keeps π*'s order).
fn insert_farthest_first(
    model: &TeamModel,
    list: &mut Vec<PlanAction>,
    collect: PlanAction,
    movable: &dyn Fn(&PlanAction) -> bool,
) {
    let far = |task: &PlanAction| super::from_deposit(model, task);
    let at = match list.iter().all(movable) {
        true => (1..list.len())
            .find(|&i| far(&list[i]) < far(&collect))
            .unwrap_or(list.len()),
        false => list.len(),
    };
    list.insert(at, collect);
}

/// The robot with a list whose work ends last in the timeline's `end`; the first on a tie.
fn ends_last(end: &TeamModel, tasks: &[Vec<PlanAction>]) -> Option<usize> {
    (0..tasks.len())
        .filter(|&r| !tasks[r].is_empty())
        .max_by(|&a, &b| {
            let (a_end, b_end) = (end.robots[a].busy_until, end.robots[b].busy_until);
            a_end.total_cmp(&b_end).then(b.cmp(&a))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action_space::tests::capability_and_role;
    use crate::model::tests::model;
    use proptest::prelude::*;
    use protocol::Capability;

    /// Two P1 robots, the first still busy for 30 s, and two idle P2 robots; the one far
    /// object (one trip for either role) is in the busy robot's list.
    fn far_object_to_a_busy_picker() -> (TeamModel, Vec<Vec<PlanAction>>) {
        let flexible = (Capability::SweepOrPick1, Role::P1);
        let picker = (Capability::P2, Role::P2);
        let mut m = model(
            &[flexible, flexible, picker, picker],
            &[([1.0, 1.0], 1), ([6.0, 5.0], 1)],
        );
        m.robots[0].busy_until = 30.0;
        let tasks = vec![
            vec![PlanAction::collect(0, Role::P1)],
            vec![PlanAction::collect(1, Role::P1)],
            vec![],
            vec![],
        ];
        (m, tasks)
    }

    fn any_collect(_: &PlanAction) -> bool {
        true
    }

    #[test]
    fn the_last_collect_moves_to_the_picker_that_finishes_it_soonest_whatever_its_role() {
        let (m, mut tasks) = far_object_to_a_busy_picker();
        let before = worked_through(&m, &tasks).makespan();
        let end = even_out(&m, &mut tasks, &any_collect);
        assert_eq!(
            tasks,
            vec![
                vec![],
                vec![PlanAction::collect(1, Role::P1)],
                vec![PlanAction::collect(0, Role::P2)],
                vec![],
            ],
            "to the first idle P2 robot, as a collect of its role"
        );
        assert!(
            end.makespan() < before,
            "{} against {before}",
            end.makespan()
        );
        assert_eq!(
            end,
            worked_through(&m, &tasks),
            "the timeline of the lists returned"
        );
    }

    #[test]
    fn a_collect_stays_where_it_takes_two_trips_elsewhere_or_may_not_move() {
        // Two objects: one trip for a P2 robot, two for a P1.
        let flexible = (Capability::SweepOrPick1, Role::P1);
        let picker = (Capability::P2, Role::P2);
        let mut m = model(&[picker, picker, flexible, flexible], &[([1.0, 1.0], 2)]);
        m.robots[0].busy_until = 30.0;
        m.robots[1].busy_until = 60.0;
        let mut tasks = vec![
            vec![PlanAction::collect(0, Role::P2)],
            vec![],
            vec![],
            vec![],
        ];
        let unchanged = tasks.clone();
        even_out(&m, &mut tasks, &any_collect);
        assert_eq!(
            tasks, unchanged,
            "no P2 robot finishes it sooner, and a P1 cannot"
        );
        // One object, but a collect the caller does not let move (a swept entity's).
        let (m, mut tasks) = far_object_to_a_busy_picker();
        let unchanged = tasks.clone();
        even_out(&m, &mut tasks, &|_| false);
        assert_eq!(tasks, unchanged);
    }

    #[test]
    fn the_ends_are_evened_out_only_for_the_team_s_completion_time() {
        let (mut m, mut tasks) = far_object_to_a_busy_picker();
        m.goal = TeamGoal::Energy;
        let unchanged = tasks.clone();
        even_out(&m, &mut tasks, &any_collect);
        assert_eq!(tasks, unchanged);
    }

    #[test]
    fn a_moved_collect_keeps_its_taker_s_list_farthest_first_after_its_first_task() {
        let (m, _) = far_object_to_a_busy_picker();
        // The deposit is at [5, 5]: 5.7 m from entity 0, 1 m from entity 1, 7.1 m from 2.
        let mut entities = m.clone();
        entities.entities.push(crate::model::ModelEntity {
            position: [10.0, 10.0],
            count: 1,
            ready_at: 0.0,
        });
        let (near, far, farther) = (
            PlanAction::collect(1, Role::P2),
            PlanAction::collect(0, Role::P2),
            PlanAction::collect(2, Role::P2),
        );
        let mut list = vec![near, near];
        insert_farthest_first(&entities, &mut list, far, &any_collect);
        assert_eq!(
            list,
            vec![near, far, near],
            "after the first, before nearer ones"
        );
        let mut list = vec![near, far];
        insert_farthest_first(&entities, &mut list, farther, &any_collect);
        assert_eq!(list, vec![near, farther, far]);
        let mut list = vec![far];
        insert_farthest_first(&entities, &mut list, near, &any_collect);
        assert_eq!(list, vec![far, near], "nearer than all: last");
        // A list with a task that may not move keeps π*'s order: the collect goes last.
        let sweep = PlanAction::sweep(0, 1);
        let mut list = vec![near, sweep, near];
        insert_farthest_first(&entities, &mut list, far, &|a| {
            matches!(a, PlanAction::Collect { .. })
        });
        assert_eq!(list, vec![near, sweep, near, far]);
    }

    fn team_member() -> impl Strategy<Value = ((Capability, Role), f64, (f64, f64))> {
        let place = (0.0f64..20.0, 0.0f64..20.0);
        (capability_and_role(), 0.0f64..60.0, place)
    }

    proptest! {
        /// Whatever the lists, evening out never makes the team later, moves collects
        /// only, and only those it may (each entity is still collected once, by a picker
        /// that takes it whole; one it may not move stays with its robot), and returns
        /// the timeline of the lists it leaves.
        #[test]
        fn evening_out_never_makes_the_team_later_and_loses_no_collect(
            team in proptest::collection::vec(team_member(), 2..7),
            piles in crate::model::tests::piles(20.0, 1..3, 1..14),
            owners in proptest::collection::vec(0usize..100, 14),
            frozen in proptest::collection::vec(proptest::bool::weighted(0.3), 14),
        ) {
            let robots: Vec<(Capability, Role)> = team.iter().map(|t| t.0).collect();
            let mut m = model(&robots, &piles);
            for (robot, (_, busy, (x, y))) in m.robots.iter_mut().zip(&team) {
                robot.busy_until = *busy;
                robot.position = [*x, *y];
            }
            // Each entity to a picker that takes it whole, if the team has one.
            let mut tasks = vec![Vec::new(); robots.len()];
            for (entity, (_, count)) in piles.iter().enumerate() {
                let able: Vec<usize> = (0..robots.len())
                    .filter(|&r| robots[r].1.capacity() >= *count as usize)
                    .collect();
                if let Some(&robot) = able.get(owners[entity] % able.len().max(1)) {
                    tasks[robot].push(PlanAction::collect(entity, robots[robot].1));
                }
            }
            let before = worked_through(&m, &tasks);
            let mut evened = tasks.clone();
            let movable = |a: &PlanAction| match *a {
                PlanAction::Collect { entity, .. } => !frozen[entity as usize],
                _ => false,
            };
            let end = even_out(&m, &mut evened, &movable);
            prop_assert!(end.makespan() <= before.makespan());
            prop_assert_eq!(&end, &worked_through(&m, &evened));
            let collected = |lists: &[Vec<PlanAction>]| {
                let mut entities: Vec<u32> = lists
                    .iter()
                    .flatten()
                    .map(|a| match *a {
                        PlanAction::Collect { entity, .. } => entity,
                        _ => u32::MAX,
                    })
                    .collect();
                entities.sort_unstable();
                entities
            };
            prop_assert_eq!(collected(&evened), collected(&tasks));
            let holder = |lists: &[Vec<PlanAction>], entity: u32| {
                lists.iter().position(|list| {
                    list.iter()
                        .any(|a| matches!(*a, PlanAction::Collect { entity: e, .. } if e == entity))
                })
            };
            for entity in (0..piles.len() as u32).filter(|&e| frozen[e as usize]) {
                prop_assert_eq!(holder(&evened, entity), holder(&tasks, entity));
            }
            for (robot, list) in evened.iter().enumerate() {
                for action in list {
                    let PlanAction::Collect { entity, role } = *action else {
                        unreachable!("only collects were listed");
                    };
                    prop_assert_eq!(role, robots[robot].1, "a collect of the taker's role");
                    prop_assert!(piles[entity as usize].1 as usize <= role.capacity());
                }
            }
        }
    }
}
