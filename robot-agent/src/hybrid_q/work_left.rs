//! What each robot's list still holds, read off the common view: beyond the paper's
//! sizes the team relearns when a robot has done its whole list while a teammate still
//! has two collects or more ahead (the plan's work has run dry for part of the team).
//!
//! Least Workload balances the lists as the plan predicts them. In a team of 32 the
//! predictions drift apart (a pile lands a little off, a trip takes longer than the
//! model's), and at the end of an episode most of the team can stand idle while a few
//! robots fetch the last objects one trip after another: nothing in Table I fires,
//! since nothing is inconsistent with the plan. Every robot knows every list (one plan,
//! think-alike) and sees the same free objects, so each computes the same work left for
//! every teammate and the team relearns together.
//!
//! A teammate's only collect left is not shared but may move, without a relearning, to
//! an idle robot nearer it (`hand_over`).
//!
//! A robot whose list held no collect is not idle *for lack of work*: a plan that gives
//! some robots nothing (fewer trips left than robots) would otherwise relearn as soon
//! as it is adopted, again and again.

use brain::model::PlanAction;
use brain::pipeline::TeamPlan;
use brain::sensation::{SeenRobot, View};

/// Two: a teammate's last collect can only be moved to an idle robot, not shared with it.
pub(super) const COLLECTS_TO_SHARE: usize = 2;

/// What a collect of each entity of a plan takes, worked out once when it is adopted.
pub(super) struct Takes {
    /// Per entity, the objects a collect of it takes (`steps::expand`): its own members,
    /// and those the plan's sweeps bring onto it. An object may be in two entities'
    /// (swept from one onto the other): a robot then looks busier, and at worst one
    /// trip's objects count as two collects ahead, for one relearning too many.
    objects: Vec<Vec<usize>>,
    /// Per entity, whether the plan's sweeps bring objects onto it.
    swept_onto: Vec<bool>,
}

impl Takes {
    pub(super) fn of(team: &TeamPlan) -> Self {
        let (objects, swept_onto) = (0..team.entities.len())
            .map(|e| {
                let swept = team.swept_into(e);
                let onto = !swept.is_empty();
                let own = team.object_ids[e].iter().copied();
                (own.chain(swept.into_iter().map(|(o, _)| o)).collect(), onto)
            })
            .unzip();
        Self {
            objects,
            swept_onto,
        }
    }

    /// The objects a collect of `entity` takes.
    pub(super) fn objects_of(&self, entity: usize) -> &[usize] {
        &self.objects[entity]
    }

    /// Whether the plan's sweeps bring objects onto `entity`.
    pub(super) fn is_swept_onto(&self, entity: usize) -> bool {
        self.swept_onto[entity]
    }

    /// Per entity, how many of the objects a collect of it takes lie free in `view`.
    pub(super) fn free(&self, view: &View) -> Vec<usize> {
        let mut lying = vec![false; view.objects.iter().map(|o| o.id + 1).max().unwrap_or(0)];
        for object in &view.objects {
            lying[object.id] = true;
        }
        let is_free = |o: &&usize| lying.get(**o).copied().unwrap_or(false);
        self.objects
            .iter()
            .map(|objects| objects.iter().filter(is_free).count())
            .collect()
    }
}

/// Whether a robot that had collects in the plan has done its whole list (no collect
/// left with objects to take, nothing carried, no sweep in its list while the plan's
/// sweeps may still run), while another robot has at least [`COLLECTS_TO_SHARE`]
/// collects ahead, with objects still out. While `sweeping`, a collect of an entity that
/// sweeps bring objects onto is not counted ahead: the pile may still be on its way, and
/// a relearning would plan on it in motion.
pub(super) fn ran_dry(team: &TeamPlan, takes: &Takes, view: &View, sweeping: bool) -> bool {
    if view.objects.is_empty() {
        return false;
    }
    let free = takes.free(view);
    let settled = |e: usize| !(sweeping && takes.is_swept_onto(e));
    let mut idle = false;
    let mut loaded = false;
    for robot in view.robots.iter().filter(|r| r.alive) {
        let tasks = team.tasks_of(robot.id);
        loaded |= collects_ahead(tasks, &free, settled) >= COLLECTS_TO_SHARE;
        idle |= done_with_its_list(tasks, &free, robot, sweeping);
    }
    idle && loaded
}

