//! The robots' half of a replay: fresh brains against the recorded sensations.
//!
//! Each recorded command of robot K's process is a turn of a fresh `Agent` built from
//! the recorded robot flags: it gets the recorded sensation of the tick the command
//! answers, and must send the same command. Robot K's process sent a command the world
//! admitted, one it refused only for its stamp (the identity check had passed), or one
//! asking to rejoin; invalid, impostors' and dead robots' commands come from elsewhere
//! (a dead robot's own process asks to rejoin) and are no turn.
//!
//! Turns run in the order the world received the commands, on one in-memory team bus
//! that every first brain is on from the start, as its process was, so that every brain
//! hears its teammates' messages and the world's announcements as the recorded run did.
//! A new pid on robot K's commands is a respawned process: a fresh brain joins the bus
//! there. Every team message a brain says is matched, by sequence number, with the one
//! the world heard from its process.
//!
//! In lockstep the world steps once every live robot answered: a tick whose recorded
//! commands lack a live robot's answer is a recording that lost one. A world restarted
//! from its snapshot ends the replay: the recording holds no snapshot, and the robots
//! went on from a tick the file does not show whole.

use std::collections::{BTreeMap, BTreeSet};

use clap::Parser;
use protocol::faults::{FaultyRobotLink, LinkFaults};
use protocol::recording::{command_difference, Frame, Header, SensationRecord, Verdict};
use protocol::team::{TeamBody, TeamMessage, WORLD_SENDER};
use protocol::transport::memory::{self, MemoryRobot, MemoryWorld};
use protocol::transport::WorldLink;
use robot_agent::agent::Agent;
use robot_agent::cli::Cli;
use robot_agent::hybrid_q::PlannerKind;
use robot_agent::policy::Policy;
use robot_agent::registry;
use world_server::recording::WorldSetup;
use world_server::referee::{stamp_bound_ticks, Pace};

use super::{Checked, Divergence, ReplayError};

/// Recent sensations kept, at least: a minute at 20 Hz (a stopped robot's late answer).
const KEEP_TICKS: u64 = 1200;

/// One replayed robot: its brain and its end of the bus.
struct Robot {
    agent: Agent,
    link: FaultyRobotLink<MemoryRobot>,
    /// The pid of the process the brain stands for (0 in-process).
    pid: u32,
}

/// One process's team messages not yet matched, by sequence number.
#[derive(Default)]
struct Talk {
    /// Said in the replay, not yet heard in the recording.
    said: BTreeMap<u64, TeamMessage>,
    /// Heard in the recording, not yet said in the replay.
    heard: BTreeMap<u64, TeamMessage>,
}

/// Called after each replayed turn with the tick answered, the robot and its policy.
pub type Observer<'a> = &'a mut dyn FnMut(u64, usize, &dyn Policy);

struct Replay<'a> {
    args: &'a [String],
    faults: LinkFaults,
    world: MemoryWorld,
    /// Each robot's end of the bus from the start, for its first brain.
    first_links: Vec<Option<MemoryRobot>>,
    robots: Vec<Option<Robot>>,
    talk: Vec<Talk>,
    /// Recent sensations by (epoch, tick).
    sensations: BTreeMap<(u16, u64), SensationRecord>,
    keep_ticks: u64,
    epoch: u16,
    /// The tick of the newest sensation.
    current: u64,
    lockstep: bool,
    /// The tick each robot's brain last answered.
    last_turn: Vec<Option<u64>>,
    /// This tick: the robots alive in its sensation, those that answered it, those
    /// declared dead during it.
    alive: BTreeSet<usize>,
    answered: BTreeSet<usize>,
    died: BTreeSet<usize>,
    checked: &'a mut Checked,
    observe: Option<Observer<'a>>,
}

/// Replays the robots of a recording; the first divergence, if any.
pub fn replay(
    header: &Header,
    robot_args: &[String],
    frames: impl Iterator<Item = Result<Frame, ReplayError>>,
    checked: &mut Checked,
) -> Result<Option<Divergence>, ReplayError> {
    replay_observed(header, robot_args, frames, checked, None)
}

