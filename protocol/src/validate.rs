//! Validation of every received message.
//!
//! A process never acts on a message it has not validated here. A rejection names the
//! field and the problem; the receiver drops the message, counts it and logs the reason.
//! Nothing in this module panics on any input.

use std::fmt;

use crate::limits::{MAX_OBJECTS, MAX_PICK, MAX_ROBOTS};
use crate::messages::{
    Action, Capability, Command, EpisodeStatus, ObjectState, Role, Sensation, Stamp,
};

/// Why a message was dropped: the field, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rejection {
    pub field: String,
    pub problem: String,
}

impl Rejection {
    fn new(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            problem: problem.into(),
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "field `{}`: {}", self.field, self.problem)
    }
}

impl std::error::Error for Rejection {}

/// A command that passed validation, with its codes decoded.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ValidCommand {
    pub robot_id: usize,
    pub pid: u32,
    pub stamp: Stamp,
    pub velocity: [f32; 2],
    pub action: ValidAction,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ValidAction {
    Move,
    /// Drive keeping the heading.
    Back,
    Pick(Vec<usize>),
    Drop,
    SwitchRole(Role),
}

/// Largest desired speed a command may carry, m/s. The world's servo clamps to the
/// scenario's `max_speed` anyway; this bound only catches garbage.
pub const MAX_COMMANDED_SPEED: f32 = 100.0;

fn finite(field: &str, values: &[f32]) -> Result<(), Rejection> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(Rejection::new(field, format!("not a finite number ({v})"))),
        None => Ok(()),
    }
}

/// Checks a command that arrived on robot `expected_robot`'s command service, for an
/// arena of `object_count` objects.
pub fn validate_command(
    command: &Command,
    expected_robot: usize,
    object_count: usize,
) -> Result<ValidCommand, Rejection> {
    let robot_id = command.robot_id as usize;
    if robot_id >= MAX_ROBOTS {
        return Err(Rejection::new(
            "robot_id",
            format!("{robot_id} is out of range (at most {})", MAX_ROBOTS - 1),
        ));
    }
    if robot_id != expected_robot {
        return Err(Rejection::new(
            "robot_id",
            format!("{robot_id} arrived on robot {expected_robot}'s command service"),
        ));
    }
    finite("velocity", &command.velocity)?;
    let [vx, vy] = command.velocity;
    if vx.hypot(vy) > MAX_COMMANDED_SPEED {
        return Err(Rejection::new(
            "velocity",
            format!("speed {} exceeds {MAX_COMMANDED_SPEED} m/s", vx.hypot(vy)),
        ));
    }
    let action = decode_action(command, object_count)?;
    Ok(ValidCommand {
        robot_id,
        pid: command.pid,
        stamp: command.stamp,
        velocity: command.velocity,
        action,
    })
}

fn decode_action(command: &Command, object_count: usize) -> Result<ValidAction, Rejection> {
    let Some(action) = Action::from_code(command.action) else {
        return Err(Rejection::new(
            "action",
            format!("unknown action code {}", command.action),
        ));
    };
    match action {
        Action::Move => Ok(ValidAction::Move),
        Action::Back => Ok(ValidAction::Back),
        Action::Drop => Ok(ValidAction::Drop),
        Action::SwitchRole => Role::from_code(command.role)
            .map(ValidAction::SwitchRole)
            .ok_or_else(|| Rejection::new("role", format!("unknown role code {}", command.role))),
        Action::Pick => decode_pick(command, object_count).map(ValidAction::Pick),
    }
}

fn decode_pick(command: &Command, object_count: usize) -> Result<Vec<usize>, Rejection> {
    let count = command.pick_count as usize;
    if count == 0 || count > MAX_PICK {
        return Err(Rejection::new(
            "pick_count",
            format!("{count} is not within 1..={MAX_PICK}"),
        ));
    }
    let objects: Vec<usize> = command.pick[..count].iter().map(|&o| o as usize).collect();
    if let Some(&bad) = objects.iter().find(|&&o| o >= object_count) {
        return Err(Rejection::new(
            "pick",
            format!("object {bad} is out of range (the arena has {object_count})"),
        ));
    }
    if count == 2 && objects[0] == objects[1] {
        return Err(Rejection::new("pick", "names the same object twice"));
    }
    Ok(objects)
}

