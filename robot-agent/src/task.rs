//! Tasks, and the controller that turns a task into this tick's motor command.
//!
//! A task is what a policy asks a robot to do next: go to a point, pick objects, carry
//! what it holds to the deposit, drop, sweep along a path with the plow down, or switch
//! role. [`step`] turns the current task and the sensation into a [`Command`] and says
//! whether the task is done, so policies plan in tasks and never in velocities.

use protocol::{Command, Role, Sensation};

use crate::motion::{approach, distance, right_of_way, sub, Vec2};

#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// Drive until within `tolerance` of the point.
    GoTo { target: Vec2, tolerance: f32 },
    /// Drive to the objects and pick them (all at once, from one place).
    Pick { objects: Vec<usize> },
    /// Carry what is held into the deposit zone.
    CarryToDeposit,
    /// Drop what is held where the robot stands.
    Drop,
    /// Drive along the waypoints in order (the plow, in role S, pushes what is ahead).
    Sweep { path: Vec<Vec2>, next: usize },
    /// Switch to `role`, and wait until the switch is done.
    SwitchRole { role: Role },
}

/// How a task stands after this tick's command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Keep sending commands for this task.
    Working,
    /// The task is done; the command is a safe stop.
    Done,
    /// The task cannot be done any more (say, the object was taken).
    Failed,
}

/// This tick's command for robot `me` working on `task`.
pub fn step(task: &mut Task, sensation: &Sensation, me: usize) -> (Command, Progress) {
    let robot = &sensation.robots[me];
    let info = &sensation.info;
    let stop = Command::drive(me, [0.0, 0.0]);
    if robot.busy_s > 0.0 {
        return (stop, Progress::Working);
    }
    match task {
        Task::GoTo { target, tolerance } => {
            if distance(robot.position, *target) <= *tolerance {
                (stop, Progress::Done)
            } else {
                (drive_to(sensation, me, *target, 0.0), Progress::Working)
            }
        }
        Task::Pick { objects } => pick(sensation, me, objects),
        Task::CarryToDeposit => {
            if distance(robot.position, info.deposit_center) <= info.deposit_radius * 0.8 {
                (stop, Progress::Done)
            } else {
                (
                    drive_to(sensation, me, deposit_entry(sensation, me), 0.0),
                    Progress::Working,
                )
            }
        }
        Task::Drop => {
            if robot.carrying == 0 {
                (stop, Progress::Done)
            } else {
                (Command::drop_all(me), Progress::Working)
            }
        }
        Task::Sweep { path, next } => sweep(sensation, me, path, next),
        Task::SwitchRole { role } => {
            let role = *role as u8;
            if robot.role == role {
                (stop, Progress::Done)
            } else if robot.carrying > 0 {
                (stop, Progress::Failed) // the rules refuse a switch while carrying
            } else if robot.target_role == role {
                (stop, Progress::Working) // under way
            } else {
                (
                    Command::switch_role(me, Role::from_code(role).unwrap_or(Role::P1)),
                    Progress::Working,
                )
            }
        }
    }
}

fn pick(sensation: &Sensation, me: usize, objects: &[usize]) -> (Command, Progress) {
    let robot = &sensation.robots[me];
    let info = &sensation.info;
    if robot.carrying > 0 {
        return (Command::drive(me, [0.0, 0.0]), Progress::Done);
    }
    let free = objects.iter().all(|&o| {
        o < sensation.object_count as usize
            && sensation.objects[o].state == protocol::ObjectState::Free as u8
    });
    if !free || objects.is_empty() {
        return (Command::drive(me, [0.0, 0.0]), Progress::Failed);
    }
    let positions: Vec<Vec2> = objects
        .iter()
        .map(|&o| sensation.objects[o].position)
        .collect();
    let in_reach = positions
        .iter()
        .all(|&p| distance(robot.position, p) <= info.reach * 0.9);
    if in_reach {
        return (Command::pick(me, objects), Progress::Working);
    }
    let target = centroid(&positions);
    let contact = info.robot_radius + info.object_radius + 0.02;
    let stop_at = if positions.len() > 1 { 0.0 } else { contact };
    (drive_to(sensation, me, target, stop_at), Progress::Working)
}

fn sweep(sensation: &Sensation, me: usize, path: &[Vec2], next: &mut usize) -> (Command, Progress) {
    let robot = &sensation.robots[me];
    let tolerance = sensation.info.robot_radius;
    while *next < path.len() && distance(robot.position, path[*next]) <= tolerance {
        *next += 1;
    }
    match path.get(*next) {
        None => (Command::drive(me, [0.0, 0.0]), Progress::Done),
        Some(&waypoint) => (drive_to(sensation, me, waypoint, 0.0), Progress::Working),
    }
}

/// A point halfway into the deposit zone on the robot's own side, so that robots coming
/// from different directions do not crowd its centre.
pub fn deposit_entry(sensation: &Sensation, me: usize) -> Vec2 {
    let info = &sensation.info;
    let centre = info.deposit_center;
    let position = sensation.robots[me].position;
    let d = distance(position, centre).max(1e-6);
    let k = info.deposit_radius * 0.5 / d;
    let offset = sub(position, centre);
    [centre[0] + offset[0] * k, centre[1] + offset[1] * k]
}

