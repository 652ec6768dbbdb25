//! The robots' half of a replay: fresh brains against the recorded sensations.
//!
//! Each recorded command of robot K (K's process, as the world's verdict says: not an
//! impostor's) is a turn of a fresh `Agent` built from the recorded robot flags: it gets
//! the recorded sensation of the tick the command answers, and must send the same
//! command. Turns run in the order the world received the commands, on one in-memory
//! team bus, so every brain hears its teammates' messages (and the world's
//! announcements) as the recorded run did. Every team message a replayed robot says is
//! compared with the one the world heard from it, by sequence number. A robot whose
//! process changed (a new pid: a respawn) gets a fresh brain at that command, as the
//! new process did.

use std::collections::{BTreeMap, VecDeque};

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
use world_server::referee::stamp_bound_ticks;

use super::{Checked, Divergence, ReplayError};

/// One replayed robot: its brain and its end of the bus.
struct Robot {
    agent: Agent,
    link: FaultyRobotLink<MemoryRobot>,
    /// The pid of the process the brain stands for.
    pid: Option<u32>,
}

/// One robot's team messages not yet matched.
#[derive(Default)]
struct Talk {
    /// Said in the replay, not yet heard in the recording.
    said: VecDeque<TeamMessage>,
    /// Heard in the recording, not yet said in the replay.
    heard: VecDeque<TeamMessage>,
}

struct Replay<'a> {
    args: &'a [String],
    world: MemoryWorld,
    robots: Vec<Option<Robot>>,
    talk: Vec<Talk>,
    /// Recent sensations by (epoch, tick): a command answers one at most the stamp
    /// bound old.
    sensations: BTreeMap<(u16, u64), SensationRecord>,
    keep_ticks: u64,
    epoch: u16,
    checked: &'a mut Checked,
    observe: Option<Observer<'a>>,
}

/// Called after each replayed turn with the tick answered, the robot and its policy.
pub type Observer<'a> = &'a mut dyn FnMut(u64, usize, &dyn Policy);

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
    let setup = WorldSetup::from_header(header).map_err(|e| format!("the header's world: {e}"))?;
    let team = setup.scenario.robots.len();
    // A robot's agent is built at its first command; its flags are checked now.
    for robot in 0..team {
        build_agent(robot_args, robot)?;
    }
    let (world, _) = memory::bus(0);
    let mut replay = Replay {
        args: robot_args,
        world,
        robots: (0..team).map(|_| None).collect(),
        talk: (0..team).map(|_| Talk::default()).collect(),
        sensations: BTreeMap::new(),
        keep_ticks: stamp_bound_ticks(setup.pace, &setup.scenario) + 1,
        epoch: 0,
        checked,
        observe,
    };
    for frame in frames {
        if let Some(divergence) = replay.frame(frame?)? {
            return Ok(Some(divergence));
        }
    }
    Ok(replay.unmatched())
}

/// A fresh agent for robot `robot`, from the recorded flags, planning inline.
fn build_agent(args: &[String], robot: usize) -> Result<Agent, ReplayError> {
    let argv = ["robot-agent".to_owned(), "--id".into(), robot.to_string()]
        .into_iter()
        .chain(args.iter().cloned());
    let cli = Cli::try_parse_from(argv).map_err(|e| {
        format!(
            "the recorded robot flags {args:?}: {}",
            e.to_string().trim()
        )
    })?;
    if cli.budget_ms.is_some() {
        return Err(format!(
            "the robots were recorded with --budget-ms {}: plans under a wall-clock budget \
             depend on the machine's speed, and no replay can reproduce them",
            cli.budget_ms.unwrap_or_default()
        ));
    }
    let mut options = cli.policy_options()?;
    options.planner = PlannerKind::Inline;
    let policy = registry::by_name(&cli.policy, &options).map_err(|e| format!("--policy: {e}"))?;
    Ok(Agent::new(robot, policy))
}

fn link_faults(args: &[String]) -> LinkFaults {
    let argv = ["robot-agent", "--id", "0"]
        .into_iter()
        .map(String::from)
        .chain(args.iter().cloned());
    Cli::try_parse_from(argv)
        .ok()
        .and_then(|cli| cli.link_faults().ok().flatten())
        .unwrap_or_default()
}