/// Checks a sensation before a robot acts on it.
pub fn validate_sensation(sensation: &Sensation) -> Result<(), Rejection> {
    let robots = sensation.robot_count as usize;
    let objects = sensation.object_count as usize;
    if robots == 0 || robots > MAX_ROBOTS {
        return Err(Rejection::new(
            "robot_count",
            format!("{robots} is not within 1..={MAX_ROBOTS}"),
        ));
    }
    if objects > MAX_OBJECTS {
        return Err(Rejection::new(
            "object_count",
            format!("{objects} exceeds the capacity {MAX_OBJECTS}"),
        ));
    }
    if sensation.objects_deposited as usize > objects {
        return Err(Rejection::new(
            "objects_deposited",
            format!(
                "{} exceeds object_count {objects}",
                sensation.objects_deposited
            ),
        ));
    }
    if EpisodeStatus::from_code(sensation.episode).is_none() {
        return Err(Rejection::new(
            "episode",
            format!("unknown status code {}", sensation.episode),
        ));
    }
    validate_info(sensation)?;
    for (id, robot) in sensation.robots().iter().enumerate() {
        validate_robot(id, robot)?;
    }
    for (id, object) in sensation.objects().iter().enumerate() {
        validate_object(id, object, robots)?;
    }
    Ok(())
}

fn validate_info(sensation: &Sensation) -> Result<(), Rejection> {
    let info = &sensation.info;
    finite("sim_time_s", &[sensation.sim_time_s as f32])?;
    finite(
        "info",
        &[
            info.arena[0],
            info.arena[1],
            info.deposit_center[0],
            info.deposit_center[1],
            info.deposit_radius,
            info.robot_radius,
            info.object_radius,
            info.reach,
            info.max_speed,
            info.max_accel,
            info.tick_s,
            info.pick_time_s,
            info.drop_time_s,
            info.switch_time_s,
            info.time_limit_s,
        ],
    )?;
    if info.tick_s <= 0.0 || info.max_speed <= 0.0 || info.arena[0] <= 0.0 || info.arena[1] <= 0.0 {
        return Err(Rejection::new(
            "info",
            "tick_s, max_speed and arena must be positive",
        ));
    }
    Ok(())
}

fn validate_robot(id: usize, robot: &crate::messages::RobotView) -> Result<(), Rejection> {
    let field = |name: &str| format!("robots[{id}].{name}");
    finite(&field("position"), &robot.position)?;
    finite(&field("velocity"), &robot.velocity)?;
    finite(&field("heading"), &[robot.heading, robot.busy_s])?;
    let capability = Capability::from_code(robot.capability).ok_or_else(|| {
        Rejection::new(
            field("capability"),
            format!("unknown code {}", robot.capability),
        )
    })?;
    let role = Role::from_code(robot.role)
        .ok_or_else(|| Rejection::new(field("role"), format!("unknown code {}", robot.role)))?;
    if !capability.allows(role) {
        return Err(Rejection::new(
            field("role"),
            format!("{} is not allowed by {}", role.label(), capability.label()),
        ));
    }
    if Role::from_code(robot.target_role).is_none() {
        return Err(Rejection::new(
            field("target_role"),
            format!("unknown code {}", robot.target_role),
        ));
    }
    if robot.carrying as usize > MAX_PICK {
        return Err(Rejection::new(
            field("carrying"),
            format!("{} exceeds {MAX_PICK}", robot.carrying),
        ));
    }
    Ok(())
}

