//! Test fixtures shared by the robot library's unit tests.

use brain::model::PlanAction;
use brain::perception::Entity;
use brain::pipeline::TeamPlan;
use brain::plan::Plan;
use brain::sensation::View;
use protocol::{Capability, ObjectView, RobotView, Role, Sensation};

use crate::motion::Vec2;

/// A sensation of the default 10 m × 10 m arena with these robots (alive, in their initial
/// roles) and free objects.
pub fn sensation(robots: &[(Vec2, Capability)], objects: &[Vec2]) -> Sensation {
    let mut s = Sensation::default();
    s.info.arena = [10.0, 10.0];
    s.info.deposit_center = [5.0, 5.0];
    s.info.deposit_radius = 1.0;
    s.info.robot_radius = 0.15;
    s.info.object_radius = 0.05;
    s.info.reach = 0.35;
    s.info.max_speed = 0.5;
    s.info.max_accel = 1.0;
    s.info.tick_s = 0.05;
    s.robot_count = robots.len() as u8;
    s.object_count = objects.len() as u16;
    for (slot, &(position, capability)) in s.robots.iter_mut().zip(robots) {
        *slot = RobotView {
            position,
            capability: capability as u8,
            role: capability.initial_role() as u8,
            target_role: capability.initial_role() as u8,
            alive: 1,
            ..RobotView::default()
        };
    }
    for (slot, &position) in s.objects.iter_mut().zip(objects) {
        *slot = ObjectView {
            position,
            ..ObjectView::default()
        };
    }
    s
}

/// A plan made by hand over the objects of `view`: entity e holds the objects
/// `members[e]`, centred at their centroid; robot r (arena id r) has the list `tasks[r]`
/// and ends in `roles[r]`.
pub fn hand_made_plan(
    view: &View,
    members: Vec<Vec<usize>>,
    tasks: Vec<Vec<PlanAction>>,
    roles: Vec<Role>,
) -> TeamPlan {
    let position = |o: &usize| {
        view.objects
            .iter()
            .find(|seen| seen.id == *o)
            .expect("a member is in the view")
            .position
    };
    let entities = members.len();
    TeamPlan {
        entities: members
            .iter()
            .map(|ids| Entity {
                members: ids.clone(),
                center: geometry::centroid(ids.iter().map(position)),
            })
            .collect(),
        object_ids: members,
        robot_ids: (0..tasks.len()).collect(),
        plan: Plan {
            digest: 0,
            predicted_completion_s: 100.0,
            tasks,
            roles,
            sweeps_done_s: vec![0.0; entities],
            learning_episodes: 1,
            q_updates: 0,
            q_states: 0,
            best_actions: Vec::new(),
        },
    }
}
