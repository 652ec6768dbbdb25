//! Tasks, and the controller that turns a task into this tick's motor command.
//!
//! A task is what a policy asks a robot to do next: go to a point, pick objects, carry
//! what it holds to the deposit, drop, sweep along a path with the plow down, or switch
//! role. [`step`] turns the current task and the sensation into a [`Command`] and says
//! whether the task is done, so policies plan in tasks and never in velocities.

use protocol::{Command, Role, Sensation};

use brain::model::SweepGeometry;

use crate::motion::{along, approach, cross, right_of_way, sub, to_f32, to_f64, unit, Vec2};
use geometry::distance;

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
    /// Push the pile at `pile` onto `target` with the plow (role S): line up behind the
    /// pile, going around it rather than through it, push, then back away from it.
    Sweep {
        pile: Vec2,
        target: Vec2,
        stage: SweepStage,
        /// Progress towards the current stage's goal, to notice a blocked sweeper.
        headway: Headway,
    },
    /// Switch to `role`, and wait until the switch is done.
    SwitchRole { role: Role },
}

impl Task {
    /// A sweep of the pile at `pile` onto `target`, from its start.
    pub fn sweep(pile: Vec2, target: Vec2) -> Self {
        Task::Sweep {
            pile,
            target,
            stage: SweepStage::Approach,
            headway: Headway::default(),
        }
    }
}

/// Where a sweep stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepStage {
    /// Heading for the line-up point, around the pile if the way runs through it.
    Approach,
    /// Beside the pile: heading straight for the line-up point.
    LineUp,
    /// Pushing the pile to the target.
    Push,
    /// Backing straight away from the landed pile, keeping the heading: turning with the
    /// pile at the plow would drag it off the target.
    BackOff,
}

/// Whether a robot still gets closer to a goal: the closest it came, and when.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Headway {
    closest: Option<(f32, f64)>,
}

/// Closer by less than this is no progress, m.
const HEADWAY_MIN_GAIN: f32 = 0.02;
/// No progress for this long is a blocked robot, s: a pile jammed against a wall, or a
/// line-up point it cannot reach.
const HEADWAY_WINDOW_S: f64 = 3.0;

