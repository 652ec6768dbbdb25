//! Low-level motion: turning "go there" into a desired velocity, and a right-of-way rule.
//!
//! The arrival controller brakes in time for the acceleration limit. The right-of-way
//! rule keeps robots from deadlocking: when another robot is close ahead, the robot of
//! lower priority (higher id) yields, slowing and veering right; everyone veers right
//! around busy or stopped robots. Both robots of a head-on pair veer right, so they pass.

use geometry::distance;
use protocol::{RobotView, Sensation};

pub type Vec2 = [f32; 2];

/// A point of the brain's (f64) geometry as a motion vector.
pub fn to_f32(p: [f64; 2]) -> Vec2 {
    [p[0] as f32, p[1] as f32]
}

/// A motion vector in the brain's (f64) geometry.
pub fn to_f64(p: Vec2) -> [f64; 2] {
    [p[0] as f64, p[1] as f64]
}

pub fn add(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] + b[0], a[1] + b[1]]
}

pub fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

pub fn length(v: Vec2) -> f32 {
    v[0].hypot(v[1])
}

pub fn scale(v: Vec2, k: f32) -> Vec2 {
    [v[0] * k, v[1] * k]
}

/// `v` scaled to length 1 (a zero vector stays near zero).
pub fn unit(v: Vec2) -> Vec2 {
    let l = length(v).max(1e-6);
    [v[0] / l, v[1] / l]
}

/// The point `k` along `dir` from `p`.
pub fn along(p: Vec2, dir: Vec2, k: f32) -> Vec2 {
    [p[0] + dir[0] * k, p[1] + dir[1] * k]
}

/// The z component of `a × b`: positive when `b` lies to the left of `a`.
pub fn cross(a: Vec2, b: Vec2) -> f32 {
    a[0] * b[1] - a[1] * b[0]
}

fn rotate(v: Vec2, angle: f32) -> Vec2 {
    let (s, c) = angle.sin_cos();
    [v[0] * c - v[1] * s, v[0] * s + v[1] * c]
}

/// The velocity that takes `from` to within `stop_at` of `target`, braking in time.
pub fn approach(from: Vec2, target: Vec2, stop_at: f32, max_speed: f32, max_accel: f32) -> Vec2 {
    let offset = sub(target, from);
    let d = length(offset);
    let remaining = d - stop_at;
    if remaining <= 0.0 || d < 1e-6 {
        return [0.0, 0.0];
    }
    // Brake with 80% of the acceleration limit, to keep a margin for the servo.
    let speed = max_speed.min((2.0 * 0.8 * max_accel * remaining).sqrt());
    scale(offset, speed / d)
}

/// Adjusts robot `me`'s desired velocity for the robots around it.
pub fn right_of_way(sensation: &Sensation, me: usize, desired: Vec2) -> Vec2 {
    let robots = sensation.robots();
    let mine = &robots[me];
    let radius = sensation.info.robot_radius;
    let speed = length(desired);
    if speed < 1e-4 {
        return desired;
    }
    let heading = scale(desired, 1.0 / speed);
    let mut adjusted = desired;
    for (id, other) in robots.iter().enumerate() {
        if id == me || other.alive == 0 {
            continue;
        }
        let offset = sub(other.position, mine.position);
        let d = length(offset);
        let watch = radius * 5.0;
        if d >= watch || d < 1e-6 {
            continue;
        }
        let ahead = (offset[0] * heading[0] + offset[1] * heading[1]) / d;
        if ahead < 0.3 {
            continue; // beside or behind: not in the way
        }
        let closeness = 1.0 - (d - 2.0 * radius).max(0.0) / (watch - 2.0 * radius);
        let yields = other_has_way(other, id, me);
        let veer = if yields { 1.1 } else { 0.6 } * closeness;
        adjusted = rotate(adjusted, -veer);
        if yields {
            adjusted = scale(adjusted, 1.0 - 0.7 * closeness);
        }
    }
    adjusted
}

/// Room kept between a robot's hull and the objects it drives past, m.
const HULL_MARGIN: f32 = 0.05;

/// Steers a robot's desired velocity around free objects ahead, so that its hull, or a
/// sweeper's lowered plow, does not bulldoze objects it is only driving past. Objects
/// within `spare.1` of `spare.0` (the pile a sweeper is about to push, the objects a
/// picker is about to pick) are left alone. The most urgent object decides: the closer
/// it lies ahead, the harder the robot veers away from its side.
pub fn steer_clear_of_objects(
    sensation: &Sensation,
    me: usize,
    desired: Vec2,
    spare: (Vec2, f32),
) -> Vec2 {
    let speed = length(desired);
    if speed < 1e-4 {
        return desired;
    }
    let heading = scale(desired, 1.0 / speed);
    let here = sensation.robots[me].position;
    let info = &sensation.info;
    // What the robot sweeps across: the plow, about a reach to each side, or the hull.
    let corridor = if sensation.robots[me].role == protocol::Role::S as u8 {
        info.reach
    } else {
        info.robot_radius + info.object_radius + HULL_MARGIN
    };
    let watch = info.reach * 3.0;
    let mut veer: f32 = 0.0;
    for object in sensation.objects() {
        if object.state != protocol::ObjectState::Free as u8
            || distance(object.position, spare.0) <= spare.1
        {
            continue;
        }
        let offset = sub(object.position, here);
        let ahead = offset[0] * heading[0] + offset[1] * heading[1];
        let lateral = cross(heading, offset);
        if ahead <= 0.0 || ahead >= watch || lateral.abs() >= corridor {
            continue;
        }
        // An object to the left (lateral > 0) turns the robot right, and vice versa.
        let urgency = 1.2 * (1.0 - ahead / watch);
        let turn = if lateral > 0.0 { -urgency } else { urgency };
        if turn.abs() > veer.abs() {
            veer = turn;
        }
    }
    rotate(desired, veer)
}

