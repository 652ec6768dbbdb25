//! The fixed-layout hot-path messages: sensation (world → robots) and command (robot → world).
//!
//! Both are `#[repr(C)]` and [`ZeroCopySend`], with bounded arrays sized by [`crate::limits`],
//! so they are written straight into shared memory. Small enumerations travel as `u8`
//! codes; [`crate::validate`] turns them back into the enums below, or rejects the message.

// The derive expands to `unsafe impl ZeroCopySend for …` with the trait's bare name, so
// the trait (imported with the derive macro of the same name) must be in scope.
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::limits::{MAX_OBJECTS, MAX_PICK, MAX_ROBOTS};

/// Who sent a message, when: the sender's tick and its `CLOCK_MONOTONIC` time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct Stamp {
    pub tick: u64,
    pub monotonic_ns: u64,
}

/// What a robot can be. Static for a robot's whole life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Capability {
    /// Picks up at most two objects from one place per trip.
    P2 = 0,
    /// Acts either as a sweeper S or as a single picker P1.
    SweepOrPick1 = 1,
    /// Picks up one object per trip.
    P1 = 2,
    /// Sweeps only.
    S = 3,
}

/// What a robot is doing now, always within its capability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Role {
    P2 = 0,
    P1 = 1,
    S = 2,
}

impl Capability {
    pub const ALL: [Capability; 4] = [
        Capability::P2,
        Capability::SweepOrPick1,
        Capability::P1,
        Capability::S,
    ];

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }

    /// The name used in scenario files and summaries.
    pub fn label(self) -> &'static str {
        match self {
            Capability::P2 => "P2",
            Capability::SweepOrPick1 => "S/P1",
            Capability::P1 => "P1",
            Capability::S => "S",
        }
    }

    pub fn from_label(label: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.label() == label)
    }

    /// The roles this capability allows.
    pub fn roles(self) -> &'static [Role] {
        match self {
            Capability::P2 => &[Role::P2],
            Capability::SweepOrPick1 => &[Role::S, Role::P1],
            Capability::P1 => &[Role::P1],
            Capability::S => &[Role::S],
        }
    }

    pub fn allows(self, role: Role) -> bool {
        self.roles().contains(&role)
    }

    /// The role a robot of this capability starts in.
    pub fn initial_role(self) -> Role {
        self.roles()[0]
    }
}

impl Role {
    pub const ALL: [Role; 3] = [Role::P2, Role::P1, Role::S];

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }

    pub fn label(self) -> &'static str {
        match self {
            Role::P2 => "P2",
            Role::P1 => "P1",
            Role::S => "S",
        }
    }

    /// The role's position in [`Role::ALL`] (and its wire code).
    pub fn index(self) -> usize {
        self as usize
    }

    /// How many objects one pick may take in this role.
    pub fn capacity(self) -> usize {
        match self {
            Role::P2 => 2,
            Role::P1 => 1,
            Role::S => 0,
        }
    }
}

/// Where an object is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum ObjectState {
    Free = 0,
    Carried = 1,
    Deposited = 2,
}

impl ObjectState {
    /// Every state, in code order.
    pub const ALL: [ObjectState; 3] = [Self::Free, Self::Carried, Self::Deposited];

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }
}

/// How the episode stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum EpisodeStatus {
    Running = 0,
    /// Every object was deposited.
    Completed = 1,
    /// The scenario's time limit passed first.
    TimedOut = 2,
    /// No robot is left alive.
    TeamLost = 3,
}

impl EpisodeStatus {
    /// Every status, in code order.
    pub const ALL: [EpisodeStatus; 4] = [
        Self::Running,
        Self::Completed,
        Self::TimedOut,
        Self::TeamLost,
    ];

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }

    pub fn is_over(self) -> bool {
        self != EpisodeStatus::Running
    }

    /// The status as the summary spells it.
    pub fn label(self) -> &'static str {
        match self {
            EpisodeStatus::Running => "running",
            EpisodeStatus::Completed => "completed",
            EpisodeStatus::TimedOut => "timed_out",
            EpisodeStatus::TeamLost => "team_lost",
        }
    }
}

