//! One robot's turn, over any transport: the loop body the robot-agent process and the
//! in-process experiments share.
//!
//! A turn reads the team channel (a goal switch is handed to the policy, unless its
//! `from_tick` is already past: a tick this robot answered), takes the
//! newest sensation, validates it, and — once per tick — asks the policy for a command,
//! sends it, and announces the plan digest whenever it changes. The first answer is
//! preceded by a hello naming the policy. Waiting, clocks and timeouts belong to the
//! caller: the process waits on iceoryx2 events, the experiments call turns in lockstep.

use protocol::team::{TeamBody, TeamMessage};
use protocol::transport::RobotLink;
use protocol::validate::{validate_sensation, Rejection};
use protocol::{Sensation, Stamp};
use tracing::{info, warn};

use crate::policy::Policy;

/// What one turn did.
#[derive(Debug, Clone, PartialEq)]
pub enum Turn {
    /// No new sensation.
    Quiet,
    /// A sensation again for a tick already answered (the world re-sends while it waits).
    AlreadyAnswered,
    /// Answered the sensation of `tick`.
    Answered { tick: u64 },
    /// Declared dead while the episode goes on: asked the world, at `tick`, to rejoin.
    AskedToRejoin { tick: u64 },
    /// A sensation failed validation and was dropped.
    Rejected(Rejection),
    /// The robot is done: it leaves.
    Leave(Leave),
}

/// Why a robot leaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leave {
    EpisodeOver,
    /// The world declared this robot dead (it stopped answering in time) and the episode
    /// is over, or this robot does not rejoin.
    DeclaredDead,
}

/// A failed turn: the link failed, or the arena has no robot with this id.
#[derive(Debug)]
pub enum TurnError<E> {
    Link(E),
    NotInArena { id: usize, robots: usize },
}

impl<E: std::fmt::Display> std::fmt::Display for TurnError<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TurnError::Link(e) => write!(f, "{e}"),
            TurnError::NotInArena { id, robots } => {
                write!(
                    f,
                    "--id: robot {id} is not in this arena of {robots} robots"
                )
            }
        }
    }
}

/// A robot: its id, its policy, and what it has said so far.
pub struct Agent {
    id: usize,
    policy: Box<dyn Policy>,
    answered: Option<u64>,
    last_digest: Option<u64>,
    rejected: u64,
    /// Team messages sent so far: the next one's sequence number.
    sent: u64,
    /// The world's epoch seen last: a new one is a world restarted from its snapshot.
    epoch: Option<u16>,
    /// The tick this robot last asked to rejoin at.
    asked_to_rejoin: Option<u64>,
}

impl Agent {
    pub fn new(id: usize, policy: Box<dyn Policy>) -> Self {
        Self {
            id,
            policy,
            answered: None,
            last_digest: None,
            rejected: 0,
            sent: 0,
            epoch: None,
            asked_to_rejoin: None,
        }
    }

    pub fn id(&self) -> usize {
        self.id
    }

    pub fn policy(&self) -> &dyn Policy {
        self.policy.as_ref()
    }

    /// Sensations dropped by validation so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// One turn: the newest sensation, then team messages. In that order: once the
    /// sensation of tick t + 1 is out, every message the team said at tick t is in.
    pub fn turn<L: RobotLink>(&mut self, link: &mut L) -> Result<Turn, TurnError<L::Error>> {
        let sensation = link.newest_sensation().map_err(TurnError::Link)?;
        self.read_team(link)?;
        let Some(sensation) = sensation else {
            return Ok(Turn::Quiet);
        };
        if let Err(reason) = validate_sensation(&sensation) {
            self.rejected += 1;
            warn!(
                robot = self.id,
                rejected = self.rejected,
                "dropped a sensation: {reason}"
            );
            return Ok(Turn::Rejected(reason));
        }
        self.answer(link, &sensation)
    }