fn validate_object(
    id: usize,
    object: &crate::messages::ObjectView,
    robots: usize,
) -> Result<(), Rejection> {
    let field = |name: &str| format!("objects[{id}].{name}");
    finite(&field("position"), &object.position)?;
    let state = ObjectState::from_code(object.state)
        .ok_or_else(|| Rejection::new(field("state"), format!("unknown code {}", object.state)))?;
    if state == ObjectState::Carried && object.carrier as usize >= robots {
        return Err(Rejection::new(
            field("carrier"),
            format!("robot {} is out of range ({robots} robots)", object.carrier),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{ObjectView, RobotView};

    fn good_sensation() -> Sensation {
        let mut s = Sensation {
            robot_count: 2,
            object_count: 3,
            ..Sensation::default()
        };
        s.info.arena = [10.0, 10.0];
        s.info.tick_s = 0.05;
        s.info.max_speed = 0.5;
        for robot in &mut s.robots[..2] {
            *robot = RobotView {
                alive: 1,
                ..RobotView::default()
            };
        }
        s.objects[..3].fill(ObjectView::default());
        s
    }

    #[test]
    fn a_plain_command_is_accepted() {
        let valid = validate_command(&Command::drive(3, [0.1, -0.2]), 3, 10).unwrap();
        assert_eq!(valid.robot_id, 3);
        assert_eq!(valid.action, ValidAction::Move);
        let pick = validate_command(&Command::pick(3, &[4, 9]), 3, 10).unwrap();
        assert_eq!(pick.action, ValidAction::Pick(vec![4, 9]));
        let back = validate_command(&Command::back(3, [-0.1, 0.0]), 3, 10).unwrap();
        assert_eq!(back.action, ValidAction::Back);
        assert_eq!(back.velocity, [-0.1, 0.0]);
    }

    #[test]
    fn nan_velocity_is_rejected_naming_the_field() {
        let rejection = validate_command(&Command::drive(0, [f32::NAN, 0.0]), 0, 1).unwrap_err();
        assert_eq!(rejection.field, "velocity");
        assert!(rejection.to_string().contains("finite"));
        let inf = validate_command(&Command::drive(0, [0.0, f32::INFINITY]), 0, 1).unwrap_err();
        assert_eq!(inf.field, "velocity");
    }

    #[test]
    fn out_of_range_and_foreign_robot_ids_are_rejected() {
        let far = validate_command(&Command::drive(MAX_ROBOTS + 5, [0.0; 2]), 0, 1).unwrap_err();
        assert_eq!(far.field, "robot_id");
        assert!(far.problem.contains("out of range"));
        let foreign = validate_command(&Command::drive(2, [0.0; 2]), 1, 1).unwrap_err();
        assert_eq!(foreign.field, "robot_id");
    }

    #[test]
    fn over_capacity_picks_and_unknown_objects_are_rejected() {
        let mut over = Command::pick(0, &[1, 2]);
        over.pick_count = 3;
        assert_eq!(
            validate_command(&over, 0, 10).unwrap_err().field,
            "pick_count"
        );
        let unknown = Command::pick(0, &[12]);
        assert_eq!(validate_command(&unknown, 0, 10).unwrap_err().field, "pick");
        let twice = Command::pick(0, &[1, 1]);
        assert_eq!(validate_command(&twice, 0, 10).unwrap_err().field, "pick");
    }

    #[test]
    fn unknown_codes_are_rejected() {
        let mut bad_action = Command::drive(0, [0.0; 2]);
        bad_action.action = 99;
        assert_eq!(
            validate_command(&bad_action, 0, 1).unwrap_err().field,
            "action"
        );
        let mut bad_role = Command::switch_role(0, Role::S);
        bad_role.role = 7;
        assert_eq!(validate_command(&bad_role, 0, 1).unwrap_err().field, "role");
    }

    #[test]
    fn sensations_with_bad_counts_or_numbers_are_rejected() {
        assert!(validate_sensation(&good_sensation()).is_ok());

        let mut too_many = good_sensation();
        too_many.object_count = (MAX_OBJECTS + 1) as u16;
        assert_eq!(
            validate_sensation(&too_many).unwrap_err().field,
            "object_count"
        );

        let mut no_robots = good_sensation();
        no_robots.robot_count = 0;
        assert_eq!(
            validate_sensation(&no_robots).unwrap_err().field,
            "robot_count"
        );

        let mut nan = good_sensation();
        nan.objects[1].position[0] = f32::NAN;
        assert_eq!(
            validate_sensation(&nan).unwrap_err().field,
            "objects[1].position"
        );

        let mut carrier = good_sensation();
        carrier.objects[0].state = ObjectState::Carried as u8;
        carrier.objects[0].carrier = 5;
        assert_eq!(
            validate_sensation(&carrier).unwrap_err().field,
            "objects[0].carrier"
        );

        let mut role = good_sensation();
        role.robots[0].role = Role::S as u8; // a P2 robot cannot be a sweeper
        assert_eq!(
            validate_sensation(&role).unwrap_err().field,
            "robots[0].role"
        );
    }

    proptest::proptest! {
        #[test]
        fn no_command_bytes_make_validation_panic(
            robot_id: u32, vx: f32, vy: f32, action: u8, role: u8,
            pick_count: u8, p0: u16, p1: u16, expected in 0usize..MAX_ROBOTS,
            objects in 0usize..=MAX_OBJECTS,
        ) {
            let command = Command {
                robot_id, velocity: [vx, vy], action, role, pick_count,
                pick: [p0, p1], ..Command::default()
            };
            let _ = validate_command(&command, expected, objects);
        }

        #[test]
        fn no_sensation_header_makes_validation_panic(
            robot_count: u8, object_count: u16, deposited: u16, episode: u8,
            state: u8, carrier: u8, capability: u8, role: u8, x: f32,
        ) {
            let mut s = good_sensation();
            s.robot_count = robot_count;
            s.object_count = object_count;
            s.objects_deposited = deposited;
            s.episode = episode;
            s.objects[0].state = state;
            s.objects[0].carrier = carrier;
            s.robots[0].capability = capability;
            s.robots[0].role = role;
            s.robots[1].position[0] = x;
            let _ = validate_sensation(&s);
        }
    }
}