/// What a robot commands in a tick, beside its desired velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum Action {
    /// Only drive at the desired velocity.
    Move = 0,
    /// Pick the named free objects, all within reach, up to the role's capacity.
    Pick = 1,
    /// Drop everything carried: deposited inside the deposit zone, released elsewhere.
    Drop = 2,
    /// Start switching to `Command::role` (S ↔ P1 for S/P1 robots).
    SwitchRole = 3,
    /// Drive at the desired velocity without turning towards it: the robot keeps its
    /// heading, so it can back away (a sweeper leaving a pile without swinging its plow
    /// through it).
    Back = 4,
}

impl Action {
    /// Every action, in code order.
    pub const ALL: [Action; 5] = [
        Self::Move,
        Self::Pick,
        Self::Drop,
        Self::SwitchRole,
        Self::Back,
    ];

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }
}

/// The static facts of the arena and the physics that robots plan with.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct WorldInfo {
    pub arena: [f32; 2],
    pub deposit_center: [f32; 2],
    pub deposit_radius: f32,
    pub robot_radius: f32,
    pub object_radius: f32,
    /// Objects whose centre is within this distance of a robot's centre can be picked.
    pub reach: f32,
    pub max_speed: f32,
    pub max_accel: f32,
    pub tick_s: f32,
    pub pick_time_s: f32,
    pub drop_time_s: f32,
    pub switch_time_s: f32,
    pub time_limit_s: f32,
}

/// One robot as everyone sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct RobotView {
    pub position: [f32; 2],
    pub velocity: [f32; 2],
    /// Heading in radians; the plow points this way.
    pub heading: f32,
    /// Seconds left of a role switch or a pick/drop, 0 when free to act.
    pub busy_s: f32,
    pub capability: u8,
    pub role: u8,
    /// 1 while the robot is alive.
    pub alive: u8,
    /// Objects carried now.
    pub carrying: u8,
    /// The role being switched to while `busy_s` counts down a switch, else equal to `role`.
    pub target_role: u8,
    /// How many times the robot rejoined after being declared dead (wrapping): a brain
    /// that sees it change knows the team's membership changed, even if it missed the
    /// death (it was the one stopped).
    pub incarnation: u8,
    pub _reserved: [u8; 2],
}

/// One object as everyone sees it. Object ids are indices and never change.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct ObjectView {
    pub position: [f32; 2],
    pub state: u8,
    /// The carrying robot's id while `state` is `Carried`.
    pub carrier: u8,
    pub _reserved: [u8; 2],
}

/// World → robots, once per tick: everything a robot may sense.
#[derive(Debug, Clone, Copy)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct Sensation {
    pub stamp: Stamp,
    pub sim_time_s: f64,
    pub info: WorldInfo,
    pub episode: u8,
    pub robot_count: u8,
    pub object_count: u16,
    pub objects_deposited: u16,
    /// The world-server's episode epoch: 0 for the first world process of an episode, one
    /// more for each world restarted from its snapshot (robots notice the restart by it).
    pub epoch: u16,
    pub robots: [RobotView; MAX_ROBOTS],
    pub objects: [ObjectView; MAX_OBJECTS],
}

impl Default for Sensation {
    fn default() -> Self {
        Self {
            stamp: Stamp::default(),
            sim_time_s: 0.0,
            info: WorldInfo::default(),
            episode: EpisodeStatus::Running as u8,
            robot_count: 0,
            object_count: 0,
            objects_deposited: 0,
            epoch: 0,
            robots: [RobotView::default(); MAX_ROBOTS],
            objects: [ObjectView::default(); MAX_OBJECTS],
        }
    }
}

impl Sensation {
    /// The robots that exist in this arena.
    pub fn robots(&self) -> &[RobotView] {
        &self.robots[..(self.robot_count as usize).min(MAX_ROBOTS)]
    }

    /// The objects that exist in this arena, deposited ones included.
    pub fn objects(&self) -> &[ObjectView] {
        &self.objects[..(self.object_count as usize).min(MAX_OBJECTS)]
    }

    pub fn status(&self) -> EpisodeStatus {
        EpisodeStatus::from_code(self.episode).unwrap_or(EpisodeStatus::Running)
    }
}