/// As [`replay`], showing `observe` every replayed robot after its turn.
pub fn replay_observed<'a>(
    header: &Header,
    robot_args: &'a [String],
    frames: impl Iterator<Item = Result<Frame, ReplayError>>,
    checked: &'a mut Checked,
    observe: Option<Observer<'a>>,
) -> Result<Option<Divergence>, ReplayError> {
    let setup = WorldSetup::from_header(header)?;
    let team = setup.scenario.robots.len();
    // Every robot's brain is built from these flags: checked now, once.
    let cli = parse(robot_args, 0)?;
    let faults = cli.link_faults()?.unwrap_or_default();
    build_agent(robot_args, 0)?;
    let (world, links) = memory::bus(team);
    let mut replay = Replay {
        args: robot_args,
        faults,
        world,
        first_links: links.into_iter().map(Some).collect(),
        robots: (0..team).map(|_| None).collect(),
        talk: (0..team).map(|_| Talk::default()).collect(),
        sensations: BTreeMap::new(),
        keep_ticks: stamp_bound_ticks(setup.pace, &setup.scenario)
            .saturating_add(1)
            .max(KEEP_TICKS),
        epoch: 0,
        current: 0,
        last_turn: vec![None; team],
        lockstep: setup.pace == Pace::Lockstep,
        alive: BTreeSet::new(),
        answered: BTreeSet::new(),
        died: BTreeSet::new(),
        checked,
        observe,
    };
    for frame in frames {
        let frame = frame?;
        if let Frame::Restarted { tick, epoch } = frame {
            replay.checked.stopped = Some(format!(
                "the world restarted from its snapshot at tick {tick} (epoch {epoch}): the \
                 recording holds no snapshot, so the replay checked up to there"
            ));
            return Ok(None);
        }
        if let Some(divergence) = replay.frame(frame)? {
            return Ok(Some(divergence));
        }
    }
    Ok(replay.unmatched())
}

fn parse(args: &[String], robot: usize) -> Result<Cli, ReplayError> {
    let argv = ["robot-agent".to_owned(), "--id".into(), robot.to_string()]
        .into_iter()
        .chain(args.iter().cloned());
    Cli::try_parse_from(argv)
        .map_err(|e| format!("the robot flags {args:?}: {}", telemetry::one_line(&e)))
}

/// A fresh agent for robot `robot`, from the recorded flags, planning inline.
fn build_agent(args: &[String], robot: usize) -> Result<Agent, ReplayError> {
    let cli = parse(args, robot)?;
    if let Some(ms) = cli.budget_ms {
        return Err(format!(
            "the robots were recorded with --budget-ms {ms}: plans under a wall-clock budget \
             depend on the machine's speed, and no replay can reproduce them"
        ));
    }
    let mut options = cli.policy_options()?;
    options.planner = PlannerKind::Inline;
    let policy = registry::by_name(&cli.policy, &options).map_err(|e| format!("--policy: {e}"))?;
    Ok(Agent::new(robot, policy))
}

/// Whether a command with this verdict came from robot K's process (see the module).
fn from_the_robot(verdict: &Verdict) -> bool {
    match verdict {
        Verdict::Admitted | Verdict::RejoinAsked => true,
        Verdict::Rejected { reason, .. } => matches!(reason.as_str(), "stale_tick" | "future_tick"),
    }
}

