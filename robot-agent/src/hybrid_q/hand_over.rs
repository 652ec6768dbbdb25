//! Beyond the paper's sizes, a teammate's last collect moves to a robot that has done its
//! whole list, without a relearning, when that robot is nearer the pile than the
//! teammate's way there: straight on, or by the deposit while it still carries a load.
//!
//! The run-dry rule (`work_left`) relearns when a teammate has two collects or more
//! ahead. With one collect ahead nothing fires: in a team of 32, robots done with their
//! lists parked while a teammate delivered its load and only then set out for the last
//! far object, or drove to it from across the field. A relearning there (tried: the
//! run-dry rule counting a load carried as a collect ahead) reshuffles every robot's
//! list in the end game. Moving the one collect changes two lists and nothing else
//! (docs/PERFORMANCE.md, "The last collect handed over").
//!
//! Every robot reads the same view and knows every list (one plan, think-alike), so every
//! robot computes the same moves at the same tick and applies them to its copy of the
//! plan, whose digest is then that of the new lists. That holds where the team perceives
//! alike and decides every tick (lockstep): with perception noise on, a robot makes no
//! move (`HybridQ::hand_over_if_due`), and the team relies on its consensus mode and its
//! relearnings as before. In realtime a robot that misses a tick may miss a move the
//! others made; the triggers' overdue rule then relearns what nobody collects.

use brain::model::PlanAction;
use brain::pipeline::TeamPlan;
use brain::sensation::{SeenRobot, View};
use geometry::distance;
use protocol::Role;

use super::work_left::{ahead, done_with_its_list, Ahead, Takes};

/// A collect moved from one robot's list to the end of another's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct HandOver {
    /// The arena ids of the robot that gives the collect up and of the one that takes it.
    pub(super) from: usize,
    pub(super) to: usize,
    /// Where the collect stands in `from`'s list.
    pub(super) index: usize,
    /// The entity it collects, and the taker's role, which it is made in.
    pub(super) entity: usize,
    pub(super) role: Role,
}

impl HandOver {
    /// The collect as its taker makes it.
    pub(super) fn collect(&self) -> PlanAction {
        PlanAction::collect(self.entity, self.role)
    }
}

/// The moves due in `view`: for each robot whose list has one collect ahead (with
/// objects still free, of a pile no sweep brings objects onto), the robot that has done
/// its whole list and holds the role it leaves it in (no switch still ahead), whose role
/// takes that collect's objects in one trip, and whose way to the pile is the shortest
/// (ties by id), if that way is shorter than the giver's: to the pile, or if it carries
/// a load, to the deposit and on to the pile. Givers in id order; each taker takes one
/// collect.
///
/// Known limits (not yet measured): a collect of a pile that two lists share counts as
/// ahead for a robot that already took its part, and a collect just handed over may be
/// handed on next tick to a robot that became nearer.
///
/// The ways are straight lines at one speed, as the plan's dealing compares them
/// (`brain::plan`); a giver's drop is left out, in its favour.
pub(super) fn due(team: &TeamPlan, takes: &Takes, view: &View, sweeping: bool) -> Vec<HandOver> {
    if view.objects.is_empty() {
        return Vec::new();
    }
    let free = takes.free(view);
    let alive = || view.robots.iter().filter(|r| r.alive);
    let mut takers: Vec<&SeenRobot> = alive()
        .filter(|r| r.role.capacity() > 0 && holds_its_last_role(team, r))
        .filter(|r| done_with_its_list(team.tasks_of(r.id), &free, r, sweeping))
        .collect();
    let deposit = [
        view.info.deposit_center[0] as f64,
        view.info.deposit_center[1] as f64,
    ];
    let mut moves = Vec::new();
    for giver in alive() {
        if takers.is_empty() {
            break;
        }
        let Some(Ahead {
            index,
            entity,
            share,
        }) = only_collect_ahead(team.tasks_of(giver.id), &free)
        else {
            continue;
        };
        if takes.is_swept_onto(entity) {
            continue;
        }
        let pile = team.entities[entity].center;
        let givers_way = if giver.carrying > 0 {
            distance(giver.position, deposit) + distance(deposit, pile)
        } else {
            distance(giver.position, pile)
        };
        let nearest = takers
            .iter()
            .enumerate()
            .filter(|(_, r)| r.role.capacity() >= share)
            .map(|(i, r)| (distance(r.position, pile), r.id, i))
            .filter(|&(way, _, _)| way < givers_way)
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        if let Some((_, to, i)) = nearest {
            let taker = takers.remove(i);
            moves.push(HandOver {
                from: giver.id,
                to,
                index,
                entity,
                role: taker.role,
            });
        }
    }
    moves
}

/// Whether `robot` holds the role its list leaves it in: no switch of its list is still
/// ahead (a collect appended after a switch to S would never be made).
fn holds_its_last_role(team: &TeamPlan, robot: &SeenRobot) -> bool {
    team.role_of(robot.id) == Some(robot.role)
}

/// Of `tasks`, the one collect that still finds objects to take (`free`, per entity, as
/// `work_left` counts them); `None` if there is none or more than one.
fn only_collect_ahead(tasks: &[PlanAction], free: &[usize]) -> Option<Ahead> {
    let mut collects = ahead(tasks, free);
    let first = collects.next();
    first.filter(|_| collects.next().is_none())
}

/// `moved` made in `team`: the collect leaves its giver's list and ends its taker's, and
/// the plan's digest is that of the new lists, so that robots whose lists agree show
/// one digest however many moves each made to get there.
pub(super) fn apply(team: &mut TeamPlan, moved: &HandOver) {
    let (Some(giver), Some(taker)) = (team.slot_of(moved.from), team.slot_of(moved.to)) else {
        return;
    };
    team.plan.tasks[giver].remove(moved.index);
    team.plan.tasks[taker].push(moved.collect());
    team.plan.digest = brain::plan::digest(&team.plan.tasks, &team.plan.roles);
}

#[cfg(test)]
mod tests;
