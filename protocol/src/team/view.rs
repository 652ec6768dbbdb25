//! The lead robot's view, as it travels on the team channel (consensus mode `leader`).
//!
//! Under perception noise no two robots see the same numbers, so no two brains compute
//! the same plan. In the `leader` mode the lowest-id live robot sends what it plans on,
//! and every robot plans on exactly these numbers: the same input, the same seed, the
//! same plan. The view carries only what a plan reads that another robot may see
//! differently, or that changes from tick to tick: the free objects' positions, and each
//! robot's position, role, load, busy time and liveness. The arena's facts and the
//! robots' capabilities are common knowledge from every sensation.
//!
//! It is packed by hand, because it is the one message that grows with the arena: a
//! bitmap of the objects present, then each one's position on a grid (`u16` per
//! coordinate, 1 mm on arenas up to 65 m, far finer than the noise that makes views
//! differ), then 7 bytes per robot. 18 objects and 3 robots weigh 103 bytes before the
//! message's header. Sender and receivers decode the same bytes, so they plan on the same
//! numbers to the bit.

use serde::{Deserialize, Serialize};

use crate::limits::{MAX_OBJECTS, MAX_PICK, MAX_ROBOTS};
use crate::validate::Rejection;

/// The finest grid step, m.
pub const FINEST_STEP_M: f32 = 0.001;
const ROBOT_BYTES: usize = 7;

/// A view on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompactView {
    /// The grid step of every position, m.
    pub step_m: f32,
    /// Bit `id` set: object `id` is free in the view.
    pub present: Vec<u8>,
    /// `x, y` of each object present, by increasing id, in grid steps (`u16` LE).
    pub positions: Vec<u8>,
    /// Per robot, by id: `x, y` (`u16` LE grid steps), a flags byte (role code in bits
    /// 0–1, alive in bit 2, objects carried from bit 3 on) and the busy time in
    /// centiseconds (`u16` LE).
    pub robots: Vec<u8>,
}

/// An object of a view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewObject {
    pub id: usize,
    pub position: [f64; 2],
}

/// A robot of a view (its id is its place in the list).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewRobot {
    pub position: [f64; 2],
    /// A [`crate::Role`] code.
    pub role: u8,
    pub alive: bool,
    pub carrying: u8,
    /// Seconds until it can act again.
    pub busy_s: f64,
}

fn rejected(field: &str, problem: String) -> Rejection {
    Rejection {
        field: field.into(),
        problem,
    }
}

/// The grid step for an arena of `arena` metres: 1 mm, or coarser if `u16` steps must
/// span a larger arena.
pub fn grid_step(arena: [f32; 2]) -> f32 {
    let side = arena[0].max(arena[1]);
    FINEST_STEP_M.max(side / u16::MAX as f32)
}

fn to_grid(value: f64, step: f32) -> [u8; 2] {
    let steps = (value / step as f64).round().clamp(0.0, u16::MAX as f64);
    (steps as u16).to_le_bytes()
}

fn from_grid(bytes: [u8; 2], step: f32) -> f64 {
    u16::from_le_bytes(bytes) as f64 * step as f64
}

impl CompactView {
    /// Packs `objects` (by increasing id, below `MAX_OBJECTS`) and `robots` on a grid of
    /// `step_m`.
    pub fn pack(objects: &[ViewObject], robots: &[ViewRobot], step_m: f32) -> Self {
        let slots = objects.last().map_or(0, |o| o.id + 1);
        let mut present = vec![0u8; slots.div_ceil(8)];
        let mut positions = Vec::with_capacity(objects.len() * 4);
        for object in objects {
            present[object.id / 8] |= 1 << (object.id % 8);
            for axis in object.position {
                positions.extend(to_grid(axis, step_m));
            }
        }
        let mut packed = Vec::with_capacity(robots.len() * ROBOT_BYTES);
        for robot in robots {
            for axis in robot.position {
                packed.extend(to_grid(axis, step_m));
            }
            let carrying = robot.carrying.min(u8::MAX >> 3);
            packed.push((robot.role & 0b11) | (u8::from(robot.alive) << 2) | (carrying << 3));
            let centiseconds = (robot.busy_s * 100.0).round().clamp(0.0, u16::MAX as f64);
            packed.extend((centiseconds as u16).to_le_bytes());
        }
        Self {
            step_m,
            present,
            positions,
            robots: packed,
        }
    }

