//! The transport abstraction: what the world and a robot exchange, whatever carries it.
//!
//! A robot sees a [`RobotLink`], the world a [`WorldLink`]. The processes carry the
//! messages over iceoryx2 shared memory (the robot-agent and world-server shells); the
//! experiments carry them in memory ([`memory`]), so that the in-process episodes run
//! the very code the processes run. A second inter-process transport only has to
//! implement these two traits.
//!
//! Every link carries the same three channels: the world's sensation (newest wins), one
//! command channel per robot, and the team channel, on which every robot and the world
//! hear every robot's [`TeamMessage`]s.

use std::sync::{Arc, Mutex, MutexGuard};

use crate::team::TeamMessage;
use crate::{Command, Sensation};

/// A robot's end of the link to the world and its team.
pub trait RobotLink {
    type Error: std::fmt::Display;

    /// The newest sensation published since the last call, if any; older ones are
    /// dropped unread (a robot answers the present, never the past).
    fn newest_sensation(&mut self) -> Result<Option<Sensation>, Self::Error>;

    /// The team messages received since the last call, in arrival order; an entry that
    /// could not be decoded is an `Err` naming the problem.
    fn team_messages(&mut self) -> Result<Vec<Result<TeamMessage, String>>, Self::Error>;

    /// Sends this robot's command for the tick in `command.stamp.tick`. The link stamps
    /// the send time (and, across processes, the process id).
    fn send_command(&mut self, command: Command) -> Result<(), Self::Error>;

    /// Sends a message to the whole team (and the world); the link stamps the send time.
    fn send_team(&mut self, message: &TeamMessage) -> Result<(), Self::Error>;
}

/// The world's end of the links to every robot.
pub trait WorldLink {
    type Error: std::fmt::Display;

    /// Publishes the sensation to every robot.
    fn publish_sensation(&mut self, sensation: &Sensation) -> Result<(), Self::Error>;

    /// The commands received since the last call, as `(robot channel, command)` in
    /// arrival order, unvalidated: the channel a command came on is the robot it must be
    /// from, which validation checks.
    fn receive_commands(&mut self) -> Result<Vec<(usize, Command)>, Self::Error>;

    /// The team messages received since the last call, as [`RobotLink::team_messages`]
    /// (the world's own announcements included).
    fn team_messages(&mut self) -> Result<Vec<Result<TeamMessage, String>>, Self::Error>;

    /// Announces a message of the world ([`crate::team::WORLD_SENDER`]) to the team; the
    /// link stamps the send time.
    fn send_team(&mut self, message: &TeamMessage) -> Result<(), Self::Error>;
}

/// An in-memory transport for in-process episodes: one shared bus, a [`WorldLink`] for
/// the world and a [`RobotLink`] per robot. Messages go through the same encoding as
/// over iceoryx2 (team messages are encoded and decoded with the codec), so limits and
/// decoding errors behave the same.
pub mod memory {
    use super::*;
    use crate::clock;

    /// Never fails: the bus lives in this process.
    #[derive(Debug)]
    pub enum Never {}

    impl std::fmt::Display for Never {
        fn fmt(&self, _: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            match *self {}
        }
    }

    #[derive(Default)]
    struct Bus {
        sensation: Option<Sensation>,
        /// Sensations published so far; each robot remembers how many it has seen.
        published: u64,
        commands: Vec<(usize, Command)>,
        /// Every encoded team message; each reader keeps its own position.
        team: Vec<Vec<u8>>,
    }

    fn lock(bus: &Mutex<Bus>) -> MutexGuard<'_, Bus> {
        // A panic elsewhere cannot leave the bus half-written: every update is one push.
        bus.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The world's end of an in-memory bus.
    pub struct MemoryWorld {
        bus: Arc<Mutex<Bus>>,
        team_read: usize,
    }

    /// A robot's end of an in-memory bus.
    pub struct MemoryRobot {
        bus: Arc<Mutex<Bus>>,
        robot: usize,
        seen: u64,
        team_read: usize,
    }

    /// A bus with the world's end and `robots` robot ends (robot k's is at index k).
    pub fn bus(robots: usize) -> (MemoryWorld, Vec<MemoryRobot>) {
        let bus = Arc::new(Mutex::new(Bus::default()));
        let ends = (0..robots)
            .map(|robot| MemoryRobot {
                bus: bus.clone(),
                robot,
                seen: 0,
                team_read: 0,
            })
            .collect();
        (MemoryWorld { bus, team_read: 0 }, ends)
    }

