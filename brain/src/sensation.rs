//! ES, Environmental Sensation (section IV): the sensation turned into the robot's view.
//!
//! A view holds the objects still lying out, the other robots' positions, roles and loads,
//! and the arena's facts. Perception noise is optional, per robot, drawn from the robot's
//! own seeded RNG, in four kinds: Gaussian noise on the objects' positions (sigma, m) and
//! on the robots' positions, missed detections (a probability per object and tick) and
//! role misreads (a probability per robot and tick). With noise off
//! no random number is drawn at all, so every robot's view is identical bit for bit.

use protocol::{Capability, ObjectState, Role, Sensation, WorldInfo};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseModel {
    /// Of the objects' positions, m.
    pub position_sigma: f64,
    pub miss_probability: f64,
    pub role_misread_probability: f64,
    /// Of the robots' positions, m (its own included: localization error).
    pub robot_position_sigma: f64,
}

impl NoiseModel {
    pub fn is_off(&self) -> bool {
        self.position_sigma == 0.0
            && self.miss_probability == 0.0
            && self.role_misread_probability == 0.0
            && self.robot_position_sigma == 0.0
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SeenObject {
    pub id: usize,
    pub position: [f64; 2],
}

#[derive(Debug, Clone, PartialEq)]
pub struct SeenRobot {
    pub id: usize,
    pub position: [f64; 2],
    pub capability: Capability,
    pub role: Role,
    pub alive: bool,
    /// Objects it carries now.
    pub carrying: u32,
    /// Seconds until it can act again.
    pub busy_s: f64,
}

/// What one robot perceives of the world at one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    pub tick: u64,
    /// Free objects only: carried and deposited ones are not there to plan with.
    pub objects: Vec<SeenObject>,
    /// Ids of objects seen carried or deposited.
    pub taken: Vec<usize>,
    pub robots: Vec<SeenRobot>,
    pub info: WorldInfo,
}

/// A validated sensation's capability code (anything else reads as a sweeper).
fn capability(code: u8) -> Capability {
    Capability::from_code(code).unwrap_or(Capability::S)
}

/// A validated sensation's role code (anything else reads as a sweeper).
fn role(code: u8) -> Role {
    Role::from_code(code).unwrap_or(Role::S)
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    geometry::standard_normal_pair::<f64, _>(rng)[0]
}

/// Robot `robot`'s own noise RNG in a team seeded `team_seed`: each robot's perception
/// errs its own way, and the same way on every run.
pub fn noise_rng(team_seed: u64, robot: usize) -> ChaCha8Rng {
    use rand::SeedableRng;
    ChaCha8Rng::seed_from_u64(team_seed ^ 0x9e37_79b9_7f4a_7c15u64.wrapping_mul(robot as u64 + 1))
}

/// The view of a (validated) sensation, through `noise`.
pub fn sense(sensation: &Sensation, noise: &NoiseModel, rng: &mut ChaCha8Rng) -> View {
    let mut objects = Vec::new();
    let mut taken = Vec::new();
    for (id, object) in sensation.objects().iter().enumerate() {
        if object.state != ObjectState::Free as u8 {
            taken.push(id);
            continue;
        }
        if noise.miss_probability > 0.0 && rng.gen_bool(noise.miss_probability.min(1.0)) {
            continue;
        }
        let mut position = [object.position[0] as f64, object.position[1] as f64];
        if noise.position_sigma > 0.0 {
            position[0] += noise.position_sigma * gaussian(rng);
            position[1] += noise.position_sigma * gaussian(rng);
        }
        objects.push(SeenObject { id, position });
    }
    let robots = sensation
        .robots()
        .iter()
        .enumerate()
        .map(|(id, robot)| {
            let mut seen_role = role(robot.target_role);
            if noise.role_misread_probability > 0.0
                && rng.gen_bool(noise.role_misread_probability.min(1.0))
            {
                seen_role = Role::ALL[(seen_role.index() + 1) % 3];
            }
            let mut position = [robot.position[0] as f64, robot.position[1] as f64];
            if noise.robot_position_sigma > 0.0 {
                position[0] += noise.robot_position_sigma * gaussian(rng);
                position[1] += noise.robot_position_sigma * gaussian(rng);
            }
            SeenRobot {
                id,
                position,
                capability: capability(robot.capability),
                role: seen_role,
                alive: robot.alive == 1,
                carrying: robot.carrying as u32,
                busy_s: robot.busy_s as f64,
            }
        })
        .collect();
    View {
        tick: sensation.stamp.tick,
        objects,
        taken,
        robots,
        info: sensation.info,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{ObjectView, RobotView};
    use rand::SeedableRng;

    fn sensation() -> Sensation {
        let mut s = Sensation {
            robot_count: 2,
            object_count: 3,
            ..Sensation::default()
        };
        s.robots[0] = RobotView {
            alive: 1,
            capability: Capability::P2 as u8,
            ..RobotView::default()
        };
        s.robots[1] = RobotView {
            alive: 1,
            capability: Capability::SweepOrPick1 as u8,
            role: Role::S as u8,
            target_role: Role::S as u8,
            ..RobotView::default()
        };
        for (i, object) in s.objects[..3].iter_mut().enumerate() {
            *object = ObjectView {
                position: [i as f32, 1.0],
                ..ObjectView::default()
            };
        }
        s.objects[2].state = ObjectState::Deposited as u8;
        s
    }

    #[test]
    fn without_noise_every_robot_sees_the_same_view() {
        let s = sensation();
        let a = sense(
            &s,
            &NoiseModel::default(),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let b = sense(
            &s,
            &NoiseModel::default(),
            &mut ChaCha8Rng::seed_from_u64(2),
        );
        assert_eq!(a, b);
        assert_eq!(a.objects.len(), 2, "deposited objects are not seen");
        assert_eq!(a.robots[1].role, Role::S);
    }

    #[test]
    fn noise_comes_from_the_robots_own_rng() {
        let s = sensation();
        let noise = NoiseModel {
            position_sigma: 0.1,
            miss_probability: 0.0,
            role_misread_probability: 0.0,
            ..NoiseModel::default()
        };
        let a = sense(&s, &noise, &mut ChaCha8Rng::seed_from_u64(1));
        let again = sense(&s, &noise, &mut ChaCha8Rng::seed_from_u64(1));
        let other = sense(&s, &noise, &mut ChaCha8Rng::seed_from_u64(2));
        assert_eq!(a, again);
        assert_ne!(a.objects, other.objects);
        let blind = NoiseModel {
            miss_probability: 1.0,
            ..NoiseModel::default()
        };
        assert!(sense(&s, &blind, &mut ChaCha8Rng::seed_from_u64(1))
            .objects
            .is_empty());
        let confused = NoiseModel {
            role_misread_probability: 1.0,
            ..NoiseModel::default()
        };
        let view = sense(&s, &confused, &mut ChaCha8Rng::seed_from_u64(1));
        assert_ne!(view.robots[1].role, Role::S);
        let lost = NoiseModel {
            robot_position_sigma: 0.1,
            ..NoiseModel::default()
        };
        let view = sense(&s, &lost, &mut ChaCha8Rng::seed_from_u64(1));
        let exact = sense(
            &s,
            &NoiseModel::default(),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_ne!(view.robots[0].position, exact.robots[0].position);
        assert_eq!(
            view.objects, exact.objects,
            "robot noise leaves objects alone"
        );
    }
}
