//! The referee of an episode: what both lockstep loops share, with no IO and no clock.
//!
//! A [`Referee`] owns the [`World`], the [`TeamRecord`], the newest valid command of each
//! robot not yet applied, and the counts of dropped commands by reason. A shell hands it
//! what arrives (commands, team messages) and tells it when to step; the referee
//! validates, keeps, filters and applies, and at the end writes the [`Summary`]. The
//! world-server's iceoryx2 loop (`server/`) and the in-process episodes
//! (`forage_lab::episode`) both drive one, so the two cannot disagree on what is admitted,
//! applied or counted; they differ only in how they wait and what they listen to.
//!
//! A command is admitted, in this order, if its robot is in the arena and alive, it
//! passes validation, the shell's identity check accepts it (over iceoryx2: robot K's
//! secret, see `liveness`), and its stamp is a tick the world accepts ([`Pace`]): in
//! lockstep exactly the current tick (the tick it answers), in realtime the current tick
//! or one at most the lockstep timeout in wall time behind ([`stamp_bound_ticks`]), never
//! ahead. Every
//! other command is dropped and counted by reason ([`CommandRejections`]). An admitted
//! command becomes its robot's pending command (the newest wins) and applies at the next
//! step.
//!
//! A goal switch scheduled with [`Referee::switch_goal`] is handed to the shell to
//! announce on the team channel ([`Referee::announcement`]) at its announcement tick,
//! [`ANNOUNCE_LEAD_S`] of simulated time before its `from_tick`, in realtime at least the
//! stamp bound before (tick 1 at the earliest: by then every live robot has answered tick
//! 0, so it is up and listening).

use std::fmt;

use protocol::faults::{CommandSchedule, LinkFaults};
use protocol::recording::{Frame, Verdict};
use protocol::team::{TeamBody, TeamGoal, TeamMessage, WORLD_SENDER};
use protocol::validate::{validate_command, Rejection, ValidCommand};
use protocol::{Command, EpisodeStatus, Sensation, Stamp};

use crate::journal::Journal;
use crate::scenario::Scenario;
use crate::summary::{CommandRejections, LinkFaultRecord, Summary};
use crate::team_record::TeamRecord;
use crate::world::{RefusedAction, World};

/// How long before its `from_tick` a goal switch is announced, s of simulated time.
pub const ANNOUNCE_LEAD_S: f64 = 1.0;

/// How the world steps, and so which stamps it accepts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Pace {
    /// Each tick waits for every live robot's answer to it: a command must carry the
    /// current tick.
    Lockstep,
    /// Ticks follow the wall clock, `speedup` times faster than real time. A command may
    /// answer a sensation as old as the lockstep timeout in wall time (a robot that
    /// plans takes that long at most; one silent longer is declared dead), that is
    /// `timing.lockstep_timeout_s × speedup / tick_s` ticks behind; never one ahead.
    Realtime { speedup: f64 },
}

/// How many ticks behind the current one a command may answer at `pace`.
pub fn stamp_bound_ticks(pace: Pace, scenario: &Scenario) -> u64 {
    match pace {
        Pace::Lockstep => 0,
        Pace::Realtime { speedup } => {
            let wall_s = scenario.timing.lockstep_timeout_s as f64;
            let ticks = wall_s * speedup / scenario.physics.tick_s as f64;
            (ticks.ceil() as u64).max(1)
        }
    }
}

/// Why a command was dropped; every rejection counts as an invalid message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rejected {
    /// It failed validation (or names a robot that is not in the arena).
    Invalid(Rejection),
    /// Its robot was already declared dead.
    DeadRobot,
    /// It was valid, but the shell's identity check refused it: not from the robot's
    /// process.
    Impostor(String),
    /// Its stamp is older than the world accepts (`oldest`).
    StaleTick { tick: u64, oldest: u64 },
    /// Its stamp is ahead of the world's tick.
    FutureTick { tick: u64, current: u64 },
}