impl Replay<'_> {
    fn frame(&mut self, frame: Frame) -> Result<Option<Divergence>, ReplayError> {
        match frame {
            Frame::Sensation(record) => self.sensation(record),
            Frame::Announced(message) => {
                self.world.send_team(&message).map_err(|e| e.to_string())?;
            }
            Frame::Command {
                channel,
                command,
                verdict,
                ..
            } => return self.command(channel as usize, command, &verdict),
            Frame::Team {
                message: Ok(message),
                ..
            } if message.sender != WORLD_SENDER => {
                let robot = message.sender as usize;
                if robot < self.talk.len() {
                    return Ok(self.heard(robot, message));
                }
            }
            Frame::Died { robot, .. } => {
                let robot = robot as usize;
                self.died.insert(robot);
                if self.robots.get(robot).is_some_and(Option::is_none) {
                    // Never started (declared dead at start-up): a late joiner hears
                    // only what is said from its start.
                    self.first_links.get_mut(robot).map(Option::take);
                }
            }
            Frame::Stepped { tick, .. } => return Ok(self.stepped(tick)),
            Frame::Ended { .. } => self.checked.complete = true,
            _ => {}
        }
        Ok(None)
    }

    fn sensation(&mut self, record: SensationRecord) {
        self.checked.sensations += 1;
        self.epoch = record.epoch;
        let tick = record.stamp.tick;
        self.current = tick;
        self.alive = (record.robots.iter().enumerate())
            .filter(|(_, r)| r.alive == 1)
            .map(|(robot, _)| robot)
            .collect();
        self.answered.clear();
        self.died.clear();
        self.sensations.insert((record.epoch, tick), record);
        let oldest = (self.epoch, tick.saturating_sub(self.keep_ticks));
        self.sensations = self.sensations.split_off(&oldest);
    }

    /// In lockstep, every robot alive at the tick and not declared dead during it
    /// answered it before the world stepped.
    fn stepped(&mut self, tick: u64) -> Option<Divergence> {
        self.checked.ticks += 1;
        if !self.lockstep {
            return None;
        }
        let missing = (self.alive.iter())
            .find(|robot| !self.answered.contains(robot) && !self.died.contains(robot))?;
        Some(Divergence {
            tick,
            robot: Some(*missing),
            field: "command".into(),
            recorded: "none (a lockstep world steps only once every live robot answered)".into(),
            replayed: "an answer".into(),
        })
    }

    /// Robot `robot`'s turn for a recorded command.
    fn command(
        &mut self,
        robot: usize,
        recorded: protocol::Command,
        verdict: &Verdict,
    ) -> Result<Option<Divergence>, ReplayError> {
        if !from_the_robot(verdict)
            || robot >= self.robots.len()
            || recorded.robot_id as usize != robot
        {
            return Ok(None);
        }
        let tick = recorded.stamp.tick;
        let Some(record) = self.sensations.get(&(self.epoch, tick)) else {
            return Ok(Some(Divergence {
                tick,
                robot: Some(robot),
                field: "sensation answered".into(),
                recorded: format!("a command answering tick {tick}"),
                replayed: format!(
                    "no recorded sensation of that tick within {} ticks",
                    self.keep_ticks
                ),
            }));
        };
        let sensation = record.to_sensation()?;
        self.ensure_robot(robot, recorded.pid)?;
        self.world
            .publish_sensation(&sensation)
            .map_err(|e| e.to_string())?;
        let replayed = self.robots[robot].as_mut().expect("ensured");
        let turn = replayed
            .agent
            .turn(&mut replayed.link)
            .map_err(|e| e.to_string())?;
        let sent = self.world.receive_commands().map_err(|e| e.to_string())?;
        let said = self.world.team_messages().map_err(|e| e.to_string())?;
        if let Some(observe) = &mut self.observe {
            observe(tick, robot, replayed.agent.policy());
        }
        self.last_turn[robot] = Some(tick);
        if matches!(verdict, Verdict::Admitted) && tick == self.current {
            self.answered.insert(robot);
        }
        for message in said
            .into_iter()
            .flatten()
            .filter(|m| m.sender as usize == robot)
        {
            if let Some(divergence) = self.said(robot, message) {
                return Ok(Some(divergence));
            }
        }
        let Some(&(_, command)) = sent.iter().find(|(channel, _)| *channel == robot) else {
            return Ok(Some(Divergence {
                tick,
                robot: Some(robot),
                field: "command".into(),
                recorded: format!("{recorded:?}"),
                replayed: format!("none (the turn: {turn:?})"),
            }));
        };
        self.checked.commands += 1;
        Ok(
            command_difference(&recorded, &command).map(|(field, a, b)| Divergence {
                tick,
                robot: Some(robot),
                field: format!("command {field}"),
                recorded: a,
                replayed: b,
            }),
        )
    }

    /// A brain for robot `robot`'s process `pid`: the one it has, or a fresh one for a
    /// new process (a respawn), which joins the bus now and says its messages afresh.
    fn ensure_robot(&mut self, robot: usize, pid: u32) -> Result<(), ReplayError> {
        let same = self.robots[robot]
            .as_ref()
            .is_some_and(|r| r.pid == pid || pid == 0);
        if same {
            return Ok(());
        }
        let link = match self.first_links[robot].take() {
            Some(link) => link,
            None => {
                // The old process's messages not matched yet died with it.
                self.talk[robot] = Talk::default();
                self.world.join(robot)
            }
        };
        self.robots[robot] = Some(Robot {
            agent: build_agent(self.args, robot)?,
            link: FaultyRobotLink::new(link, robot, self.faults.clone()),
            pid,
        });
        Ok(())
    }

    fn said(&mut self, robot: usize, message: TeamMessage) -> Option<Divergence> {
        let talk = &mut self.talk[robot];
        match talk.heard.remove(&message.seq) {
            Some(heard) => self.compare(robot, &heard, &message),
            None => {
                talk.said.insert(message.seq, message);
                None
            }
        }
    }

    fn heard(&mut self, robot: usize, message: TeamMessage) -> Option<Divergence> {
        let talk = &mut self.talk[robot];
        match talk.said.remove(&message.seq) {
            Some(said) => self.compare(robot, &message, &said),
            None => {
                talk.heard.insert(message.seq, message);
                None
            }
        }
    }

    fn compare(
        &mut self,
        robot: usize,
        heard: &TeamMessage,
        said: &TeamMessage,
    ) -> Option<Divergence> {
        self.checked.team_messages += 1;
        if matches!(heard.body, TeamBody::PlanDigest { .. }) {
            self.checked.plan_digests += 1;
        }
        let same = (said.stamp.tick, &said.body) == (heard.stamp.tick, &heard.body);
        (!same).then(|| Divergence {
            tick: heard.stamp.tick,
            robot: Some(robot),
            field: format!("team message {} ({})", heard.seq, heard.body.kind()),
            recorded: format!("at tick {}: {:?}", heard.stamp.tick, heard.body),
            replayed: format!("at tick {}: {:?}", said.stamp.tick, said.body),
        })
    }

    /// Once every frame is read: a message the world heard from a robot alive at the end
    /// that its brain never said. (Said but never heard is no difference: the world may
    /// have missed it at the end, or lost it, and it is counted.)
    fn unmatched(&mut self) -> Option<Divergence> {
        self.checked.unheard_team_messages = self.talk.iter().map(|t| t.said.len() as u64).sum();
        if !self.checked.complete {
            return None;
        }
        let (alive, last_turn) = (&self.alive, &self.last_turn);
        self.talk
            .iter()
            .enumerate()
            .filter(|(robot, _)| alive.contains(robot))
            .find_map(|(robot, talk)| {
                // Said in a turn whose command the world never took (realtime: after
                // its last look) is no difference either.
                let turned = |m: &TeamMessage| last_turn[robot].is_some_and(|t| m.stamp.tick <= t);
                let (seq, heard) = talk.heard.iter().find(|(_, m)| turned(m))?;
                Some(Divergence {
                    tick: heard.stamp.tick,
                    robot: Some(robot),
                    field: format!("team message {seq} ({})", heard.body.kind()),
                    recorded: format!("{:?}", heard.body),
                    replayed: "never said".into(),
                })
            })
    }
}
