//! The task rules of foraging, enforced by the world and never trusted to robots.
//!
//! Pure functions over the logical state of robots and objects: picking (reach, capacity
//! per role, one pick per trip), dropping (deposit inside the zone, release elsewhere),
//! role switching within a capability, action timers, and the end of an episode.
//! Physics lives in [`crate::physics`]; this module never moves anything.

use std::fmt;

use protocol::{Capability, EpisodeStatus, Role};

use geometry::distance;

/// Where an object is, as the rules see it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ObjectStatus {
    Free,
    Carried(usize),
    Deposited,
}

/// A robot, as the rules see it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    pub capability: Capability,
    pub role: Role,
    pub carrying: Vec<usize>,
    /// Seconds left of the current pick, drop or role switch.
    pub busy_s: f32,
    /// The role being switched to, while a switch is under way.
    pub switching_to: Option<Role>,
    pub alive: bool,
    /// Every role the robot has held, in the order first taken.
    pub roles_taken: Vec<Role>,
    pub objects_deposited: usize,
    /// Times it rejoined after being declared dead.
    pub incarnation: u8,
    /// `objects_deposited` when it last rejoined, if it did.
    pub deposited_before_rejoin: Option<usize>,
}

impl RobotState {
    pub fn new(capability: Capability) -> Self {
        let role = capability.initial_role();
        Self {
            capability,
            role,
            carrying: Vec::new(),
            busy_s: 0.0,
            switching_to: None,
            alive: true,
            roles_taken: vec![role],
            objects_deposited: 0,
            incarnation: 0,
            deposited_before_rejoin: None,
        }
    }

    /// The robot as it rejoins after being declared dead: alive, in its initial role,
    /// carrying nothing, one incarnation on; what it did before stays counted.
    pub fn rejoined(&self) -> Self {
        let mut fresh = Self::new(self.capability);
        fresh.roles_taken = self.roles_taken.clone();
        if !fresh.roles_taken.contains(&fresh.role) {
            fresh.roles_taken.push(fresh.role);
        }
        fresh.objects_deposited = self.objects_deposited;
        fresh.deposited_before_rejoin = Some(self.objects_deposited);
        fresh.incarnation = self.incarnation.wrapping_add(1);
        fresh
    }

    pub fn is_busy(&self) -> bool {
        self.busy_s > 0.0
    }

    /// Whether the plow is down: only in role S, and not while switching away from it.
    pub fn plow_enabled(&self) -> bool {
        self.alive && self.role == Role::S && self.switching_to.is_none()
    }
}

/// Why the world refused an action.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    Dead,
    Busy,
    NoCapacity(Role),
    AlreadyCarrying,
    OverCapacity { role: Role, asked: usize },
    NotFree(usize),
    OutOfReach { object: usize, distance: f32 },
    RoleNotAllowed { capability: Capability, role: Role },
    SameRole(Role),
    NothingCarried,
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::Dead => write!(f, "the robot is dead"),
            Refusal::Busy => write!(f, "the robot is still busy with a pick, drop or switch"),
            Refusal::NoCapacity(role) => write!(f, "role {} cannot pick", role.label()),
            Refusal::AlreadyCarrying => {
                write!(f, "already carrying: one pick per trip, from one place")
            }
            Refusal::OverCapacity { role, asked } => write!(
                f,
                "role {} picks at most {}, asked for {asked}",
                role.label(),
                role.capacity()
            ),
            Refusal::NotFree(object) => write!(f, "object {object} is not free"),
            Refusal::OutOfReach { object, distance } => {
                write!(f, "object {object} is {distance:.3} m away, out of reach")
            }
            Refusal::RoleNotAllowed { capability, role } => write!(
                f,
                "capability {} does not allow role {}",
                capability.label(),
                role.label()
            ),
            Refusal::SameRole(role) => write!(f, "already in role {}", role.label()),
            Refusal::NothingCarried => write!(f, "nothing to drop"),
        }
    }
}

/// Checks a pick of `wanted` objects by `robot` at `robot_position`.
/// Returns the objects to pick, all free and within `reach`.
pub fn check_pick(
    robot: &RobotState,
    robot_position: [f32; 2],
    wanted: &[usize],
    objects: &[ObjectStatus],
    object_positions: &[[f32; 2]],
    reach: f32,
) -> Result<Vec<usize>, Refusal> {
    check_can_act(robot)?;
    let capacity = robot.role.capacity();
    if capacity == 0 {
        return Err(Refusal::NoCapacity(robot.role));
    }
    if !robot.carrying.is_empty() {
        return Err(Refusal::AlreadyCarrying);
    }
    if wanted.len() > capacity {
        return Err(Refusal::OverCapacity {
            role: robot.role,
            asked: wanted.len(),
        });
    }
    for &object in wanted {
        if objects.get(object) != Some(&ObjectStatus::Free) {
            return Err(Refusal::NotFree(object));
        }
        let d = distance(robot_position, object_positions[object]);
        if d > reach {
            return Err(Refusal::OutOfReach {
                object,
                distance: d,
            });
        }
    }
    Ok(wanted.to_vec())
}