impl Rejected {
    /// The reason's key in the summary's `rejected_commands`.
    pub fn reason(&self) -> &'static str {
        match self {
            Rejected::Invalid(_) => "invalid",
            Rejected::DeadRobot => "dead_robot",
            Rejected::Impostor(_) => "impostor",
            Rejected::StaleTick { .. } => "stale_tick",
            Rejected::FutureTick { .. } => "future_tick",
        }
    }

    /// Whether the command passed the identity check (it is from the robot's process,
    /// only its stamp is wrong): the robot has started, though it did not answer.
    pub fn from_the_robot(&self) -> bool {
        matches!(
            self,
            Rejected::StaleTick { .. } | Rejected::FutureTick { .. }
        )
    }
}

impl fmt::Display for Rejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejected::Invalid(rejection) => fmt::Display::fmt(rejection, f),
            Rejected::DeadRobot => f.write_str("the robot was already declared dead"),
            Rejected::Impostor(reason) => write!(f, "impostor: {reason}"),
            Rejected::StaleTick { tick, oldest } => {
                write!(f, "stale tick {tick} (the oldest accepted is {oldest})")
            }
            Rejected::FutureTick { tick, current } => {
                write!(f, "tick {tick} is ahead of the world's tick {current}")
            }
        }
    }
}

/// One episode's world, its team record, its pending commands and its rejection counts.
/// It serializes whole: a snapshot ([`crate::snapshot`]) is a referee.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Referee {
    world: World,
    pace: Pace,
    /// How many ticks behind the current one a stamp may be.
    stamp_bound_ticks: u64,
    team_record: TeamRecord,
    /// The newest admitted command of each robot not yet applied.
    pending: Vec<Option<ValidCommand>>,
    /// Commands dropped, by reason (team messages dropped are counted by the team record).
    rejected: CommandRejections,
    /// A goal switch to announce: the goal, its `from_tick`, the announcement tick.
    goal_switch: Option<(TeamGoal, u64, u64)>,
    /// Team messages the world announced: the next one's sequence number.
    announced: u64,
    /// The world processes before this one in the episode: each restart from a snapshot
    /// adds one, and every sensation carries it.
    epoch: u16,
    /// Lossy links' command half (`--link-faults`): which admitted command applies when.
    link_faults: Option<CommandSchedule>,
    /// What is recorded (`--record`), until the shell writes it out. Not part of a
    /// snapshot: a restarted world starts recording again ([`Self::start_recording`]).
    #[serde(skip)]
    journal: Option<Journal>,
}

/// What the shell learns of an admitted command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Admitted {
    pub pid: u32,
    /// The tick the command answers.
    pub tick: u64,
}

impl Referee {
    pub fn new(scenario: Scenario, pace: Pace) -> Self {
        let world = World::new(scenario);
        let stamp_bound_ticks = stamp_bound_ticks(pace, world.scenario());
        Self {
            pending: vec![None; world.robot_count()],
            world,
            pace,
            stamp_bound_ticks,
            team_record: TeamRecord::default(),
            rejected: CommandRejections::default(),
            goal_switch: None,
            announced: 0,
            epoch: 0,
            link_faults: None,
            journal: None,
        }
    }

    /// Records the episode from here on (see `protocol::recording`): the shell writes out
    /// [`Self::recorded`] frames once a tick. A world resumed from its snapshot notes its
    /// restart first.
    pub fn start_recording(&mut self) {
        let mut journal = Journal::default();
        if self.epoch > 0 {
            journal.push(Frame::Restarted {
                tick: self.tick(),
                epoch: self.epoch,
            });
        }
        self.journal = Some(journal);
    }