    fn read_team<L: RobotLink>(&mut self, link: &mut L) -> Result<(), TurnError<L::Error>> {
        for message in link.team_messages().map_err(TurnError::Link)? {
            match message {
                Ok(TeamMessage {
                    body: TeamBody::SetGoal { goal, from_tick },
                    ..
                }) if self.answered.is_some_and(|answered| from_tick <= answered) => {
                    // Too late: this robot already acted on tick `from_tick`, and would
                    // switch at another tick than the rest of the team.
                    warn!(
                        robot = self.id,
                        from_tick,
                        answered = self.answered,
                        ?goal,
                        "ignored a goal switch whose from_tick is already past"
                    );
                }
                Ok(TeamMessage {
                    body: TeamBody::SetGoal { goal, from_tick },
                    ..
                }) => {
                    info!(
                        robot = self.id,
                        from_tick,
                        ?goal,
                        "team goal switch announced"
                    );
                    self.policy.switch_goal(goal, from_tick);
                }
                Ok(message) if message.sender as usize != self.id => self.policy.hear(&message),
                Ok(_) => {}
                Err(reason) => warn!(robot = self.id, "dropped a team message: {reason}"),
            }
        }
        Ok(())
    }

    fn answer<L: RobotLink>(
        &mut self,
        link: &mut L,
        sensation: &Sensation,
    ) -> Result<Turn, TurnError<L::Error>> {
        let id = self.id;
        if id >= sensation.robot_count as usize {
            return Err(TurnError::NotInArena {
                id,
                robots: sensation.robot_count as usize,
            });
        }
        let tick = sensation.stamp.tick;
        self.follow_epoch(sensation);
        if sensation.robots[id].alive == 0 {
            return self.dead(link, sensation);
        }
        if sensation.status().is_over() {
            info!(robot = id, status = ?sensation.status(), tick, "episode over");
            return Ok(Turn::Leave(Leave::EpisodeOver));
        }
        if self.answered == Some(tick) {
            return Ok(Turn::AlreadyAnswered);
        }
        if self.answered.is_none() {
            // Said once the world is known to be up, so that its team subscriber hears it.
            let policy = self.policy.name().into();
            self.say(link, tick, TeamBody::Hello { policy })?;
        }
        let decision = {
            let _span = telemetry::profile::span("decide");
            self.policy.decide(sensation, id)
        };
        for body in decision.say {
            self.say(link, tick, body)?;
        }
        let mut command = decision.command;
        command.stamp = Stamp {
            tick,
            monotonic_ns: 0, // the link stamps the send time
        };
        link.send_command(command).map_err(TurnError::Link)?;
        self.answered = Some(tick);
        if self.last_digest != Some(decision.plan_digest) {
            self.last_digest = Some(decision.plan_digest);
            info!(
                robot = id,
                tick,
                digest = format_args!("{:016x}", decision.plan_digest),
                "plan"
            );
            let digest = decision.plan_digest;
            self.say(link, tick, TeamBody::PlanDigest { digest })?;
        }
        Ok(Turn::Answered { tick })
    }

    /// A world restarted from its snapshot (a new epoch) may be back at a tick this robot
    /// answered already: it answers again from there, and the policy is told if the world
    /// went back in time.
    fn follow_epoch(&mut self, sensation: &Sensation) {
        let epoch = sensation.epoch;
        if self.epoch == Some(epoch) {
            return;
        }
        if self.epoch.is_some() {
            let tick = sensation.stamp.tick;
            let rewound = self.answered.is_some_and(|answered| tick <= answered);
            info!(robot = self.id, epoch, tick, rewound, "the world restarted");
            if rewound {
                self.policy.world_rewound(tick);
            }
            self.answered = None;
        }
        self.epoch = Some(epoch);
    }

    /// Declared dead: while the episode goes on, ask to rejoin (once a tick, with an idle
    /// command: the world brings the robot back between two ticks); else leave.
    fn dead<L: RobotLink>(
        &mut self,
        link: &mut L,
        sensation: &Sensation,
    ) -> Result<Turn, TurnError<L::Error>> {
        let (id, tick) = (self.id, sensation.stamp.tick);
        if sensation.status().is_over() {
            warn!(
                robot = id,
                tick, "the world declared this robot dead; leaving"
            );
            return Ok(Turn::Leave(Leave::DeclaredDead));
        }
        if self.asked_to_rejoin == Some(tick) {
            return Ok(Turn::AlreadyAnswered);
        }
        if self.asked_to_rejoin.is_none() {
            warn!(
                robot = id,
                tick, "the world declared this robot dead; asking to rejoin"
            );
        }
        let mut command = protocol::Command::drive(id, [0.0; 2]);
        command.stamp = Stamp {
            tick,
            monotonic_ns: 0,
        };
        link.send_command(command).map_err(TurnError::Link)?;
        self.asked_to_rejoin = Some(tick);
        Ok(Turn::AskedToRejoin { tick })
    }