/// What a drop does, decided by where the robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropOutcome {
    /// Inside the deposit zone: the objects are counted and removed.
    Deposit,
    /// Elsewhere: the objects become free where they fall.
    Release,
}

pub fn check_drop(robot: &RobotState) -> Result<(), Refusal> {
    check_can_act(robot)?;
    if robot.carrying.is_empty() {
        return Err(Refusal::NothingCarried);
    }
    Ok(())
}

pub fn drop_outcome(
    robot_position: [f32; 2],
    deposit_center: [f32; 2],
    deposit_radius: f32,
) -> DropOutcome {
    if distance(robot_position, deposit_center) <= deposit_radius {
        DropOutcome::Deposit
    } else {
        DropOutcome::Release
    }
}

/// Checks a switch of `robot` to `role`: allowed by its capability, not carrying, not busy.
pub fn check_switch(robot: &RobotState, role: Role) -> Result<(), Refusal> {
    check_can_act(robot)?;
    if !robot.capability.allows(role) {
        return Err(Refusal::RoleNotAllowed {
            capability: robot.capability,
            role,
        });
    }
    if robot.role == role {
        return Err(Refusal::SameRole(role));
    }
    if !robot.carrying.is_empty() {
        return Err(Refusal::AlreadyCarrying);
    }
    Ok(())
}

fn check_can_act(robot: &RobotState) -> Result<(), Refusal> {
    if !robot.alive {
        return Err(Refusal::Dead);
    }
    if robot.is_busy() {
        return Err(Refusal::Busy);
    }
    Ok(())
}

/// Starts a checked role switch; it completes after `switch_time_s`.
pub fn start_switch(robot: &mut RobotState, role: Role, switch_time_s: f32) {
    robot.switching_to = Some(role);
    robot.busy_s = switch_time_s;
    if switch_time_s <= 0.0 {
        finish_switch(robot);
    }
}

/// Advances a robot's action timer by `dt`, completing a role switch when it runs out.
pub fn advance_timers(robot: &mut RobotState, dt: f32) {
    if robot.busy_s > 0.0 {
        robot.busy_s = (robot.busy_s - dt).max(0.0);
        if robot.busy_s == 0.0 {
            finish_switch(robot);
        }
    }
}

fn finish_switch(robot: &mut RobotState) {
    if let Some(role) = robot.switching_to.take() {
        robot.role = role;
        if !robot.roles_taken.contains(&role) {
            robot.roles_taken.push(role);
        }
    }
}