/// Robot → world, once per tick (lockstep) or whenever it decides (realtime).
///
/// It serializes (for recordings, `crate::recording`) without its secret.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct Command {
    /// `stamp.tick` is the tick of the sensation this command answers.
    pub stamp: Stamp,
    pub robot_id: u32,
    /// The sender's process id, reported in the summary.
    pub pid: u32,
    /// Desired velocity in m/s; the world's servo tracks it with bounded force.
    pub velocity: [f32; 2],
    pub action: u8,
    /// The role to switch to, for `Action::SwitchRole`.
    pub role: u8,
    /// How many entries of `pick` are used, for `Action::Pick`.
    pub pick_count: u8,
    pub _reserved: u8,
    pub pick: [u16; MAX_PICK],
    pub _reserved2: [u8; 4],
    /// The per-episode secret the launcher gave robot `robot_id`'s process, which proves
    /// that this command comes from that process ([`RobotSecret`]); zero in-process and
    /// when the world was given no secrets. Never serialized: a recording holds none.
    #[serde(skip)]
    pub secret: RobotSecret,
}

impl Command {
    /// A command that only drives.
    pub fn drive(robot_id: usize, velocity: [f32; 2]) -> Self {
        Self {
            robot_id: robot_id as u32,
            velocity,
            action: Action::Move as u8,
            ..Self::default()
        }
    }

    /// A command that drives at `velocity` keeping the heading (backing away).
    pub fn back(robot_id: usize, velocity: [f32; 2]) -> Self {
        let mut command = Self::drive(robot_id, velocity);
        command.action = Action::Back as u8;
        command
    }

    /// Stop and pick the given objects.
    pub fn pick(robot_id: usize, objects: &[usize]) -> Self {
        let mut command = Self::drive(robot_id, [0.0, 0.0]);
        command.action = Action::Pick as u8;
        command.pick_count = objects.len().min(MAX_PICK) as u8;
        for (slot, &object) in command.pick.iter_mut().zip(objects) {
            *slot = object as u16;
        }
        command
    }

    /// Stop and drop what is carried.
    pub fn drop_all(robot_id: usize) -> Self {
        let mut command = Self::drive(robot_id, [0.0, 0.0]);
        command.action = Action::Drop as u8;
        command
    }

    /// Stop and start switching to `role`.
    pub fn switch_role(robot_id: usize, role: Role) -> Self {
        let mut command = Self::drive(robot_id, [0.0, 0.0]);
        command.action = Action::SwitchRole as u8;
        command.role = role as u8;
        command
    }
}

/// A per-episode secret of one robot: 128 random bits from the OS that the launcher hands
/// out of band to the world-server (every robot's, in [`RobotSecret::WORLD_ENV`]) and to
/// robot K's process (its own, in [`RobotSecret::ROBOT_ENV`]). Robot K stamps it into
/// every command; the world accepts robot K's commands only with robot K's secret,
/// compared in constant time ([`RobotSecret::matches`]).
///
/// It tells robot K's process from a stray, buggy or impostor process; it is no defence
/// against a process of the same user, which can read the shared memory (the command
/// samples) and the environment of the team's processes (`/proc/PID/environ`).
#[derive(Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[repr(C)]
pub struct RobotSecret(pub [u8; 16]);

impl RobotSecret {
    /// No secret: in-process, or a robot started without one.
    pub const NONE: RobotSecret = RobotSecret([0; 16]);

    /// A fresh secret per robot of a team of `robots`: 128 bits each from the OS's random
    /// source. Security, not behaviour: never seeded, never the same twice (who is robot
    /// K, docs/ARCHITECTURE.md, Identity). Every launcher makes its secrets here.
    pub fn fresh(robots: usize) -> Vec<RobotSecret> {
        use rand::RngCore;
        (0..robots)
            .map(|_| {
                let mut secret = RobotSecret::NONE;
                rand::rngs::OsRng.fill_bytes(&mut secret.0);
                secret
            })
            .collect()
    }
    /// The world-server's variable: every robot's secret in hex, comma-separated, robot 0
    /// first (at least as many as the arena has robots).
    pub const WORLD_ENV: &'static str = "THINKALIKE_ROBOT_SECRETS";
    /// A robot-agent's variable: its own secret in hex.
    pub const ROBOT_ENV: &'static str = "THINKALIKE_ROBOT_SECRET";

