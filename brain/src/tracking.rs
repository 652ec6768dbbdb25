//! Perception that holds still under noise (consensus modes `filter` and `leader`):
//! ES with a memory of every object by id.
//!
//! The sensation names every object, so a robot can follow each one over ticks. A still
//! object's position is the running mean of its detections (up to [`WINDOW`] of them),
//! so position noise σ shrinks to about σ / √n; a detection farther than [`GATE_SIGMAS`]
//! σ from the mean, twice in a row, means the object moved, and the track starts over
//! there. An object missed for a few ticks keeps its track (object permanence, as
//! `object_memory`); one seen carried or deposited is dropped at once. A robot's role is
//! held against misreads: a different role must be read [`ROLE_HOLD`] ticks in a row.
//! Robots' positions are not filtered: robots move.
//!
//! With a noise-free model the view passes through unchanged (bit for bit), so the
//! paper's setting is untouched.

use std::collections::BTreeMap;

use protocol::Role;

use crate::sensation::{NoiseModel, SeenObject, View};

/// Most detections averaged: σ / 8 at most, and a track still follows slow drifts.
pub const WINDOW: u32 = 64;
/// How far, in σ, a detection may fall from its track's mean and still be the same
/// still object (2-D: a still object falls farther once in about 3 000 ticks).
pub const GATE_SIGMAS: f64 = 4.0;
/// Ticks in a row a new role must be read before the view believes it. A misread falls
/// on the same wrong role every time (`sensation::sense`), so it survives this hold with
/// probability p⁵: at p = 0.1, once in 100 000 robot-ticks, about once in 20 episodes of
/// 3 robots (3 ticks let one through every episode and set the leader relearning). A true
/// switch shows 0.25 s late at 20 Hz, against a switch time of seconds.
pub const ROLE_HOLD: u32 = 5;

#[derive(Debug, Clone)]
struct Track {
    mean: [f64; 2],
    samples: u32,
    /// Detections in a row outside the gate.
    outside: u32,
    last_seen: u64,
}

#[derive(Debug, Clone, Copy)]
struct HeldRole {
    role: Role,
    /// A different role read lately, and how many ticks in a row.
    challenger: Option<(Role, u32)>,
}

#[derive(Debug, Clone)]
pub struct Tracker {
    noise: NoiseModel,
    hold_ticks: u64,
    tracks: BTreeMap<usize, Track>,
    roles: Vec<HeldRole>,
    /// Views observed since the tracker was made or reset.
    observed: u64,
}

impl Tracker {
    /// A tracker for a robot perceiving through `noise`; a missed object is held
    /// `hold_ticks`.
    pub fn new(noise: NoiseModel, hold_ticks: u64) -> Self {
        Self {
            noise,
            hold_ticks,
            tracks: BTreeMap::new(),
            roles: Vec::new(),
            observed: 0,
        }
    }

    /// How many views it has observed since it was made or reset: how much a filtered
    /// position has averaged at most.
    pub fn observed(&self) -> u64 {
        self.observed
    }

