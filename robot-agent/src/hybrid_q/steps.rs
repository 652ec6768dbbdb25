//! The robot's own list of the adopted plan as steps: each of the model's pseudo-actions
//! (collect, sweep, switch; docs/BRAIN.md, EX / RS) becomes the tasks that carry it out in
//! the field (Progressive Reschedule decided who does it and when), a collect's objects
//! chosen only when it starts.

use brain::model::PlanAction;
use brain::pipeline::TeamPlan;
use protocol::Sensation;

use super::gathering::Gathering;
use super::picks::choose;
use super::triggers::sweep_deadline;
use crate::motion::to_f32;
use crate::task::is_free;
use crate::task::Task;

/// One entry of the robot's list: a task, or a collect whose objects are chosen when it
/// starts (the entity's free members nearest the robot, up to the role's capacity).
pub(super) enum Step {
    Collect {
        members: Vec<usize>,
        capacity: usize,
        wait: Option<Gathering>,
    },
    Then(Task),
}

impl Step {
    /// The task this step starts now, and for a collect whose share one pick cannot take
    /// (its objects lie too far apart), the collect of the rest.
    pub(super) fn into_task(
        self,
        sensation: &Sensation,
        me: usize,
        pick_radius: f32,
    ) -> (Task, Option<Step>) {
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
    pub(super) fn retry(&self) -> Option<Step> {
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

    pub(super) fn any_free(&self, sensation: &Sensation) -> bool {
        self.claimed().iter().any(|&o| is_free(sensation, o))
    }

    /// Whether this is a collect whose members are all among `objects`.
    pub(super) fn collects_only(&self, objects: &[usize]) -> bool {
        matches!(self, Step::Collect { members, .. } if members.iter().all(|o| objects.contains(o)))
    }

    pub(super) fn claimed(&self) -> &[usize] {
        match self {
            Step::Collect { members, .. } => members,
            Step::Then(_) => &[],
        }
    }
}

/// How many of a collect's free members its robot takes: its capacity, or what is left.
pub(super) fn share(members: &[usize], capacity: usize, sensation: &Sensation) -> usize {
    let free = members.iter().filter(|&&o| is_free(sensation, o)).count();
    capacity.max(1).min(free)
}

/// A plan action as the robot's steps. A collect's carry and drop follow its pick only
/// if the pick succeeds (see `HybridQ::execute`).
pub(super) fn expand(action: &PlanAction, team: &TeamPlan, start_s: f64) -> Vec<Step> {
    match *action {
        PlanAction::Switch { to } => vec![Step::Then(Task::SwitchRole { role: to })],
        PlanAction::Collect { entity, role } => {
            let entity = entity as usize;
            let (swept, origins): (Vec<usize>, Vec<[f32; 2]>) = team
                .swept_into(entity)
                .into_iter()
                .map(|(o, origin)| (o, to_f32(origin)))
                .unzip();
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
                capacity: role.capacity(),
                wait,
            }]
        }
        PlanAction::Sweep { from, to } => vec![Step::Then(Task::sweep(
            to_f32(team.entities[from as usize].center),
            to_f32(team.entities[to as usize].center),
        ))],
    }
}
