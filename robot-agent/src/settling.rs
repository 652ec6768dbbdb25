//! Which objects have come to rest, and which sweepers are at work, read off a robot's
//! successive views.
//!
//! The relearning trigger for a sweep that landed off its target needs both: a pushed
//! pile is judged only once it lies still with no sweeper working near it. Everything
//! here comes from the views, so think-alike brains that perceive the same agree tick by
//! tick (under position noise, objects seldom look still, and the trigger rarely fires).

use std::collections::BTreeMap;

use brain::sensation::View;
use geometry::distance;
use protocol::Role;

type Point = [f64; 2];

/// Moving less than this between two views is lying still, m (at 20 ticks/s: 0.1 m/s).
pub const STILL_WITHIN: f64 = 0.005;
/// Lying still this long is at rest, s.
pub const AT_REST_S: f64 = 1.0;

#[derive(Debug, Default, Clone)]
pub struct Settling {
    /// Per object id: where it was last seen, and since when it has lain still.
    objects: BTreeMap<usize, (Point, f64)>,
    /// Sweepers (role S) that moved since the previous view, by where they are.
    sweepers_at_work: Vec<Point>,
    sweepers: BTreeMap<usize, Point>,
}

impl Settling {
    /// Takes in the view of time `now`.
    pub fn observe(&mut self, view: &View, now: f64) {
        let mut objects = BTreeMap::new();
        for object in &view.objects {
            let still_since = match self.objects.get(&object.id) {
                Some(&(last, since)) if distance(last, object.position) < STILL_WITHIN => since,
                _ => now,
            };
            objects.insert(object.id, (object.position, still_since));
        }
        self.objects = objects;
        let mut sweepers = BTreeMap::new();
        self.sweepers_at_work.clear();
        for robot in view.robots.iter().filter(|r| r.alive && r.role == Role::S) {
            let moved = self
                .sweepers
                .get(&robot.id)
                .is_some_and(|&last| distance(last, robot.position) >= STILL_WITHIN);
            if moved {
                self.sweepers_at_work.push(robot.position);
            }
            sweepers.insert(robot.id, robot.position);
        }
        self.sweepers = sweepers;
    }

    /// Whether `object` has lain still for `AT_REST_S` up to `now`.
    pub fn at_rest(&self, object: usize, now: f64) -> bool {
        self.objects
            .get(&object)
            .is_some_and(|&(_, since)| now - since >= AT_REST_S)
    }

    /// Whether a sweeper that moved at the last view is within `radius` of `p`.
    pub fn sweeper_at_work_near(&self, p: Point, radius: f64) -> bool {
        self.sweepers_at_work
            .iter()
            .any(|&s| distance(s, p) <= radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brain::sensation::{SeenObject, SeenRobot};
    use protocol::Capability;

    fn view(object_at: Point, sweeper_at: Point) -> View {
        View {
            tick: 0,
            objects: vec![SeenObject {
                id: 3,
                position: object_at,
            }],
            taken: Vec::new(),
            robots: vec![SeenRobot {
                id: 0,
                position: sweeper_at,
                capability: Capability::S,
                role: Role::S,
                alive: true,
                carrying: 0,
                busy_s: 0.0,
            }],
            info: Default::default(),
        }
    }

    #[test]
    fn an_object_is_at_rest_after_lying_still_and_a_moving_sweeper_is_at_work() {
        let mut settling = Settling::default();
        settling.observe(&view([1.0, 1.0], [0.0, 0.0]), 0.0);
        settling.observe(&view([1.1, 1.0], [0.1, 0.0]), 0.05);
        assert!(settling.sweeper_at_work_near([0.5, 0.0], 1.0));
        assert!(!settling.sweeper_at_work_near([5.0, 0.0], 1.0));
        let mut now = 0.05;
        for _ in 0..19 {
            now += 0.05;
            settling.observe(&view([1.1, 1.0], [0.1, 0.0]), now);
        }
        assert!(!settling.at_rest(3, now), "still for 0.95 s only");
        assert!(
            !settling.sweeper_at_work_near([0.5, 0.0], 1.0),
            "it stopped"
        );
        now += 0.1;
        settling.observe(&view([1.1, 1.0], [0.1, 0.0]), now);
        assert!(settling.at_rest(3, now));
        assert!(!settling.at_rest(7, now), "an object never seen");
    }
}
