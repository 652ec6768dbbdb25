//! The rapier2d field: walls, robots with a plow, and object discs, seen from above.
//!
//! Robots are dynamic bodies. A bounded-force velocity servo drives each one towards its
//! commanded velocity (force ≤ mass × max_accel, speed ≤ max_speed), and a bounded
//! turn-rate servo points it where it drives, unless it backs away keeping its heading
//! (`Drive::keep_heading`). Kinematic bodies would pass through walls.
//! The sweeper's plow is a second collider in front of the robot, enabled only in role S,
//! so pushed objects really move. Carried and deposited objects leave the simulation.
//! There is no gravity: the floor is the plane, and object damping stands in for friction.

use rapier2d::prelude::*;

use crate::scenario::{PhysicsSpec, Scenario};

const WALL_THICKNESS: f32 = 0.2;

/// What a robot's servos track during a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Drive {
    /// Desired velocity, m/s.
    pub velocity: [f32; 2],
    /// Keep the heading rather than turn towards the velocity: back away.
    pub keep_heading: bool,
}

impl Drive {
    pub const STOP: Drive = Drive {
        velocity: [0.0, 0.0],
        keep_heading: false,
    };

    /// Drive at `velocity`, facing where the robot goes.
    pub fn toward(velocity: [f32; 2]) -> Self {
        Drive {
            velocity,
            keep_heading: false,
        }
    }

    /// Drive at `velocity` keeping the heading.
    pub fn backing(velocity: [f32; 2]) -> Self {
        Drive {
            velocity,
            keep_heading: true,
        }
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct RobotBody {
    body: RigidBodyHandle,
    plow: ColliderHandle,
}

/// The physics of one arena. It serializes whole (rapier's `PhysicsWorld` with its
/// bodies, colliders, islands, broad and narrow phase: the contacts' impulses that warm
/// the next step's solver too), so that a snapshot resumes bit for bit.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Physics {
    world: PhysicsWorld,
    robots: Vec<RobotBody>,
    objects: Vec<RigidBodyHandle>,
    spec: PhysicsSpec,
}

/// Where a robot is and how it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: [f32; 2],
    pub velocity: [f32; 2],
    pub heading: f32,
}

fn vec2([x, y]: [f32; 2]) -> Vector {
    Vector::new(x, y)
}

fn array(v: Vector) -> [f32; 2] {
    [v.x, v.y]
}

impl Physics {
    pub fn new(scenario: &Scenario) -> Self {
        let spec = scenario.physics.clone();
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = spec.tick_s / spec.substeps as f32;
        add_walls(&mut world, scenario.arena);
        let robots = scenario
            .robots
            .iter()
            .map(|robot| add_robot(&mut world, &spec, robot.start))
            .collect();
        let objects = scenario
            .objects
            .iter()
            .map(|&p| add_object(&mut world, &spec, scenario.object_radius, p))
            .collect();
        Self {
            world,
            robots,
            objects,
            spec,
        }
    }

    /// Advances one tick: `substeps` physics steps, each with the servos re-aimed at the
    /// commanded drives (a dead robot's body has left the field and ignores its own).
    pub fn step(&mut self, commanded: &[Drive]) {
        let dt = self.world.integration_parameters.dt;
        for _ in 0..self.spec.substeps {
            for (robot, drive) in self.robots.iter().zip(commanded) {
                let body = &mut self.world.bodies[robot.body];
                if body.is_enabled() {
                    servo(body, &self.spec, drive, dt);
                }
            }
            self.world.step();
        }
    }

    pub fn robot_pose(&self, robot: usize) -> Pose {
        let body = &self.world.bodies[self.robots[robot].body];
        Pose {
            position: array(body.translation()),
            velocity: array(body.linvel()),
            heading: body.rotation().angle(),
        }
    }

    pub fn object_position(&self, object: usize) -> [f32; 2] {
        array(self.world.bodies[self.objects[object]].translation())
    }

    /// Lowers or lifts a robot's plow.
    pub fn set_plow(&mut self, robot: usize, enabled: bool) {
        let plow = &mut self.world.colliders[self.robots[robot].plow];
        if plow.is_enabled() != enabled {
            plow.set_enabled(enabled);
        }
    }

    /// Takes an object out of the simulation (picked up).
    pub fn lift_object(&mut self, object: usize) {
        self.world.bodies[self.objects[object]].set_enabled(false);
    }