    /// The objects and robots of a received view, or what is wrong with it: counts
    /// beyond the limits, lengths that disagree, a step that is no step, a bad role.
    pub fn unpack(&self) -> Result<(Vec<ViewObject>, Vec<ViewRobot>), Rejection> {
        if !(self.step_m.is_finite() && self.step_m >= FINEST_STEP_M && self.step_m <= 1.0) {
            return Err(rejected(
                "view.step_m",
                format!("{} is outside [{FINEST_STEP_M}, 1]", self.step_m),
            ));
        }
        if self.present.len() > MAX_OBJECTS.div_ceil(8) {
            return Err(rejected(
                "view.present",
                format!("{} bytes, at most {}", self.present.len(), MAX_OBJECTS / 8),
            ));
        }
        let ids: Vec<usize> = (0..self.present.len() * 8)
            .filter(|&id| self.present[id / 8] & (1 << (id % 8)) != 0)
            .collect();
        if self.positions.len() != ids.len() * 4 {
            return Err(rejected(
                "view.positions",
                format!("{} bytes for {} objects", self.positions.len(), ids.len()),
            ));
        }
        if !self.robots.len().is_multiple_of(ROBOT_BYTES)
            || self.robots.len() > MAX_ROBOTS * ROBOT_BYTES
        {
            return Err(rejected(
                "view.robots",
                format!(
                    "{} bytes, not {ROBOT_BYTES} per robot for at most {MAX_ROBOTS} robots",
                    self.robots.len()
                ),
            ));
        }
        let step = self.step_m;
        let objects = ids
            .iter()
            .zip(self.positions.chunks_exact(4))
            .map(|(&id, p)| ViewObject {
                id,
                position: [from_grid([p[0], p[1]], step), from_grid([p[2], p[3]], step)],
            })
            .collect();
        let robots = self
            .robots
            .chunks_exact(ROBOT_BYTES)
            .map(|r| {
                let role = r[4] & 0b11;
                if crate::Role::from_code(role).is_none() {
                    return Err(rejected(
                        "view.robots.role",
                        format!("{role} is not a role code"),
                    ));
                }
                let carrying = r[4] >> 3;
                if carrying as usize > MAX_PICK {
                    return Err(rejected(
                        "view.robots.carrying",
                        format!("{carrying} exceeds {MAX_PICK}"),
                    ));
                }
                Ok(ViewRobot {
                    position: [from_grid([r[0], r[1]], step), from_grid([r[2], r[3]], step)],
                    role,
                    alive: r[4] & 0b100 != 0,
                    carrying,
                    busy_s: u16::from_le_bytes([r[5], r[6]]) as f64 / 100.0,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok((objects, robots))
    }

    pub fn validate(&self) -> Result<(), Rejection> {
        self.unpack().map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(x: f64, role: u8) -> ViewRobot {
        ViewRobot {
            position: [x, 2.0],
            role,
            alive: true,
            carrying: 2,
            busy_s: 1.25,
        }
    }

    #[test]
    fn a_view_packs_onto_its_grid_and_unpacks_the_same_for_everyone() {
        let objects = [
            ViewObject {
                id: 0,
                position: [1.2344, 9.9],
            },
            ViewObject {
                id: 17,
                position: [0.0, 4.5],
            },
        ];
        let robots = [robot(3.0, 0), robot(7.5, 2)];
        let step = grid_step([10.0, 10.0]);
        assert_eq!(step, FINEST_STEP_M);
        let view = CompactView::pack(&objects, &robots, step);
        assert_eq!(view.present.len(), 3, "17 objects' bits");
        let (o, r) = view.unpack().unwrap();
        assert_eq!(o.iter().map(|o| o.id).collect::<Vec<_>>(), vec![0, 17]);
        assert!((o[0].position[0] - 1.234).abs() < 1e-6, "{:?}", o[0]);
        assert_eq!((r[1].role, r[1].alive, r[1].carrying), (2, true, 2));
        assert_eq!(r[0].busy_s, 1.25);
        // Unpacked again and repacked, a view is a fixed point: the leader plans on the
        // same numbers as everyone.
        let again = CompactView::pack(&o, &r, step);
        assert_eq!(again, view);
        assert_eq!(again.unpack().unwrap(), (o, r));
        assert_eq!(grid_step([1000.0, 10.0]), 1000.0 / 65535.0);
    }

    #[test]
    fn a_malformed_view_names_what_is_wrong() {
        let good = CompactView::pack(&[], &[robot(1.0, 1)], FINEST_STEP_M);
        let bad = |f: fn(&mut CompactView)| {
            let mut view = good.clone();
            f(&mut view);
            view.validate().unwrap_err().field
        };
        assert_eq!(bad(|v| v.step_m = f32::NAN), "view.step_m");
        assert_eq!(bad(|v| v.present = vec![1]), "view.positions");
        assert_eq!(
            bad(|v| v.present = vec![0; MAX_OBJECTS / 8 + 1]),
            "view.present"
        );
        assert_eq!(bad(|v| v.robots.push(0)), "view.robots");
        assert_eq!(bad(|v| v.robots[4] = 3), "view.robots.role");
        assert_eq!(bad(|v| v.robots[4] = 1 | (3 << 3)), "view.robots.carrying");
        assert!(good.validate().is_ok());
    }
}