/// How the episode stands after a tick.
pub fn episode_status(
    deposited: usize,
    total: usize,
    sim_time_s: f64,
    time_limit_s: f32,
    robots_alive: usize,
) -> EpisodeStatus {
    if deposited == total {
        EpisodeStatus::Completed
    } else if robots_alive == 0 {
        EpisodeStatus::TeamLost
    } else if sim_time_s >= time_limit_s as f64 {
        EpisodeStatus::TimedOut
    } else {
        EpisodeStatus::Running
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REACH: f32 = 0.35;

    fn field() -> (Vec<ObjectStatus>, Vec<[f32; 2]>) {
        (
            vec![ObjectStatus::Free; 4],
            vec![[1.0, 1.0], [1.1, 1.0], [1.2, 1.1], [5.0, 5.0]],
        )
    }

    #[test]
    fn pick_succeeds_only_within_reach() {
        let (objects, positions) = field();
        let robot = RobotState::new(Capability::P2);
        assert_eq!(
            check_pick(&robot, [1.0, 1.2], &[0], &objects, &positions, REACH),
            Ok(vec![0])
        );
        assert!(matches!(
            check_pick(&robot, [1.0, 1.2], &[3], &objects, &positions, REACH),
            Err(Refusal::OutOfReach { object: 3, .. })
        ));
    }

    #[test]
    fn pick_capacity_follows_the_role() {
        let (objects, positions) = field();
        let p2 = RobotState::new(Capability::P2);
        assert_eq!(
            check_pick(&p2, [1.1, 1.2], &[0, 1], &objects, &positions, REACH),
            Ok(vec![0, 1])
        );
        let p1 = RobotState::new(Capability::P1);
        assert_eq!(
            check_pick(&p1, [1.1, 1.2], &[0, 1], &objects, &positions, REACH),
            Err(Refusal::OverCapacity {
                role: Role::P1,
                asked: 2
            })
        );
        let sweeper = RobotState::new(Capability::SweepOrPick1);
        assert_eq!(sweeper.role, Role::S);
        assert_eq!(
            check_pick(&sweeper, [1.1, 1.2], &[0], &objects, &positions, REACH),
            Err(Refusal::NoCapacity(Role::S))
        );
    }

    #[test]
    fn only_free_objects_and_one_pick_per_trip() {
        let (mut objects, positions) = field();
        objects[0] = ObjectStatus::Carried(1);
        objects[1] = ObjectStatus::Deposited;
        let mut robot = RobotState::new(Capability::P2);
        for taken in [0, 1] {
            assert_eq!(
                check_pick(&robot, [1.0, 1.1], &[taken], &objects, &positions, REACH),
                Err(Refusal::NotFree(taken))
            );
        }
        robot.carrying = vec![3];
        assert_eq!(
            check_pick(&robot, [1.2, 1.2], &[2], &objects, &positions, REACH),
            Err(Refusal::AlreadyCarrying)
        );
    }

    #[test]
    fn busy_or_dead_robots_cannot_act() {
        let (objects, positions) = field();
        let mut robot = RobotState::new(Capability::P2);
        robot.busy_s = 0.2;
        assert_eq!(
            check_pick(&robot, [1.0, 1.1], &[0], &objects, &positions, REACH),
            Err(Refusal::Busy)
        );
        robot.busy_s = 0.0;
        robot.alive = false;
        assert_eq!(check_drop(&robot), Err(Refusal::Dead));
    }

    #[test]
    fn drop_deposits_inside_the_zone_and_releases_outside() {
        assert_eq!(
            drop_outcome([5.5, 5.0], [5.0, 5.0], 1.0),
            DropOutcome::Deposit
        );
        assert_eq!(
            drop_outcome([6.5, 5.0], [5.0, 5.0], 1.0),
            DropOutcome::Release
        );
        let robot = RobotState::new(Capability::P2);
        assert_eq!(check_drop(&robot), Err(Refusal::NothingCarried));
    }

    #[test]
    fn the_plow_is_down_only_in_role_s() {
        let mut flexible = RobotState::new(Capability::SweepOrPick1);
        assert!(flexible.plow_enabled());
        start_switch(&mut flexible, Role::P1, 2.0);
        assert!(!flexible.plow_enabled(), "plow lifts as the switch starts");
        assert!(!RobotState::new(Capability::P2).plow_enabled());
        assert!(RobotState::new(Capability::S).plow_enabled());
    }

    #[test]
    fn role_switches_stay_within_capability_and_take_time() {
        let mut flexible = RobotState::new(Capability::SweepOrPick1);
        assert_eq!(check_switch(&flexible, Role::P1), Ok(()));
        assert_eq!(
            check_switch(&flexible, Role::P2),
            Err(Refusal::RoleNotAllowed {
                capability: Capability::SweepOrPick1,
                role: Role::P2
            })
        );
        assert_eq!(
            check_switch(&flexible, Role::S),
            Err(Refusal::SameRole(Role::S))
        );
        start_switch(&mut flexible, Role::P1, 1.0);
        assert_eq!(check_switch(&flexible, Role::S), Err(Refusal::Busy));
        advance_timers(&mut flexible, 0.6);
        assert_eq!(flexible.role, Role::S, "not done before the switch time");
        advance_timers(&mut flexible, 0.6);
        assert_eq!(flexible.role, Role::P1);
        assert_eq!(flexible.roles_taken, vec![Role::S, Role::P1]);

        let fixed = RobotState::new(Capability::S);
        assert!(check_switch(&fixed, Role::P1).is_err());
        let mut carrying = RobotState::new(Capability::SweepOrPick1);
        carrying.role = Role::P1;
        carrying.carrying = vec![0];
        assert_eq!(
            check_switch(&carrying, Role::S),
            Err(Refusal::AlreadyCarrying)
        );
    }

    #[test]
    fn completion_and_time_limit() {
        assert_eq!(
            episode_status(5, 5, 10.0, 600.0, 3),
            EpisodeStatus::Completed
        );
        assert_eq!(episode_status(4, 5, 10.0, 600.0, 3), EpisodeStatus::Running);
        assert_eq!(
            episode_status(4, 5, 600.0, 600.0, 3),
            EpisodeStatus::TimedOut
        );
        assert_eq!(
            episode_status(4, 5, 10.0, 600.0, 0),
            EpisodeStatus::TeamLost
        );
        assert_eq!(
            episode_status(5, 5, 700.0, 600.0, 0),
            EpisodeStatus::Completed,
            "completion wins over the limit"
        );
    }
}