    /// The frames recorded since the last call (none unless recording), taken out.
    pub fn take_recorded(&mut self) -> impl Iterator<Item = Frame> + '_ {
        self.journal.as_mut().into_iter().flat_map(Journal::drain)
    }

    fn note(&mut self, frame: impl FnOnce() -> Frame) {
        if let Some(journal) = &mut self.journal {
            journal.push(frame());
        }
    }

    /// Makes the links lossy, as `faults` says (`--link-faults`): each admitted command is
    /// dropped (the robot's last drive holds: no change), delayed, duplicated or
    /// reordered by a draw from (seed, robot, tick) alone, the same in every process and
    /// in-process. The sensations' half is the robots' (`protocol::faults::FaultyRobotLink`).
    pub fn with_link_faults(mut self, faults: LinkFaults) -> Self {
        if !faults.is_none() {
            self.link_faults = Some(CommandSchedule::new(self.world.robot_count(), faults));
        }
        self
    }

    /// Schedules a team goal switch from tick `from_tick` on (at least 2: announced at
    /// tick 1 at the earliest, and always before `from_tick`); see [`Self::announcement`].
    pub fn switch_goal(&mut self, goal: TeamGoal, from_tick: u64) {
        let tick_s = self.world.scenario().physics.tick_s as f64;
        // In realtime a robot may answer (and so hear) up to the stamp bound late: the
        // lead is at least that, so that every robot hears the switch before its tick.
        let lead = ((ANNOUNCE_LEAD_S / tick_s).ceil() as u64).max(self.stamp_bound_ticks);
        let at = from_tick.saturating_sub(lead).max(1);
        self.goal_switch = Some((goal, from_tick, at));
    }

    /// The world's team message due at the current tick, once: the scheduled goal
    /// switch, once its announcement tick has come. The shell publishes it before the
    /// tick's sensation (and stamps the send time), so that every robot hears it before
    /// it answers the tick; the world hears it back like any team message.
    pub fn announcement(&mut self) -> Option<TeamMessage> {
        let tick = self.world.tick();
        let (goal, from_tick, at) = self.goal_switch?;
        if tick < at {
            return None;
        }
        self.goal_switch = None;
        let seq = self.announced;
        self.announced += 1;
        let message = TeamMessage {
            sender: WORLD_SENDER,
            seq,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body: TeamBody::SetGoal { goal, from_tick },
        };
        self.note(|| Frame::Announced(message.clone()));
        Some(message)
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Notes robot `robot`'s process id, as its valid command reported it.
    pub fn record_pid(&mut self, robot: usize, pid: u32) {
        self.world.record_pid(robot, pid);
    }

    /// Ends the episode as timed out (the shell's safety net: an interrupt).
    pub fn time_out(&mut self) {
        let tick = self.tick();
        self.note(|| Frame::TimedOut { tick });
        self.world.time_out();
    }

    pub fn tick(&self) -> u64 {
        self.world.tick()
    }

    pub fn pace(&self) -> Pace {
        self.pace
    }

    /// The lossy links' specification, if the links are lossy.
    pub fn link_faults(&self) -> Option<&LinkFaults> {
        self.link_faults.as_ref().map(CommandSchedule::faults)
    }

    pub fn status(&self) -> EpisodeStatus {
        self.world.status()
    }

    /// What every robot senses now. The shell fills in `stamp.monotonic_ns`.
    pub fn sensation(&self) -> Sensation {
        Sensation {
            epoch: self.epoch,
            ..self.world.sensation()
        }
    }

    /// The sensation the shell publishes now, sent at `monotonic_ns`; recorded the
    /// first time its tick goes out.
    pub fn publish(&mut self, monotonic_ns: u64) -> Sensation {
        self.publish_stamped(|| monotonic_ns)
    }

    /// [`Self::publish`], stamped with `stamp()` once the sensation is built: the shell
    /// reads its clock there, so that a sensation's flight starts when the message is
    /// complete, not before the world has built it.
    pub fn publish_stamped(&mut self, stamp: impl FnOnce() -> u64) -> Sensation {
        let mut sensation = self.sensation();
        sensation.stamp.monotonic_ns = stamp();
        if let Some(journal) = &mut self.journal {
            journal.sensation(&sensation);
        }
        sensation
    }

    /// The world processes before this one in the episode ([`Self::restored`] adds one).
    pub fn epoch(&self) -> u16 {
        self.epoch
    }

    /// This referee as a restarted world resumes it: the same state, one epoch on.
    pub(crate) fn restored(mut self) -> Self {
        self.epoch = self.epoch.saturating_add(1);
        self
    }

    /// Admits a command that arrived on robot `robot`'s channel (see the module's
    /// order of checks): it becomes the robot's pending command (replacing an older
    /// one). A rejected command is counted by its reason.
    pub fn admit(&mut self, robot: usize, command: &Command) -> Result<Admitted, Rejected> {
        self.admit_if(robot, command, |_| Ok::<(), String>(()))
    }

    /// As [`admit`](Self::admit), with the shell's identity check of a valid command (run
    /// only once the command passed validation, before its stamp is looked at); a
    /// refusal is counted as an impostor's.
    pub fn admit_if<E: fmt::Display>(
        &mut self,
        robot: usize,
        command: &Command,
        check: impl FnOnce(&ValidCommand) -> Result<(), E>,
    ) -> Result<Admitted, Rejected> {
        let verdict = self.verdict(robot, command, check);
        let tick = self.tick();
        self.note(|| Frame::Command {
            tick,
            channel: robot as u32,
            command: *command,
            verdict: match &verdict {
                Ok(_) => Verdict::Admitted,
                Err(rejected) => Verdict::Rejected {
                    reason: rejected.reason().into(),
                    detail: rejected.to_string(),
                },
            },
        });
        match verdict {
            Ok(valid) => {
                let admitted = Admitted {
                    pid: valid.pid,
                    tick: valid.stamp.tick,
                };
                match &mut self.link_faults {
                    Some(schedule) => {
                        schedule.admit(robot, self.world.tick(), valid);
                    }
                    None => self.pending[robot] = Some(valid),
                }
                Ok(admitted)
            }
            Err(rejected) => {
                let count = match rejected {
                    Rejected::Invalid(_) => &mut self.rejected.invalid,
                    Rejected::DeadRobot => &mut self.rejected.dead_robot,
                    Rejected::Impostor(_) => &mut self.rejected.impostor,
                    Rejected::StaleTick { .. } => &mut self.rejected.stale_tick,
                    Rejected::FutureTick { .. } => &mut self.rejected.future_tick,
                };
                *count += 1;
                Err(rejected)
            }
        }
    }

    fn verdict<E: fmt::Display>(
        &self,
        robot: usize,
        command: &Command,
        check: impl FnOnce(&ValidCommand) -> Result<(), E>,
    ) -> Result<ValidCommand, Rejected> {
        if robot >= self.pending.len() {
            return Err(Rejected::Invalid(Rejection {
                field: "robot_id".into(),
                problem: format!(
                    "robot {robot} is not in this arena ({} robots)",
                    self.pending.len()
                ),
            }));
        }
        if !self.world.is_alive(robot) {
            return Err(Rejected::DeadRobot);
        }
        let objects = self.world.scenario().objects.len();
        let valid = validate_command(command, robot, objects).map_err(Rejected::Invalid)?;
        check(&valid).map_err(|e| Rejected::Impostor(e.to_string()))?;
        let (tick, current) = (valid.stamp.tick, self.world.tick());
        let oldest = current.saturating_sub(self.stamp_bound_ticks);
        if tick > current {
            return Err(Rejected::FutureTick { tick, current });
        }
        if tick < oldest {
            return Err(Rejected::StaleTick { tick, oldest });
        }
        Ok(valid)
    }

    /// Notes, when recording, a command of robot `robot`'s process, declared dead, that
    /// asked to rejoin (the shell's rejoin takes it, not [`Self::admit`]).
    pub fn note_rejoin_request(&mut self, robot: usize, command: &Command) {
        let tick = self.tick();
        self.note(|| Frame::Command {
            tick,
            channel: robot as u32,
            command: *command,
            verdict: Verdict::RejoinAsked,
        });
    }

    /// Records a batch of team messages (or the reasons they could not be decoded),
    /// heard at the current tick; returns the reasons of those dropped, which count as
    /// invalid messages.
    pub fn record_team(&mut self, messages: Vec<Result<TeamMessage, String>>) -> Vec<String> {
        let tick = self.world.tick();
        if let Some(journal) = &mut self.journal {
            for message in &messages {
                let message = message.clone();
                journal.push(Frame::Team { tick, message });
            }
        }
        self.team_record.record_all(messages, tick)
    }

    /// Declares a robot dead (see [`World::declare_dead`]) and forgets its pending
    /// command. Returns false if it was already dead.
    pub fn declare_dead(&mut self, robot: usize, reason: &str) -> bool {
        let declared = robot < self.pending.len() && self.world.declare_dead(robot, reason);
        if declared {
            let tick = self.tick();
            let reason = reason.to_owned();
            self.note(|| Frame::Died {
                tick,
                robot: robot as u32,
                reason,
            });
            self.pending[robot] = None;
            if let Some(schedule) = &mut self.link_faults {
                schedule.forget(robot);
            }
        }
        declared
    }

    /// Brings robot `robot`, declared dead, back (see [`World::rejoin`]): the shell calls
    /// it between two ticks, once the robot's process proved to be robot K again, so that
    /// every robot sees it alive from the next sensation on. Returns false if it was alive
    /// or the episode is over.
    pub fn rejoin(&mut self, robot: usize) -> bool {
        let rejoined = robot < self.pending.len() && self.world.rejoin(robot);
        if rejoined {
            let tick = self.tick();
            self.note(|| Frame::Rejoined {
                tick,
                robot: robot as u32,
            });
            self.pending[robot] = None;
        }
        rejoined
    }

    /// Steps the world: every pending command applies (in lockstep each carries the
    /// current tick, as admitted) and is used up. Returns the refused actions.
    pub fn step(&mut self) -> Vec<RefusedAction> {
        debug_assert!(
            matches!(self.pace, Pace::Realtime { .. })
                || self
                    .pending
                    .iter()
                    .flatten()
                    .all(|c| c.stamp.tick == self.world.tick())
        );
        if let Some(schedule) = &mut self.link_faults {
            // What the lossy links deliver for this tick (nothing: the last drive holds).
            self.pending = schedule.due(self.world.tick());
        }
        let tick = self.tick();
        let refused = self.world.step(&self.pending);
        // Used up; the same slots wait for the next tick's (no allocation per tick).
        self.pending.fill(None);
        if let Some(journal) = &mut self.journal {
            let state_digest = self.world.state_digest();
            journal.push(Frame::Stepped { tick, state_digest });
        }
        refused
    }

    /// Commands dropped so far, by reason.
    pub fn rejected_commands(&self) -> &CommandRejections {
        &self.rejected
    }

    /// Messages dropped so far: commands and team messages.
    pub fn invalid_messages(&self) -> u64 {
        self.rejected.total() + self.team_record.invalid()
    }

    /// The episode's summary: the world's, with the announced policies, every plan digest
    /// (ordered by tick and robot), the goal switches, every dropped message by reason
    /// and the team messages lost. `wall_time_s` and `clock` come from the shell.
    pub fn finish(self, wall_time_s: f64, clock: &str) -> Summary {
        let mut summary = self.world.summary(
            wall_time_s,
            clock,
            &self.team_record.policy_label(),
            self.invalid_messages(),
        );
        summary.world_restarts = u64::from(self.epoch);
        if let Some(schedule) = &self.link_faults {
            summary.link_faults = Some(LinkFaultRecord {
                faults: schedule.faults().to_string(),
                commands: schedule.counts(),
            });
        }
        summary.rejected_commands = self.rejected;
        summary.rejected_team_messages = self.team_record.rejections().clone();
        summary.team_messages_lost = self.team_record.lost();
        summary.goal_switches = self.team_record.goal_switches().to_vec();
        summary.team_bytes = self.team_record.team_bytes();
        summary.plans = self.team_record.into_plans();
        summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioSpec;
    use protocol::team::{TeamBody, TeamGoal, WORLD_SENDER};
    use protocol::Stamp;

    /// Two robots on an open field, three objects; robot 0 stands by object 0.
    fn scenario() -> Scenario {
        let text = "[arena]\nwidth = 6.0\nheight = 6.0\n[deposit]\ncenter = [1.0, 1.0]\n\
                    radius = 0.6\n[objects]\npositions = [[3.2, 3.0], [5.0, 5.0], [4.0, 1.0]]\n\
                    [[robots]]\ncapability = \"P1\"\nstart = [3.0, 3.0]\n\
                    [[robots]]\ncapability = \"P1\"\nstart = [1.5, 4.5]\n\
                    [timing]\ntime_limit_s = 30.0\n";
        ScenarioSpec::from_toml(text).unwrap().build(1)
    }

    fn lockstep() -> Referee {
        Referee::new(scenario(), Pace::Lockstep)
    }

    fn stamped(mut command: Command, tick: u64) -> Command {
        command.stamp = Stamp {
            tick,
            monotonic_ns: 0,
        };
        command
    }

    fn valid(command: &Command) -> Option<ValidCommand> {
        Some(validate_command(command, command.robot_id as usize, 3).unwrap())
    }

    /// The digest of a bare world stepped once with `commands`, after `idle` idle ticks.
    fn reference(idle: usize, commands: &[Option<ValidCommand>]) -> u64 {
        let mut world = World::new(scenario());
        for _ in 0..idle {
            world.step(&[]);
        }
        world.step(commands);
        world.state_digest()
    }

    fn team(sender: u32, seq: u64, tick: u64, body: TeamBody) -> Result<TeamMessage, String> {
        Ok(TeamMessage {
            sender,
            seq,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body,
        })
    }

    fn plan(sender: u32, seq: u64, tick: u64, digest: u64) -> Result<TeamMessage, String> {
        team(sender, seq, tick, TeamBody::PlanDigest { digest })
    }

    #[test]
    fn lockstep_applies_a_command_for_the_current_tick_and_rejects_other_ticks() {
        let drive = |robot| Command::drive(robot, [0.5, 0.0]);
        let mut referee = lockstep();
        referee.admit(0, &stamped(drive(0), 0)).unwrap();
        referee.step();
        let current = stamped(drive(0), 0);
        assert_eq!(
            referee.world().state_digest(),
            reference(0, &[valid(&current)])
        );
        assert_ne!(referee.world().state_digest(), reference(0, &[]));

        // Tick 1 now: robot 1's answer to tick 0 arrives late, robot 0 answers tick 1,
        // and a command stamped ahead (u64::MAX: "answered forever") is refused.
        let mut referee = lockstep();
        referee.step();
        let late = stamped(drive(1), 0);
        let on_time = stamped(Command::drive(0, [0.0, 0.4]), 1);
        assert_eq!(
            referee.admit(1, &late).unwrap_err(),
            Rejected::StaleTick { tick: 0, oldest: 1 }
        );
        for tick in [2, u64::MAX] {
            let ahead = referee.admit(1, &stamped(drive(1), tick)).unwrap_err();
            assert_eq!(ahead, Rejected::FutureTick { tick, current: 1 });
            assert!(ahead.from_the_robot(), "its stamp is wrong, not its sender");
        }
        referee.admit(0, &on_time).unwrap();
        referee.step();
        assert_eq!(
            referee.world().state_digest(),
            reference(1, &[valid(&on_time), None])
        );
        let counts = referee.rejected_commands();
        assert_eq!((counts.stale_tick, counts.future_tick), (1, 2));
        assert_eq!(referee.invalid_messages(), 3);
    }

    #[test]
    fn realtime_applies_commands_up_to_the_bound_behind_and_none_ahead() {
        let pace = Pace::Realtime { speedup: 2.0 };
        let mut referee = Referee::new(scenario(), pace);
        let bound = stamp_bound_ticks(pace, referee.world().scenario());
        let timing = &referee.world().scenario().timing;
        let tick_s = referee.world().scenario().physics.tick_s as f64;
        // The lockstep timeout in wall time, at twice real time.
        let expected = (timing.lockstep_timeout_s as f64 * 2.0 / tick_s).ceil() as u64;
        assert_eq!(bound, expected.max(1));
        for _ in 0..bound + 5 {
            referee.step();
        }
        let now = referee.tick();
        let late = stamped(Command::drive(1, [0.0, -0.5]), now - bound);
        referee.admit(1, &late).unwrap();
        let too_late = stamped(Command::drive(0, [0.0, -0.5]), now - bound - 1);
        assert_eq!(
            referee.admit(0, &too_late).unwrap_err(),
            Rejected::StaleTick {
                tick: now - bound - 1,
                oldest: now - bound
            }
        );
        let ahead = stamped(Command::drive(0, [0.0, -0.5]), now + 1);
        assert!(matches!(
            referee.admit(0, &ahead),
            Err(Rejected::FutureTick { .. })
        ));
        referee.step();
        assert_eq!(
            referee.world().state_digest(),
            reference(bound as usize + 5, &[None, valid(&late)])
        );
    }

    #[test]
    fn a_goal_switch_is_announced_once_ahead_of_its_tick() {
        let mut referee = lockstep();
        let lead = (ANNOUNCE_LEAD_S / 0.05).ceil() as u64;
        referee.switch_goal(TeamGoal::Energy, lead + 10);
        let mut heard = Vec::new();
        while referee.tick() < lead + 12 {
            if let Some(message) = referee.announcement() {
                heard.push((referee.tick(), message));
            }
            referee.step();
        }
        assert_eq!(heard.len(), 1, "{heard:?}");
        let (tick, message) = &heard[0];
        assert_eq!(*tick, 10);
        assert_eq!((message.sender, message.seq), (WORLD_SENDER, 0));
        let body = TeamBody::SetGoal {
            goal: TeamGoal::Energy,
            from_tick: lead + 10,
        };
        assert_eq!(message.body, body);
        // A switch too close to the start is announced at tick 1.
        let mut referee = lockstep();
        referee.switch_goal(TeamGoal::Time, 2);
        assert!(referee.announcement().is_none(), "not at tick 0");
        referee.step();
        let message = referee.announcement().expect("at tick 1");
        assert_eq!(message.seq, 0, "a new referee numbers from 0");
        assert!(referee.announcement().is_none(), "once");
    }

    #[test]
    fn the_newest_valid_command_wins_and_each_applies_once() {
        let mut referee = lockstep();
        let first = stamped(Command::pick(0, &[0]), 0);
        let newest = stamped(Command::drive(0, [-0.3, 0.2]), 0);
        let mut control = lockstep();
        control.admit(0, &first).unwrap();
        control.step();
        assert_eq!(
            control.world().object_census(),
            (2, 1, 0),
            "the pick alone works"
        );

        referee.admit(0, &first).unwrap();
        referee.admit(0, &newest).unwrap();
        referee.step();
        assert_eq!(referee.world().object_census(), (3, 0, 0), "no pick");
        assert_eq!(
            referee.world().state_digest(),
            reference(0, &[valid(&newest)])
        );
        assert!(referee.pending.iter().all(Option::is_none), "used up");
    }

    #[test]
    fn rejected_commands_are_counted_by_reason_and_never_applied() {
        let mut referee = lockstep();
        // Object 7 does not exist; robot 1's command on robot 0's channel; a robot beyond
        // the arena; a valid command the shell's identity check refuses.
        let bad_pick = stamped(Command::pick(0, &[7]), 0);
        assert!(matches!(
            referee.admit(0, &bad_pick),
            Err(Rejected::Invalid(r)) if r.field == "pick"
        ));
        let wrong_channel = stamped(Command::drive(1, [0.5, 0.0]), 0);
        assert!(referee.admit(0, &wrong_channel).is_err());
        let outside = stamped(Command::drive(2, [0.5, 0.0]), 0);
        assert!(referee.admit(2, &outside).is_err());
        let mut checked = false;
        let refused = referee.admit_if(1, &stamped(Command::drive(1, [0.5, 0.0]), 0), |_| {
            checked = true;
            Err("not robot 1's secret")
        });
        let refused = refused.unwrap_err();
        assert_eq!(refused, Rejected::Impostor("not robot 1's secret".into()));
        assert!(!refused.from_the_robot());
        assert!(checked);
        // The identity check only sees valid commands, and comes before the stamp: an
        // impostor's stale command is an impostor's.
        let never = referee.admit_if(0, &bad_pick, |_| -> Result<(), String> {
            panic!("checked an invalid command")
        });
        assert!(never.is_err());
        let stale_impostor = referee.admit_if(0, &stamped(Command::drive(0, [0.0; 2]), 9), |_| {
            Err("no secret")
        });
        assert_eq!(stale_impostor.unwrap_err().reason(), "impostor");
        assert_eq!(referee.invalid_messages(), 6);
        referee.step();
        assert_eq!(referee.world().state_digest(), reference(0, &[]));
        let summary = referee.finish(0.0, "test");
        assert_eq!(summary.invalid_messages, 6);
        assert_eq!(
            summary.rejected_commands,
            CommandRejections {
                invalid: 4,
                impostor: 2,
                ..CommandRejections::default()
            }
        );
    }

    #[test]
    fn a_dead_robots_pending_command_is_forgotten_and_its_next_ones_refused() {
        let mut referee = lockstep();
        referee
            .admit(0, &stamped(Command::pick(0, &[0]), 0))
            .unwrap();
        assert!(referee.declare_dead(0, "test"));
        assert!(!referee.declare_dead(0, "twice"));
        assert!(referee.pending[0].is_none());
        let after = referee.admit(0, &stamped(Command::pick(0, &[0]), 0));
        assert_eq!(after.unwrap_err(), Rejected::DeadRobot);
        referee.step();
        assert_eq!(referee.world().object_census(), (3, 0, 0));
        assert_eq!(referee.rejected_commands().dead_robot, 1);
    }

    #[test]
    fn finish_folds_in_policies_plans_goals_and_every_dropped_or_lost_message() {
        let mut referee = lockstep();
        let hello = |sender| {
            team(
                sender,
                0,
                0,
                TeamBody::Hello {
                    policy: "greedy".into(),
                },
            )
        };
        let goal = |seq, from_tick| {
            let goal = TeamGoal::Energy;
            team(WORLD_SENDER, seq, 0, TeamBody::SetGoal { goal, from_tick })
        };
        let dropped = referee.record_team(vec![
            hello(1),
            hello(0),
            plan(1, 1, 4, 0xab),
            plan(0, 1, 4, 0xab),
            Err("garbled".into()),
            goal(0, 0), // heard at tick 0: too late
            goal(1, 50),
        ]);
        assert_eq!(dropped.len(), 2, "{dropped:?}");
        assert_eq!(dropped[0], "garbled");
        // Robot 0's messages 2 and 3 were lost on the way.
        referee.record_team(vec![plan(0, 4, 1, 0xcd)]);
        let _ = referee.admit(0, &stamped(Command::pick(0, &[9]), 0));
        referee
            .admit(0, &stamped(Command::pick(0, &[0]), 0))
            .unwrap();
        referee.step();
        let summary = referee.finish(1.5, "in-process");
        assert_eq!(
            summary.invalid_messages, 3,
            "one command, two team messages"
        );
        assert_eq!(summary.rejected_commands.invalid, 1);
        assert_eq!(summary.rejected_team_messages.invalid, 1);
        assert_eq!(summary.rejected_team_messages.past_from_tick, 1);
        assert_eq!(summary.team_messages_lost, 2);
        let switches: Vec<(&str, u64, u64)> = summary
            .goal_switches
            .iter()
            .map(|g| (g.goal.as_str(), g.from_tick, g.heard_tick))
            .collect();
        assert_eq!(switches, [("energy", 50, 0)]);
        assert_eq!(summary.policy, "greedy");
        assert_eq!(summary.clock, "in-process");
        assert_eq!(summary.wall_time_s, 1.5);
        assert_eq!(summary.ticks, 1);
        let plans: Vec<(u64, usize, &str)> = summary
            .plans
            .iter()
            .map(|p| (p.tick, p.robot, p.digest.as_str()))
            .collect();
        assert_eq!(
            plans,
            [
                (1, 0, "00000000000000cd"),
                (4, 0, "00000000000000ab"),
                (4, 1, "00000000000000ab"),
            ]
        );
    }
}