    /// Puts an object back into the simulation at `position`, at rest.
    pub fn place_object(&mut self, object: usize, position: [f32; 2]) {
        let body = &mut self.world.bodies[self.objects[object]];
        body.set_translation(vec2(position), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(0.0, true);
        body.set_enabled(true);
    }

    /// Takes a dead robot's body out of the field.
    pub fn remove_robot(&mut self, robot: usize) {
        self.world.bodies[self.robots[robot].body].set_enabled(false);
    }

    /// Puts a robot that rejoins back on the field at `position`, at rest, facing +x.
    pub fn restore_robot(&mut self, robot: usize, position: [f32; 2]) {
        let body = &mut self.world.bodies[self.robots[robot].body];
        body.set_translation(vec2(position), true);
        body.set_rotation(Rotation::IDENTITY, true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(0.0, true);
        body.set_enabled(true);
    }
}

/// One servo update: a force towards the commanded velocity, bounded by mass × max_accel,
/// and, unless the heading is kept, a turn towards the direction of travel, bounded by
/// max_turn_rate.
fn servo(body: &mut RigidBody, spec: &PhysicsSpec, drive: &Drive, dt: f32) {
    let target = vec2(drive.velocity).clamp_length_max(spec.max_speed);
    let mass = body.mass();
    let force = (mass * (target - body.linvel()) / dt).clamp_length_max(mass * spec.max_accel);
    body.reset_forces(true);
    body.add_force(force, true);

    let turn = if target.length() > 0.02 && !drive.keep_heading {
        let wanted = target.y.atan2(target.x);
        let error = wrap_angle(wanted - body.rotation().angle());
        (error / dt).clamp(-spec.max_turn_rate, spec.max_turn_rate)
    } else {
        0.0
    };
    body.set_angvel(turn, true);
}

/// An angle folded into (-π, π].
pub fn wrap_angle(angle: f32) -> f32 {
    let wrapped = angle.rem_euclid(std::f32::consts::TAU);
    if wrapped > std::f32::consts::PI {
        wrapped - std::f32::consts::TAU
    } else {
        wrapped
    }
}

fn add_walls(world: &mut PhysicsWorld, [w, h]: [f32; 2]) {
    let t = WALL_THICKNESS / 2.0;
    let walls = [
        ([w / 2.0, -t], [w / 2.0 + 2.0 * t, t]),
        ([w / 2.0, h + t], [w / 2.0 + 2.0 * t, t]),
        ([-t, h / 2.0], [t, h / 2.0 + 2.0 * t]),
        ([w + t, h / 2.0], [t, h / 2.0 + 2.0 * t]),
    ];
    for (centre, [hx, hy]) in walls {
        let wall = ColliderBuilder::cuboid(hx, hy)
            .translation(vec2(centre))
            .friction(0.0)
            .build();
        world.colliders.insert(wall);
    }
}

fn add_robot(world: &mut PhysicsWorld, spec: &PhysicsSpec, start: [f32; 2]) -> RobotBody {
    let body = RigidBodyBuilder::dynamic()
        .translation(vec2(start))
        .angular_damping(0.0)
        .ccd_enabled(true)
        .build();
    let body = world.bodies.insert(body);
    let hull = ColliderBuilder::ball(spec.robot_radius)
        .mass(spec.robot_mass)
        .friction(0.0)
        .restitution(0.0)
        .build();
    world
        .colliders
        .insert_with_parent(hull, body, &mut world.bodies);
    let plow = ColliderBuilder::cuboid(spec.plow_depth / 2.0, spec.plow_width / 2.0)
        .translation(Vector::new(spec.robot_radius + spec.plow_depth / 2.0, 0.0))
        .mass(0.0)
        .friction(0.0)
        .enabled(false)
        .build();
    let plow = world
        .colliders
        .insert_with_parent(plow, body, &mut world.bodies);
    RobotBody { body, plow }
}

fn add_object(
    world: &mut PhysicsWorld,
    spec: &PhysicsSpec,
    radius: f32,
    position: [f32; 2],
) -> RigidBodyHandle {
    let body = RigidBodyBuilder::dynamic()
        .translation(vec2(position))
        .linear_damping(spec.object_damping)
        .angular_damping(spec.object_damping)
        .build();
    let body = world.bodies.insert(body);
    let disc = ColliderBuilder::ball(radius)
        .mass(spec.object_mass)
        .friction(0.2)
        .restitution(0.1)
        .build();
    world
        .colliders
        .insert_with_parent(disc, body, &mut world.bodies);
    body
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioSpec;

    fn scenario(objects: &str, robots: &str) -> Scenario {
        let text = format!(
            "[arena]\nwidth = 4.0\nheight = 4.0\n[deposit]\ncenter = [0.5, 0.5]\nradius = 0.4\n\
             [objects]\npositions = {objects}\n{robots}"
        );
        ScenarioSpec::from_toml(&text).unwrap().build(1)
    }

    fn run(physics: &mut Physics, velocity: [f32; 2], ticks: usize) {
        for _ in 0..ticks {
            physics.step(&[Drive::toward(velocity)]);
        }
    }

    #[test]
    fn the_servo_respects_speed_and_acceleration_limits() {
        let s = scenario(
            "[[3.5, 3.5]]",
            "[[robots]]\ncapability = \"P2\"\nstart = [1.0, 2.0]",
        );
        let mut physics = Physics::new(&s);
        physics.step(&[Drive::toward([5.0, 0.0])]);
        let after_one_tick = physics.robot_pose(0).velocity[0];
        let bound = s.physics.max_accel * s.physics.tick_s * 1.05;
        assert!(after_one_tick <= bound, "{after_one_tick} > {bound}");
        run(&mut physics, [5.0, 0.0], 20);
        let speed = physics.robot_pose(0).velocity[0];
        assert!((speed - s.physics.max_speed).abs() < 0.02, "speed {speed}");
    }

    #[test]
    fn a_robot_backing_away_keeps_its_heading() {
        let s = scenario(
            "[[3.5, 3.5]]",
            "[[robots]]\ncapability = \"S\"\nstart = [2.0, 2.0]",
        );
        let mut physics = Physics::new(&s);
        run(&mut physics, [0.3, 0.0], 20);
        let facing = physics.robot_pose(0).heading;
        let before = physics.robot_pose(0).position[0];
        for _ in 0..20 {
            physics.step(&[Drive::backing([-0.3, 0.0])]);
        }
        let pose = physics.robot_pose(0);
        assert!(
            pose.position[0] < before - 0.1,
            "backed away to {:?}",
            pose.position
        );
        assert!(
            (pose.heading - facing).abs() < 1e-3,
            "turned to {}",
            pose.heading
        );
        run(&mut physics, [-0.3, 0.0], 20);
        assert!(
            wrap_angle(physics.robot_pose(0).heading - facing).abs() > 2.0,
            "an ordinary drive turns towards the travel"
        );
    }

    #[test]
    fn robots_stop_at_walls() {
        let s = scenario(
            "[[3.5, 3.5]]",
            "[[robots]]\ncapability = \"P2\"\nstart = [2.0, 2.0]",
        );
        let mut physics = Physics::new(&s);
        run(&mut physics, [0.5, 0.0], 400);
        let x = physics.robot_pose(0).position[0];
        assert!(x <= 4.0 - s.physics.robot_radius + 0.01, "robot at x = {x}");
        assert!(x > 3.5, "robot should have reached the wall, at x = {x}");
    }

    #[test]
    fn the_plow_pushes_objects_only_when_lowered() {
        let robots = "[[robots]]\ncapability = \"S\"\nstart = [1.0, 2.0]";
        let s = scenario("[[1.6, 2.0]]", robots);
        let mut down = Physics::new(&s);
        down.set_plow(0, true);
        run(&mut down, [0.4, 0.0], 100);
        let pushed = down.object_position(0)[0];
        assert!(
            pushed > 2.5,
            "a lowered plow pushes the object along, got {pushed}"
        );

        // An object beside the robot's path is swept by the wide plow, missed by the hull.
        let s = scenario("[[2.0, 2.23]]", robots);
        let mut up = Physics::new(&s);
        run(&mut up, [0.4, 0.0], 100);
        assert!((up.object_position(0)[0] - 2.0).abs() < 1e-3);
        let mut down = Physics::new(&s);
        down.set_plow(0, true);
        run(&mut down, [0.4, 0.0], 100);
        assert!(down.object_position(0)[0] > 2.3);
    }

    #[test]
    fn lifted_objects_leave_the_field_and_come_back_where_placed() {
        let s = scenario(
            "[[1.5, 2.0]]",
            "[[robots]]\ncapability = \"P2\"\nstart = [1.0, 2.0]",
        );
        let mut physics = Physics::new(&s);
        physics.lift_object(0);
        run(&mut physics, [0.4, 0.0], 60);
        assert!(
            physics.robot_pose(0).position[0] > 1.6,
            "drove through the lifted object"
        );
        assert_eq!(physics.object_position(0), [1.5, 2.0]);
        physics.place_object(0, [3.0, 3.0]);
        physics.step(&[Drive::STOP]);
        let p = physics.object_position(0);
        assert!((p[0] - 3.0).abs() < 1e-3 && (p[1] - 3.0).abs() < 1e-3);
    }

    #[test]
    fn wrap_angle_folds_into_half_open_pi_range() {
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-6);
    }
}