    /// A secret from exactly 32 hex digits.
    pub fn from_hex(hex: &str) -> Result<Self, String> {
        let hex = hex.trim();
        if !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
            // The value itself is never shown: it is a secret.
            return Err("a robot secret is 32 hex digits (got other characters)".into());
        }
        if hex.len() != 32 {
            return Err(format!(
                "a robot secret is 32 hex digits (got {} digits)",
                hex.len()
            ));
        }
        let mut bytes = [0u8; 16];
        for (byte, pair) in bytes.iter_mut().zip(hex.as_bytes().chunks(2)) {
            let pair = std::str::from_utf8(pair).map_err(|e| e.to_string())?;
            *byte = u8::from_str_radix(pair, 16).map_err(|e| e.to_string())?;
        }
        if bytes == Self::NONE.0 {
            // All zeros is what a robot started without a secret sends.
            return Err("a robot secret may not be all zeros".into());
        }
        Ok(Self(bytes))
    }

    /// Comma-separated secrets, as in [`RobotSecret::WORLD_ENV`].
    pub fn list_from_hex(list: &str) -> Result<Vec<Self>, String> {
        list.split(',')
            .enumerate()
            .map(|(robot, hex)| Self::from_hex(hex).map_err(|e| format!("robot {robot}: {e}")))
            .collect()
    }

    /// The 32 hex digits of the secret.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Whether two secrets are equal, in time independent of where they differ.
    pub fn matches(&self, other: &RobotSecret) -> bool {
        let difference = self
            .0
            .iter()
            .zip(&other.0)
            .fold(0u8, |acc, (a, b)| acc | (a ^ b));
        // Keep the compiler from turning the fold into an early-exit comparison.
        std::hint::black_box(difference) == 0
    }
}

/// Never prints the secret itself (commands are logged with `{:?}`).
impl std::fmt::Debug for RobotSecret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if *self == Self::NONE {
            f.write_str("RobotSecret(none)")
        } else {
            f.write_str("RobotSecret(..)")
        }
    }
}

/// A [`Sensation`]'s size, bytes: what the world writes into shared memory every tick
/// (at [`MAX_ROBOTS`] robots and [`MAX_OBJECTS`] objects, whatever the arena holds).
pub const SENSATION_BYTES: usize = 13408;
/// A [`Command`]'s size, bytes.
pub const COMMAND_BYTES: usize = 64;
const _: () = assert!(std::mem::size_of::<Sensation>() == SENSATION_BYTES);
const _: () = assert!(std::mem::size_of::<Command>() == COMMAND_BYTES);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secrets_round_trip_through_hex_and_compare_whole() {
        let secret = RobotSecret([
            0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88, 0x99, 0xaa, 0xbb, 0xcc, 0xdd,
            0xee, 0xff,
        ]);
        let hex = secret.to_hex();
        assert_eq!(hex, "00112233445566778899aabbccddeeff");
        assert_eq!(RobotSecret::from_hex(&hex), Ok(secret));
        assert_eq!(RobotSecret::from_hex(&hex.to_uppercase()), Ok(secret));
        assert!(secret.matches(&secret));
        for byte in 0..16 {
            let mut other = secret;
            other.0[byte] ^= 0x01;
            assert!(!secret.matches(&other), "differs in byte {byte}");
        }
        assert!(!secret.matches(&RobotSecret::NONE));
        for bad in ["", "0011", &format!("{hex}00"), &hex.replace('a', "g")] {
            assert!(RobotSecret::from_hex(bad).is_err(), "{bad:?}");
        }
        let second = RobotSecret([7; 16]);
        let list = format!("{hex},{}", second.to_hex());
        assert_eq!(RobotSecret::list_from_hex(&list), Ok(vec![secret, second]));
        let bad_list = RobotSecret::list_from_hex(&format!("{hex},xyz")).unwrap_err();
        assert!(bad_list.starts_with("robot 1:"), "{bad_list}");
        assert_eq!(format!("{secret:?}"), "RobotSecret(..)", "never printed");
        let zeros = RobotSecret::from_hex(&"0".repeat(32)).unwrap_err();
        assert!(zeros.contains("all zeros"), "{zeros}");
        let odd = RobotSecret::from_hex("s3cr3t-value-s3cr3t-value-s3cr3t").unwrap_err();
        assert!(!odd.contains("s3cr3t"), "the value is never shown: {odd}");
    }
}