/// Whether `other` (robot `other_id`) has the right of way over robot `me`.
fn other_has_way(other: &RobotView, other_id: usize, me: usize) -> bool {
    let stopped = length(other.velocity) < 0.02 || other.busy_s > 0.0;
    stopped || other_id < me
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::SPARE_NONE;
    use protocol::RobotView;

    fn sensation(robots: &[(Vec2, Vec2)]) -> Sensation {
        let mut s = Sensation::default();
        s.info.robot_radius = 0.15;
        s.robot_count = robots.len() as u8;
        for (slot, &(position, velocity)) in s.robots.iter_mut().zip(robots) {
            *slot = RobotView {
                position,
                velocity,
                alive: 1,
                ..RobotView::default()
            };
        }
        s
    }

    #[test]
    fn approach_brakes_to_a_stop_at_the_stop_distance() {
        let far = approach([0.0, 0.0], [5.0, 0.0], 0.2, 0.5, 1.0);
        assert!((far[0] - 0.5).abs() < 1e-6 && far[1] == 0.0);
        let near = approach([4.75, 0.0], [5.0, 0.0], 0.2, 0.5, 1.0);
        assert!(near[0] > 0.0 && near[0] < 0.5);
        assert_eq!(approach([4.85, 0.0], [5.0, 0.0], 0.2, 0.5, 1.0), [0.0, 0.0]);
    }

    #[test]
    fn the_lower_priority_robot_yields_in_a_head_on_meeting() {
        let s = sensation(&[([0.0, 0.0], [0.5, 0.0]), ([0.5, 0.0], [-0.5, 0.0])]);
        let first = right_of_way(&s, 0, [0.5, 0.0]);
        let second = right_of_way(&s, 1, [-0.5, 0.0]);
        assert!(
            length(second) < length(first),
            "robot 1 slows down for robot 0"
        );
        assert!(
            first[1] < 0.0,
            "robot 0 veers right (to -y when heading +x)"
        );
        assert!(
            second[1] > 0.0,
            "robot 1 veers right (to +y when heading -x)"
        );
    }

    #[test]
    fn a_sweeper_veers_around_an_object_ahead_but_not_the_spared_pile() {
        let mut s = sensation(&[([0.0, 0.0], [0.5, 0.0])]);
        s.robots[0].role = protocol::Role::S as u8;
        s.info.reach = 0.35;
        s.object_count = 1;
        s.objects[0].position = [0.5, 0.05];
        s.objects[0].state = protocol::ObjectState::Free as u8;
        let veered = steer_clear_of_objects(&s, 0, [0.5, 0.0], ([9.0, 9.0], 0.3));
        assert!(
            veered[1] < 0.0,
            "object slightly left: veer right, got {veered:?}"
        );
        let spared = steer_clear_of_objects(&s, 0, [0.5, 0.0], ([0.5, 0.0], 0.3));
        assert_eq!(spared, [0.5, 0.0], "the pile to push is not avoided");
    }

    #[test]
    fn the_hull_and_the_plow_each_keep_clear_of_what_they_would_hit() {
        let mut s = sensation(&[([0.0, 0.0], [0.5, 0.0])]);
        s.info.reach = 0.35;
        s.info.object_radius = 0.05;
        s.object_count = 1;
        s.objects[0].state = protocol::ObjectState::Free as u8;
        let ahead = [0.5, 0.0];
        s.objects[0].position = [0.5, -0.2];
        let veered = steer_clear_of_objects(&s, 0, ahead, SPARE_NONE);
        assert!(
            veered[1] > 0.0,
            "in the hull's way: veer left, got {veered:?}"
        );
        s.objects[0].position = [0.5, -0.3];
        assert_eq!(
            steer_clear_of_objects(&s, 0, ahead, SPARE_NONE),
            ahead,
            "clear of the hull"
        );
        s.robots[0].role = protocol::Role::S as u8;
        let veered = steer_clear_of_objects(&s, 0, ahead, SPARE_NONE);
        assert!(veered[1] > 0.0, "in the plow's way, got {veered:?}");
    }

    #[test]
    fn robots_beside_or_behind_do_not_matter() {
        let s = sensation(&[([0.0, 0.0], [0.5, 0.0]), ([-0.4, 0.0], [0.5, 0.0])]);
        assert!(
            right_of_way(&s, 1, [0.5, 0.0])[1] != 0.0,
            "robot 0 is ahead of robot 1"
        );
        assert_eq!(right_of_way(&s, 0, [0.5, 0.0]), [0.5, 0.0]);
    }
}