    /// Forgets everything (the world went back in time).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.roles.clear();
        self.observed = 0;
    }

    /// The filtered view of this tick's (noisy) `view`.
    pub fn observe(&mut self, mut view: View) -> View {
        self.observed += 1;
        for id in &view.taken {
            self.tracks.remove(id);
        }
        for object in &view.objects {
            self.follow(object, view.tick);
        }
        let hold = self.hold_ticks;
        self.tracks
            .retain(|_, track| view.tick.saturating_sub(track.last_seen) <= hold);
        view.objects = self
            .tracks
            .iter()
            .map(|(&id, track)| SeenObject {
                id,
                position: track.mean,
            })
            .collect();
        self.hold_roles(&mut view);
        view
    }

    fn follow(&mut self, object: &SeenObject, tick: u64) {
        let fresh = Track {
            mean: object.position,
            samples: 1,
            outside: 0,
            last_seen: tick,
        };
        let sigma = self.noise.position_sigma;
        let Some(track) = self.tracks.get_mut(&object.id) else {
            self.tracks.insert(object.id, fresh);
            return;
        };
        track.last_seen = tick;
        if sigma == 0.0 {
            track.mean = object.position;
            return;
        }
        let offset = geometry::distance(track.mean, object.position);
        if offset > GATE_SIGMAS * sigma {
            track.outside += 1;
            if track.outside >= 2 {
                *track = fresh;
            }
            return;
        }
        track.outside = 0;
        track.samples = (track.samples + 1).min(WINDOW);
        let weight = 1.0 / track.samples as f64;
        for axis in 0..2 {
            track.mean[axis] += (object.position[axis] - track.mean[axis]) * weight;
        }
    }

    fn hold_roles(&mut self, view: &mut View) {
        if self.noise.role_misread_probability == 0.0 {
            return;
        }
        if self.roles.len() != view.robots.len() {
            self.roles = view
                .robots
                .iter()
                .map(|r| HeldRole {
                    role: r.role,
                    challenger: None,
                })
                .collect();
        }
        for (held, robot) in self.roles.iter_mut().zip(view.robots.iter_mut()) {
            if robot.role == held.role {
                held.challenger = None;
            } else {
                let streak = match held.challenger {
                    Some((role, n)) if role == robot.role => n + 1,
                    _ => 1,
                };
                if streak >= ROLE_HOLD {
                    held.role = robot.role;
                    held.challenger = None;
                } else {
                    held.challenger = Some((robot.role, streak));
                }
            }
            robot.role = held.role;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensation::SeenRobot;
    use protocol::Capability;

    fn view(tick: u64, objects: &[(usize, [f64; 2])], roles: &[Role]) -> View {
        View {
            tick,
            objects: objects
                .iter()
                .map(|&(id, position)| SeenObject { id, position })
                .collect(),
            taken: Vec::new(),
            robots: roles
                .iter()
                .enumerate()
                .map(|(id, &role)| SeenRobot {
                    id,
                    position: [0.0, 0.0],
                    capability: Capability::SweepOrPick1,
                    role,
                    alive: true,
                    carrying: 0,
                    busy_s: 0.0,
                })
                .collect(),
            info: Default::default(),
        }
    }

    fn noisy(sigma: f64, misread: f64) -> NoiseModel {
        NoiseModel {
            position_sigma: sigma,
            role_misread_probability: misread,
            ..NoiseModel::default()
        }
    }

    #[test]
    fn without_noise_the_view_passes_through_bit_for_bit() {
        let mut tracker = Tracker::new(NoiseModel::default(), 5);
        for tick in 0..3 {
            let v = view(
                tick,
                &[(0, [1.0 + tick as f64, 2.0]), (3, [0.1, 0.3])],
                &[Role::S],
            );
            assert_eq!(tracker.observe(v.clone()), v);
        }
    }

    #[test]
    fn a_still_object_settles_on_the_mean_of_its_detections() {
        let mut tracker = Tracker::new(noisy(0.05, 0.0), 5);
        let readings = [[1.03, 2.0], [0.97, 2.04], [1.0, 1.96], [1.0, 2.0]];
        let mut last = None;
        for (tick, &p) in readings.iter().enumerate() {
            last = Some(tracker.observe(view(tick as u64, &[(4, p)], &[])));
        }
        let mean = last.unwrap().objects[0].position;
        assert!((mean[0] - 1.0).abs() < 1e-12 && (mean[1] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn an_object_that_moved_starts_over_after_two_detections_away() {
        let mut tracker = Tracker::new(noisy(0.01, 0.0), 5);
        tracker.observe(view(0, &[(0, [1.0, 1.0])], &[]));
        let once = tracker.observe(view(1, &[(0, [2.0, 1.0])], &[]));
        assert_eq!(once.objects[0].position, [1.0, 1.0], "one outlier is noise");
        let twice = tracker.observe(view(2, &[(0, [2.0, 1.0])], &[]));
        assert_eq!(twice.objects[0].position, [2.0, 1.0]);
    }

    #[test]
    fn a_missed_object_is_held_and_a_taken_one_dropped() {
        let mut tracker = Tracker::new(noisy(0.01, 0.0), 2);
        tracker.observe(view(0, &[(0, [1.0, 1.0]), (1, [3.0, 3.0])], &[]));
        assert_eq!(
            tracker
                .observe(view(2, &[(1, [3.0, 3.0])], &[]))
                .objects
                .len(),
            2
        );
        assert_eq!(
            tracker
                .observe(view(3, &[(1, [3.0, 3.0])], &[]))
                .objects
                .len(),
            1
        );
        let mut taken = view(4, &[], &[]);
        taken.taken = vec![1];
        assert!(tracker.observe(taken).objects.is_empty());
    }

    #[test]
    fn a_role_misread_is_held_off_until_it_persists() {
        let mut tracker = Tracker::new(noisy(0.0, 0.1), 2);
        let seen = |t: &mut Tracker, tick, role| t.observe(view(tick, &[], &[role])).robots[0].role;
        assert_eq!(seen(&mut tracker, 0, Role::S), Role::S);
        assert_eq!(seen(&mut tracker, 1, Role::P1), Role::S);
        assert_eq!(seen(&mut tracker, 2, Role::S), Role::S);
        let switch_at = 3;
        for tick in switch_at..switch_at + ROLE_HOLD as u64 - 1 {
            assert_eq!(seen(&mut tracker, tick, Role::P1), Role::S, "tick {tick}");
        }
        assert_eq!(
            seen(&mut tracker, switch_at + ROLE_HOLD as u64 - 1, Role::P1),
            Role::P1,
            "a real switch, late"
        );
    }
}