impl Headway {
    /// Records the distance to the goal at time `now`; true once the robot has come no
    /// closer for `HEADWAY_WINDOW_S`.
    pub fn stalled(&mut self, distance: f32, now: f64) -> bool {
        match self.closest {
            Some((best, since)) if distance > best - HEADWAY_MIN_GAIN => {
                now - since >= HEADWAY_WINDOW_S
            }
            _ => {
                self.closest = Some((distance, now));
                false
            }
        }
    }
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
                (
                    travel(sensation, me, *target, 0.0, SPARE_NONE),
                    Progress::Working,
                )
            }
        }
        Task::Pick { objects } => pick(sensation, me, objects),
        Task::CarryToDeposit => {
            if distance(robot.position, info.deposit_center) <= info.deposit_radius * 0.8 {
                (stop, Progress::Done)
            } else {
                let entry = deposit_entry(sensation, me);
                (
                    travel(sensation, me, entry, 0.0, SPARE_NONE),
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
        Task::Sweep {
            pile,
            target,
            stage,
            headway,
        } => sweep(sensation, me, *pile, *target, stage, headway),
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
    let free = objects.iter().all(|&o| is_free(sensation, o));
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
    let target = geometry::centroid(positions.iter().copied());
    let contact = info.robot_radius + info.object_radius + 0.02;
    let stop_at = if positions.len() > 1 { 0.0 } else { contact };
    let picking = (target, info.reach);
    (
        travel(sensation, me, target, stop_at, picking),
        Progress::Working,
    )
}

/// The sweep controller. Approach: head for the line-up point behind the pile; if the
/// straight way there passes through the pile, first head for a point beside and behind
/// it, on the robot's side, so the plow does not knock the pile away. Push: drive to just
/// short of the target, so that the pile stops on it. Back off: reverse away from it. A
/// sweeper that stops getting closer to its goal (a pile jammed against a wall, a point
/// it cannot reach) moves on to the next stage from where it is.
fn sweep(
    sensation: &Sensation,
    me: usize,
    pile: Vec2,
    target: Vec2,
    stage: &mut SweepStage,
    headway: &mut Headway,
) -> (Command, Progress) {
    let info = &sensation.info;
    let here = sensation.robots[me].position;
    let now = sensation.sim_time_s;
    let arrived = |p: Vec2, headway: &mut Headway| {
        let d = distance(here, p);
        d <= info.robot_radius * 0.5 || headway.stalled(d, now)
    };
    // The planning model's geometry: it charges exactly this drive and push.
    let geometry = SweepGeometry::for_world(info);
    let clearance = geometry.line_up as f32;
    // Objects this near the pile are the pile: driving around the rest leaves them be.
    let pile_zone = (pile, clearance * 0.5);
    let dir = unit(sub(target, pile));
    let line_up = inside_arena(info, along(pile, dir, -clearance));
    if *stage == SweepStage::Approach {
        if segment_distance(here, line_up, pile) >= clearance * 0.9 {
            *stage = SweepStage::LineUp;
        } else {
            let normal = [-dir[1], dir[0]];
            let side = if cross(dir, sub(here, pile)) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            let beside = inside_arena(
                info,
                along(
                    along(pile, normal, side * clearance * 1.2),
                    dir,
                    -clearance * 0.8,
                ),
            );
            if !arrived(beside, headway) {
                return (
                    travel(sensation, me, beside, 0.0, pile_zone),
                    Progress::Working,
                );
            }
            *stage = SweepStage::LineUp;
            *headway = Headway::default();
        }
    }
    if *stage == SweepStage::LineUp {
        if !arrived(line_up, headway) {
            return (
                travel(sensation, me, line_up, 0.0, pile_zone),
                Progress::Working,
            );
        }
        *stage = SweepStage::Push;
        *headway = Headway::default();
    }
    // The plow's front is a robot radius and a bit ahead of the centre.
    if *stage == SweepStage::Push {
        let stop = along(target, dir, -(geometry.stop_short as f32));
        if !arrived(stop, headway) {
            return (drive_to(sensation, me, stop, 0.0), Progress::Working);
        }
        *stage = SweepStage::BackOff;
        *headway = Headway::default();
    }
    let way = geometry.way(to_f64(pile), to_f64(target));
    let leave = inside_arena(info, to_f32(way.left_at));
    if arrived(leave, headway) {
        return (Command::drive(me, [0.0, 0.0]), Progress::Done);
    }
    let backing = approach(here, leave, 0.0, info.max_speed, info.max_accel);
    (Command::back(me, backing), Progress::Working)
}

/// A drive to `target` (within `stop_at`) around the free objects on the way, so that
/// the hull or a lowered plow does not knock them about, except those within `spare`
/// (centre, radius): the pile a sweeper is going to push, or the objects a picker is
/// going to pick ([`SPARE_NONE`] spares nothing).
pub fn travel(
    sensation: &Sensation,
    me: usize,
    target: Vec2,
    stop_at: f32,
    spare: (Vec2, f32),
) -> Command {
    let mut command = drive_to(sensation, me, target, stop_at);
    command.velocity =
        crate::motion::steer_clear_of_objects(sensation, me, command.velocity, spare);
    command
}

/// A `spare` zone holding no object.
pub const SPARE_NONE: (Vec2, f32) = ([f32::INFINITY, f32::INFINITY], 0.0);

/// The nearest point a robot's centre can reach: a pile by a wall is lined up for as
/// far back as the wall allows.
fn inside_arena(info: &protocol::WorldInfo, p: Vec2) -> Vec2 {
    let margin = info.robot_radius * 1.5;
    [
        p[0].clamp(margin, info.arena[0] - margin),
        p[1].clamp(margin, info.arena[1] - margin),
    ]
}

/// The distance from `p` to the segment from `a` to `b`.
fn segment_distance(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    let ab = sub(b, a);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 < 1e-12 {
        0.0
    } else {
        ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2
    };
    distance(p, along(a, ab, t.clamp(0.0, 1.0)))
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

/// Whether `object` exists and lies free (not carried, not deposited).
pub fn is_free(sensation: &Sensation, object: usize) -> bool {
    object < sensation.object_count as usize
        && sensation.objects[object].state == protocol::ObjectState::Free as u8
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
    fn a_sweep_lines_up_behind_the_pile_pushes_it_to_the_target_and_backs_off() {
        let mut s = sensation([0.5, 1.0], Capability::S, &[]);
        let mut task = Task::sweep([2.0, 1.0], [4.0, 1.0]);
        let (command, progress) = step(&mut task, &s, 0);
        assert_eq!(progress, Progress::Working);
        assert!(command.velocity[0] > 0.0, "towards the line-up point");
        let line_up = 2.0 - SweepGeometry::for_world(&s.info).line_up as f32;
        s.robots[0].position = [line_up, 1.0];
        step(&mut task, &s, 0);
        assert!(matches!(
            task,
            Task::Sweep {
                stage: SweepStage::Push,
                ..
            }
        ));
        s.robots[0].position = [3.0, 1.0];
        let (command, _) = step(&mut task, &s, 0);
        assert!(command.velocity[0] > 0.0, "pushing on towards the target");
        let geometry = SweepGeometry::for_world(&s.info);
        let stop = 4.0 - geometry.stop_short as f32;
        s.robots[0].position = [stop, 1.0];
        let (command, progress) = step(&mut task, &s, 0);
        assert_eq!(progress, Progress::Working, "the pile has landed");
        assert_eq!(
            command.action,
            Action::Back as u8,
            "backing keeps the heading"
        );
        assert!(command.velocity[0] < 0.0, "away from the pile");
        s.robots[0].position = [stop - geometry.back_off as f32, 1.0];
        assert_eq!(step(&mut task, &s, 0).1, Progress::Done);
    }

    #[test]
    fn headway_notices_a_robot_that_stopped_getting_closer() {
        let mut headway = Headway::default();
        assert!(!headway.stalled(5.0, 0.0));
        assert!(!headway.stalled(4.0, 1.0), "getting closer");
        assert!(!headway.stalled(4.01, 3.5), "no closer, but not for long");
        assert!(headway.stalled(3.995, 4.0), "3 s without a 2 cm gain");
    }

    #[test]
    fn a_sweeper_beyond_the_pile_goes_around_it_not_through_it() {
        // The robot stands between the pile and the target: the way to the line-up point
        // runs through the pile.
        let s = sensation([3.0, 1.0], Capability::S, &[]);
        let mut task = Task::sweep([2.0, 1.0], [4.0, 1.0]);
        let (command, _) = step(&mut task, &s, 0);
        let [vx, vy] = command.velocity;
        assert!(vy.abs() > vx.abs() * 0.3, "it veers aside, got {vx}, {vy}");
        assert!(matches!(
            task,
            Task::Sweep {
                stage: SweepStage::Approach,
                ..
            }
        ));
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
