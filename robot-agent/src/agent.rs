//! One robot's turn, over any transport: the loop body the robot-agent process and the
//! in-process experiments share.
//!
//! A turn reads the team channel (a goal switch is handed to the policy), takes the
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
    /// A sensation failed validation and was dropped.
    Rejected(Rejection),
    /// The robot is done: it leaves.
    Leave(Leave),
}

/// Why a robot leaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leave {
    EpisodeOver,
    /// The world declared this robot dead (it stopped answering in time).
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
}

impl Agent {
    pub fn new(id: usize, policy: Box<dyn Policy>) -> Self {
        Self {
            id,
            policy,
            answered: None,
            last_digest: None,
            rejected: 0,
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

    /// One turn: team messages, then the newest sensation.
    pub fn turn<L: RobotLink>(&mut self, link: &mut L) -> Result<Turn, TurnError<L::Error>> {
        self.read_team(link)?;
        let Some(sensation) = link.newest_sensation().map_err(TurnError::Link)? else {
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
                }) => {
                    info!(
                        robot = self.id,
                        from_tick,
                        ?goal,
                        "team goal switch announced"
                    );
                    self.policy.switch_goal(goal, from_tick);
                }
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
        if sensation.robots[id].alive == 0 {
            warn!(
                robot = id,
                tick, "the world declared this robot dead; leaving"
            );
            return Ok(Turn::Leave(Leave::DeclaredDead));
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
        let decision = self.policy.decide(sensation, id);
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

    fn say<L: RobotLink>(
        &self,
        link: &mut L,
        tick: u64,
        body: TeamBody,
    ) -> Result<(), TurnError<L::Error>> {
        let message = TeamMessage {
            sender: self.id as u32,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body,
        };
        link.send_team(&message).map_err(TurnError::Link)
    }
}