    impl MemoryWorld {
        /// A new end for robot `robot`, joining the bus now: it hears only what is said
        /// and published from here on, as a restarted robot process does.
        pub fn join(&self, robot: usize) -> MemoryRobot {
            let bus = lock(&self.bus);
            MemoryRobot {
                bus: self.bus.clone(),
                robot,
                seen: bus.published,
                team_read: bus.team.len(),
            }
        }
    }

    fn decode_from(team: &[Vec<u8>], read: &mut usize) -> Vec<Result<TeamMessage, String>> {
        let new = team[*read..]
            .iter()
            .map(|bytes| TeamMessage::decode(bytes).map_err(|e| e.to_string()))
            .collect();
        *read = team.len();
        new
    }

    impl WorldLink for MemoryWorld {
        type Error = Never;

        fn publish_sensation(&mut self, sensation: &Sensation) -> Result<(), Never> {
            let mut bus = lock(&self.bus);
            let mut sensation = *sensation;
            sensation.stamp.monotonic_ns = clock::monotonic_ns();
            bus.sensation = Some(sensation);
            bus.published += 1;
            Ok(())
        }

        fn receive_commands(&mut self) -> Result<Vec<(usize, Command)>, Never> {
            Ok(std::mem::take(&mut lock(&self.bus).commands))
        }

        fn team_messages(&mut self) -> Result<Vec<Result<TeamMessage, String>>, Never> {
            Ok(decode_from(&lock(&self.bus).team, &mut self.team_read))
        }

        fn send_team(&mut self, message: &TeamMessage) -> Result<(), Never> {
            publish_team(&self.bus, message);
            Ok(())
        }
    }

    /// Encodes and appends a team message, stamped with the send time. A message too
    /// large for the wire is dropped here, as iceoryx2 would refuse it.
    fn publish_team(bus: &Mutex<Bus>, message: &TeamMessage) {
        let mut message = message.clone();
        message.stamp.monotonic_ns = clock::monotonic_ns();
        if let Ok(bytes) = message.encode() {
            lock(bus).team.push(bytes);
        }
    }

    impl RobotLink for MemoryRobot {
        type Error = Never;

        fn newest_sensation(&mut self) -> Result<Option<Sensation>, Never> {
            let bus = lock(&self.bus);
            if bus.published == self.seen {
                return Ok(None);
            }
            self.seen = bus.published;
            Ok(bus.sensation)
        }

        fn team_messages(&mut self) -> Result<Vec<Result<TeamMessage, String>>, Never> {
            Ok(decode_from(&lock(&self.bus).team, &mut self.team_read))
        }

        fn send_command(&mut self, mut command: Command) -> Result<(), Never> {
            command.stamp.monotonic_ns = clock::monotonic_ns();
            lock(&self.bus).commands.push((self.robot, command));
            Ok(())
        }

        fn send_team(&mut self, message: &TeamMessage) -> Result<(), Never> {
            publish_team(&self.bus, message);
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::memory::bus;
    use super::*;
    use crate::team::TeamBody;
    use crate::Stamp;

    #[test]
    fn robots_see_only_the_newest_sensation_once() {
        let (mut world, mut robots) = bus(2);
        let mut sensation = Sensation::default();
        sensation.stamp.tick = 1;
        world.publish_sensation(&sensation).unwrap();
        sensation.stamp.tick = 2;
        world.publish_sensation(&sensation).unwrap();
        let seen = robots[0].newest_sensation().unwrap().unwrap();
        assert_eq!(seen.stamp.tick, 2);
        assert!(robots[0].newest_sensation().unwrap().is_none());
        assert_eq!(robots[1].newest_sensation().unwrap().unwrap().stamp.tick, 2);
    }

    #[test]
    fn commands_arrive_on_their_robots_channel_and_team_messages_reach_everyone() {
        let (mut world, mut robots) = bus(2);
        robots[1]
            .send_command(Command::drive(1, [0.1, 0.0]))
            .unwrap();
        let message = TeamMessage {
            sender: 0,
            seq: 0,
            stamp: Stamp::default(),
            body: TeamBody::PlanDigest { digest: 7 },
        };
        robots[0].send_team(&message).unwrap();
        let commands = world.receive_commands().unwrap();
        assert_eq!(commands.len(), 1);
        assert_eq!(commands[0].0, 1);
        assert!(world.receive_commands().unwrap().is_empty());
        for heard in [
            world.team_messages().unwrap(),
            robots[1].team_messages().unwrap(),
        ] {
            let heard: Vec<_> = heard.into_iter().map(|m| m.unwrap().body).collect();
            assert_eq!(heard, vec![message.body.clone()]);
        }
        assert!(robots[1].team_messages().unwrap().is_empty());
    }
}