impl Replay<'_> {
    fn frame(&mut self, frame: Frame) -> Result<Option<Divergence>, ReplayError> {
        match frame {
            Frame::Sensation(record) => {
                self.checked.sensations += 1;
                self.epoch = record.epoch;
                let tick = record.stamp.tick;
                self.sensations.insert((record.epoch, tick), record);
                let oldest = (self.epoch, tick.saturating_sub(self.keep_ticks));
                self.sensations = self.sensations.split_off(&oldest);
            }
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
                if let Some(talk) = self.talk.get_mut(robot) {
                    talk.heard.push_back(message);
                    return Ok(self.match_team(robot));
                }
            }
            Frame::Stepped { .. } => self.checked.ticks += 1,
            Frame::Ended { .. } => self.checked.complete = true,
            _ => {}
        }
        Ok(None)
    }

    /// Robot `robot`'s turn for a recorded command.
    fn command(
        &mut self,
        robot: usize,
        recorded: protocol::Command,
        verdict: &Verdict,
    ) -> Result<Option<Divergence>, ReplayError> {
        let impostor = matches!(verdict, Verdict::Rejected { reason, .. } if reason == "impostor");
        if impostor || robot >= self.robots.len() || recorded.robot_id as usize != robot {
            return Ok(None); // not robot K's process: nothing of its brain
        }
        let tick = recorded.stamp.tick;
        let Some(record) = self.sensations.get(&(self.epoch, tick)) else {
            return Ok(Some(Divergence {
                tick,
                robot: Some(robot),
                field: "sensation answered".into(),
                recorded: format!("a command answering tick {tick}"),
                replayed: "no recorded sensation of that tick in reach".into(),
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
        let own = said
            .into_iter()
            .flatten()
            .filter(|m| m.sender as usize == robot);
        self.talk[robot].said.extend(own);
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
        if let Some(observe) = &mut self.observe {
            observe(tick, robot, replayed.agent.policy());
        }
        if let Some((field, a, b)) = command_difference(&recorded, &command) {
            return Ok(Some(Divergence {
                tick,
                robot: Some(robot),
                field: format!("command {field}"),
                recorded: a,
                replayed: b,
            }));
        }
        Ok(self.match_team(robot))
    }

    /// A brain for robot `robot`'s process `pid`: the one it has, or a fresh one for a
    /// new process (a respawn), which joins the bus now.
    fn ensure_robot(&mut self, robot: usize, pid: u32) -> Result<(), ReplayError> {
        let same = self.robots[robot]
            .as_ref()
            .is_some_and(|r| r.pid.is_none() || r.pid == Some(pid) || pid == 0);
        if same {
            return Ok(());
        }
        let faults = link_faults(self.args);
        let link = FaultyRobotLink::new(self.world.join(robot), robot, faults);
        self.robots[robot] = Some(Robot {
            agent: build_agent(self.args, robot)?,
            link,
            pid: (pid != 0).then_some(pid),
        });
        Ok(())
    }

    /// Compares robot `robot`'s team messages said and heard so far, pairwise.
    fn match_team(&mut self, robot: usize) -> Option<Divergence> {
        let talk = &mut self.talk[robot];
        while !talk.said.is_empty() && !talk.heard.is_empty() {
            let said = talk.said.pop_front().expect("not empty");
            let heard = talk.heard.pop_front().expect("not empty");
            self.checked.team_messages += 1;
            if matches!(heard.body, TeamBody::PlanDigest { .. }) {
                self.checked.plan_digests += 1;
            }
            let same = (said.seq, said.stamp.tick, &said.body)
                == (heard.seq, heard.stamp.tick, &heard.body);
            if !same {
                return Some(Divergence {
                    tick: heard.stamp.tick,
                    robot: Some(robot),
                    field: format!("team message {} ({})", heard.seq, heard.body.kind()),
                    recorded: format!(
                        "seq {} at tick {}: {:?}",
                        heard.seq, heard.stamp.tick, heard.body
                    ),
                    replayed: format!(
                        "seq {} at tick {}: {:?}",
                        said.seq, said.stamp.tick, said.body
                    ),
                });
            }
        }
        None
    }

    /// A team message said in the replay that the recording never heard (or heard but
    /// never said), once every frame is read.
    fn unmatched(&self) -> Option<Divergence> {
        self.talk.iter().enumerate().find_map(|(robot, talk)| {
            let (said, heard) = (talk.said.front(), talk.heard.front());
            let shown = |m: Option<&TeamMessage>| {
                m.map_or("nothing".to_owned(), |m| {
                    format!("seq {}: {:?}", m.seq, m.body)
                })
            };
            let tick = said.or(heard)?.stamp.tick;
            Some(Divergence {
                tick,
                robot: Some(robot),
                field: "team message".into(),
                recorded: shown(heard),
                replayed: shown(said),
            })
        })
    }
}