    fn say<L: RobotLink>(
        &mut self,
        link: &mut L,
        tick: u64,
        body: TeamBody,
    ) -> Result<(), TurnError<L::Error>> {
        let seq = self.sent;
        self.sent += 1;
        let message = TeamMessage {
            sender: self.id as u32,
            seq,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body,
        };
        link.send_team(&message).map_err(TurnError::Link)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use crate::policy::Decision;
    use protocol::team::{TeamGoal, WORLD_SENDER};
    use protocol::transport::{memory, WorldLink};
    use protocol::{Capability, Command};
    use std::sync::{Arc, Mutex};

    /// Records the goal switches it is handed; its plan digest is the sensation's tick.
    struct Recorder(Arc<Mutex<Vec<(TeamGoal, u64)>>>);

    impl Policy for Recorder {
        fn name(&self) -> &'static str {
            "recorder"
        }

        fn decide(&mut self, sensation: &Sensation, me: usize) -> Decision {
            Decision::quiet(Command::drive(me, [0.0, 0.0]), sensation.stamp.tick)
        }

        fn switch_goal(&mut self, goal: TeamGoal, from_tick: u64) {
            self.0.lock().unwrap().push((goal, from_tick));
        }
    }

    fn set_goal(from_tick: u64, seq: u64) -> TeamMessage {
        TeamMessage {
            sender: WORLD_SENDER,
            seq,
            stamp: Stamp::default(),
            body: TeamBody::SetGoal {
                goal: TeamGoal::Energy,
                from_tick,
            },
        }
    }

    #[test]
    fn a_goal_switch_is_obeyed_unless_its_tick_was_already_answered() {
        let (mut world, mut links) = memory::bus(1);
        let heard = Arc::new(Mutex::new(Vec::new()));
        let mut agent = Agent::new(0, Box::new(Recorder(heard.clone())));
        let mut s = sensation(&[([1.0, 1.0], Capability::P2)], &[[2.0, 2.0]]);
        for tick in 0..5 {
            s.stamp.tick = tick;
            world.publish_sensation(&s).unwrap();
            assert_eq!(agent.turn(&mut links[0]).unwrap(), Turn::Answered { tick });
        }
        // Tick 4 answered: a switch from tick 4 comes too late, one from tick 5 in time.
        world.send_team(&set_goal(4, 0)).unwrap();
        world.send_team(&set_goal(5, 1)).unwrap();
        assert_eq!(agent.turn(&mut links[0]).unwrap(), Turn::Quiet);
        assert_eq!(*heard.lock().unwrap(), vec![(TeamGoal::Energy, 5)]);
    }

    #[test]
    fn team_messages_are_numbered_from_zero() {
        let (mut world, mut links) = memory::bus(1);
        let mut agent = Agent::new(0, Box::new(Recorder(Arc::default())));
        let mut s = sensation(&[([1.0, 1.0], Capability::P2)], &[[2.0, 2.0]]);
        for tick in 0..3 {
            s.stamp.tick = tick;
            world.publish_sensation(&s).unwrap();
            agent.turn(&mut links[0]).unwrap();
        }
        let said: Vec<(u64, bool)> = world
            .team_messages()
            .unwrap()
            .into_iter()
            .map(|m| m.unwrap())
            .map(|m| (m.seq, matches!(m.body, TeamBody::Hello { .. })))
            .collect();
        // A hello, then a digest per tick (the digest is the tick, so it changes).
        assert_eq!(said, vec![(0, true), (1, false), (2, false), (3, false)]);
    }
}