/// Whether `robot`, whose list is `tasks`, had collects in the plan and has done them
/// all: no collect left with objects to take (`free`, per entity), nothing carried, and
/// no sweep in its list while the plan's sweeps may still run.
pub(super) fn done_with_its_list(
    tasks: &[PlanAction],
    free: &[usize],
    robot: &SeenRobot,
    sweeping: bool,
) -> bool {
    let had_collects = tasks
        .iter()
        .any(|t| matches!(t, PlanAction::Collect { .. }));
    let sweeps_may_run = sweeping && tasks.iter().any(|t| matches!(t, PlanAction::Sweep { .. }));
    had_collects
        && robot.carrying == 0
        && !sweeps_may_run
        && collects_ahead(tasks, free, |_| true) == 0
}

/// How many of `tasks`' collects of entities that `count` still find objects to take
/// ([`ahead`]).
fn collects_ahead(tasks: &[PlanAction], free: &[usize], count: impl Fn(usize) -> bool) -> usize {
    ahead(tasks, free)
        .filter(|collect| count(collect.entity))
        .count()
}

/// A collect of a robot's list that still finds objects to take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ahead {
    /// Where it stands in the list.
    pub(super) index: usize,
    pub(super) entity: usize,
    /// How many objects it takes.
    pub(super) share: usize,
}