/// Where an idle robot waits, out of everyone's way: one slot per id on a ring between
/// the deposit zone and the walls (the golden angle spreads any number of slots), so that
/// robots still carrying objects are not walled off from the deposit.
pub fn parking_spot(sensation: &Sensation, me: usize) -> Vec2 {
    let info = &sensation.info;
    let [cx, cy] = info.deposit_center;
    let margin = info.robot_radius * 2.0;
    let room = (cx.min(info.arena[0] - cx)).min(cy.min(info.arena[1] - cy));
    let ring = info.deposit_radius + 0.6 * (room - info.deposit_radius).max(0.0);
    let angle = me as f32 * 2.399_963;
    [
        (cx + ring * angle.cos()).clamp(margin, info.arena[0] - margin),
        (cy + ring * angle.sin()).clamp(margin, info.arena[1] - margin),
    ]
}

/// Drive towards `target` within `stop_at`, with the right-of-way rule applied.
pub fn drive_to(sensation: &Sensation, me: usize, target: Vec2, stop_at: f32) -> Command {
    let info = &sensation.info;
    let robot = &sensation.robots[me];
    let desired = approach(
        robot.position,
        target,
        stop_at,
        info.max_speed,
        info.max_accel,
    );
    Command::drive(me, right_of_way(sensation, me, desired))
}

pub fn centroid(points: &[Vec2]) -> Vec2 {
    let n = points.len().max(1) as f32;
    let (x, y) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    [x / n, y / n]
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{Action, Capability, ObjectState};

    fn sensation(position: Vec2, capability: Capability, objects: &[Vec2]) -> Sensation {
        crate::fixtures::sensation(&[(position, capability)], objects)
    }

    #[test]
    fn go_to_drives_then_reports_done() {
        let s = sensation([1.0, 1.0], Capability::P2, &[]);
        let mut task = Task::GoTo {
            target: [3.0, 1.0],
            tolerance: 0.1,
        };
        let (command, progress) = step(&mut task, &s, 0);
        assert_eq!(progress, Progress::Working);
        assert!(command.velocity[0] > 0.0);
        let mut there = Task::GoTo {
            target: [1.05, 1.0],
            tolerance: 0.1,
        };
        assert_eq!(step(&mut there, &s, 0).1, Progress::Done);
    }

    #[test]
    fn pick_approaches_picks_and_fails_when_the_object_is_gone() {
        let mut s = sensation([1.0, 1.0], Capability::P1, &[[2.0, 1.0]]);
        let mut task = Task::Pick { objects: vec![0] };
        assert_eq!(step(&mut task, &s, 0).0.action, Action::Move as u8);
        s.robots[0].position = [1.75, 1.0];
        assert_eq!(step(&mut task, &s, 0).0.action, Action::Pick as u8);
        s.objects[0].state = ObjectState::Carried as u8;
        assert_eq!(step(&mut task, &s, 0).1, Progress::Failed);
        s.robots[0].carrying = 1;
        assert_eq!(step(&mut task, &s, 0).1, Progress::Done);
    }

    #[test]
    fn carry_then_drop_inside_the_deposit() {
        let mut s = sensation([8.0, 5.0], Capability::P2, &[]);
        s.robots[0].carrying = 1;
        let mut carry = Task::CarryToDeposit;
        let (command, progress) = step(&mut carry, &s, 0);
        assert_eq!(progress, Progress::Working);
        assert!(command.velocity[0] < 0.0, "heads for the deposit");
        s.robots[0].position = [5.5, 5.0];
        assert_eq!(step(&mut carry, &s, 0).1, Progress::Done);
        let mut drop = Task::Drop;
        assert_eq!(step(&mut drop, &s, 0).0.action, Action::Drop as u8);
        s.robots[0].carrying = 0;
        assert_eq!(step(&mut drop, &s, 0).1, Progress::Done);
    }

    #[test]
    fn sweep_follows_its_waypoints_in_order() {
        let mut s = sensation([1.0, 1.0], Capability::S, &[]);
        let mut task = Task::Sweep {
            path: vec![[1.05, 1.0], [3.0, 1.0], [3.0, 3.0]],
            next: 0,
        };
        let (command, _) = step(&mut task, &s, 0);
        assert!(
            command.velocity[0] > 0.0,
            "first waypoint reached, heading for the second"
        );
        assert!(matches!(task, Task::Sweep { next: 1, .. }));
        s.robots[0].position = [3.0, 3.0];
        s.robots[0].position = [3.0, 1.0];
        let (command, _) = step(&mut task, &s, 0);
        assert!(command.velocity[1] > 0.0);
        s.robots[0].position = [3.0, 3.0];
        assert_eq!(step(&mut task, &s, 0).1, Progress::Done);
    }

    #[test]
    fn switch_role_asks_once_then_waits_for_the_switch() {
        let mut s = sensation([1.0, 1.0], Capability::SweepOrPick1, &[]);
        let mut task = Task::SwitchRole { role: Role::P1 };
        assert_eq!(step(&mut task, &s, 0).0.action, Action::SwitchRole as u8);
        s.robots[0].target_role = Role::P1 as u8;
        s.robots[0].busy_s = 1.0;
        assert_eq!(step(&mut task, &s, 0).1, Progress::Working);
        s.robots[0].busy_s = 0.0;
        s.robots[0].role = Role::P1 as u8;
        assert_eq!(step(&mut task, &s, 0).1, Progress::Done);
    }
}