/// `tasks`' collects that still find objects to take, in list order: a collect of an
/// entity with `n` objects free (`free`, per entity) counts while the list's earlier
/// collects of it have not taken them all (each takes up to its role's capacity).
pub(super) fn ahead<'a>(
    tasks: &'a [PlanAction],
    free: &[usize],
) -> impl Iterator<Item = Ahead> + 'a {
    let mut left = free.to_vec();
    tasks.iter().enumerate().filter_map(move |(index, task)| {
        let PlanAction::Collect { entity, role } = *task else {
            return None;
        };
        let entity = entity as usize;
        let here = left.get_mut(entity).filter(|here| **here > 0)?;
        let share = (*here).min(role.capacity().max(1));
        *here -= share;
        Some(Ahead {
            index,
            entity,
            share,
        })
    })
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::fixtures::{hand_made_plan, sensation};
    use brain::sensation::sense;
    use protocol::{Capability, Role, Sensation};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    pub(in crate::hybrid_q) fn collect(entity: usize) -> PlanAction {
        PlanAction::collect(entity, Role::P2)
    }

    /// P2 robots, one per list, and `objects` lone objects 0.3 m apart, one entity each;
    /// `lists[r]` is robot r's list. The sensation, to change before it is sensed.
    pub(in crate::hybrid_q) fn plan_and_sensation(
        lists: &[Vec<PlanAction>],
        objects: usize,
    ) -> (TeamPlan, Sensation) {
        let positions: Vec<[f32; 2]> = (0..objects)
            .map(|i| [0.5 + 0.3 * (i % 30) as f32, 6.0 + 0.3 * (i / 30) as f32])
            .collect();
        let robots: Vec<([f32; 2], Capability)> = (0..lists.len())
            .map(|r| ([1.0 + r as f32, 1.0], Capability::P2))
            .collect();
        let s = sensation(&robots, &positions);
        let members = (0..objects).map(|id| vec![id]).collect();
        let roles = vec![Role::P2; lists.len()];
        let team = hand_made_plan(&view_with_taken(&s, &[]), members, lists.to_vec(), roles);
        (team, s)
    }

    /// The view of `s` with the `taken` objects deposited.
    pub(in crate::hybrid_q) fn view_with_taken(s: &Sensation, taken: &[usize]) -> View {
        let mut s = *s;
        for &o in taken {
            s.objects[o].state = protocol::ObjectState::Deposited as u8;
        }
        let config = brain::pipeline::BrainConfig::default();
        sense(&s, &config.noise, &mut ChaCha8Rng::seed_from_u64(0))
    }

    /// Whether the plan of `lists` over `objects` lone objects has run dry once the
    /// `taken` objects are deposited.
    fn ran_dry_after(lists: &[Vec<PlanAction>], objects: usize, taken: &[usize]) -> bool {
        let (team, s) = plan_and_sensation(lists, objects);
        ran_dry(&team, &Takes::of(&team), &view_with_taken(&s, taken), false)
    }

    #[test]
    fn an_idle_robot_relearns_over_a_teammate_s_two_collects() {
        let lists = [vec![collect(0)], vec![collect(1), collect(2)]];
        assert!(
            ran_dry_after(&lists, 3, &[0]),
            "robot 0 done, robot 1 has two"
        );
        assert!(
            !ran_dry_after(&lists, 3, &[0, 1]),
            "one collect left: nothing to share"
        );
        assert!(!ran_dry_after(&lists, 3, &[]), "nobody is done");
    }

    #[test]
    fn a_robot_the_plan_gives_nothing_is_not_idle_for_lack_of_work() {
        let lists = [vec![], vec![collect(0), collect(1)]];
        assert!(!ran_dry_after(&lists, 2, &[]));
    }

    #[test]
    fn a_robot_still_carrying_its_last_load_is_not_idle() {
        let lists = [vec![collect(0)], vec![collect(1), collect(2)]];
        let (team, mut s) = plan_and_sensation(&lists, 3);
        s.objects[0].state = protocol::ObjectState::Carried as u8;
        s.robots[0].carrying = 1;
        let config = brain::pipeline::BrainConfig::default();
        let view = sense(&s, &config.noise, &mut ChaCha8Rng::seed_from_u64(0));
        assert!(!ran_dry(&team, &Takes::of(&team), &view, false));
    }

    #[test]
    fn a_collect_of_an_entity_swept_later_still_has_its_objects_to_take() {
        // Robot 0 collects from entity 0 what robot 2 later sweeps onto entity 1.
        let lists = [
            vec![collect(0)],
            vec![collect(2), collect(3)],
            vec![PlanAction::Sweep { from: 0, to: 1 }],
        ];
        let (team, s) = plan_and_sensation(&lists, 4);
        let takes = Takes::of(&team);
        let view = view_with_taken(&s, &[]);
        assert!(!ran_dry(&team, &takes, &view, true));
        assert!(!ran_dry(&team, &takes, &view, false));
    }

    #[test]
    fn collects_of_a_pile_still_being_swept_are_not_counted_ahead() {
        let sweep = PlanAction::Sweep { from: 2, to: 1 };
        let lists = [vec![collect(0)], vec![collect(1), collect(3)], vec![sweep]];
        let (team, s) = plan_and_sensation(&lists, 4);
        let takes = Takes::of(&team);
        let view = view_with_taken(&s, &[0]);
        assert!(
            !ran_dry(&team, &takes, &view, true),
            "the pile is on its way"
        );
        assert!(ran_dry(&team, &takes, &view, false), "the sweeps are due");
    }

    #[test]
    fn a_second_collect_of_an_entity_counts_while_its_objects_last() {
        let all = |_| true;
        assert_eq!(collects_ahead(&[collect(0), collect(0)], &[3], all), 2);
        assert_eq!(collects_ahead(&[collect(0), collect(0)], &[2], all), 1);
        assert_eq!(collects_ahead(&[collect(0), collect(1)], &[0, 1], all), 1);
        assert_eq!(
            collects_ahead(&[collect(0), collect(1)], &[1, 1], |e| e == 1),
            1
        );
    }
}
