//! The referee of an episode: what both lockstep loops share, with no IO and no clock.
//!
//! A [`Referee`] owns the [`World`], the [`TeamRecord`], the newest valid command of each
//! robot not yet applied, and the count of dropped messages. A shell hands it what
//! arrives (commands, team messages) and tells it when to step; the referee validates,
//! keeps, filters and applies, and at the end writes the [`Summary`]. The world-server's
//! iceoryx2 loop (`server.rs`) and the in-process episodes (`forage_lab::episode`) both
//! drive one, so the two cannot disagree on what is admitted, applied or counted; they
//! differ only in how they wait and what they listen to.
//!
//! Commands are admitted as they arrive and filtered when the world steps: in lockstep
//! only a command stamped with the current tick is applied (an answer to an older tick is
//! dropped without being counted), in realtime every pending command is.

use std::fmt;

use protocol::team::TeamMessage;
use protocol::validate::{validate_command, Rejection, ValidCommand};
use protocol::{Command, EpisodeStatus, Sensation};

use crate::scenario::Scenario;
use crate::summary::Summary;
use crate::team_record::TeamRecord;
use crate::world::{RefusedAction, World};

/// Why a command was dropped; every rejection counts as an invalid message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rejected {
    /// It failed validation (or names a robot that is not in the arena).
    Invalid(Rejection),
    /// It was valid, but the shell's own check refused it (say, the publisher bound to
    /// the robot).
    Refused(String),
}

impl fmt::Display for Rejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejected::Invalid(rejection) => fmt::Display::fmt(rejection, f),
            Rejected::Refused(reason) => f.write_str(reason),
        }
    }
}

/// One episode's world, its team record, its pending commands and its invalid count.
pub struct Referee {
    world: World,
    team_record: TeamRecord,
    /// The newest valid command of each robot not yet applied.
    pending: Vec<Option<ValidCommand>>,
    /// Commands dropped (team messages dropped are counted by the team record).
    invalid_commands: u64,
}

impl Referee {
    pub fn new(scenario: Scenario) -> Self {
        let world = World::new(scenario);
        Self {
            pending: vec![None; world.robot_count()],
            world,
            team_record: TeamRecord::default(),
            invalid_commands: 0,
        }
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
        self.world.time_out();
    }

    pub fn tick(&self) -> u64 {
        self.world.tick()
    }

    pub fn status(&self) -> EpisodeStatus {
        self.world.status()
    }

    /// What every robot senses now. The shell fills in `stamp.monotonic_ns`.
    pub fn sensation(&self) -> Sensation {
        self.world.sensation()
    }

    /// Admits a command that arrived on robot `robot`'s channel: validated against the
    /// robot and the arena's objects, it becomes the robot's pending command (replacing
    /// an older one). A rejected command is counted as an invalid message.
    pub fn admit(&mut self, robot: usize, command: &Command) -> Result<&ValidCommand, Rejected> {
        self.admit_if(robot, command, |_| Ok::<(), String>(()))
    }

    /// As [`admit`](Self::admit), with the shell's own check of a valid command (run
    /// only once the command passed validation); a refusal is counted too.
    pub fn admit_if<E: fmt::Display>(
        &mut self,
        robot: usize,
        command: &Command,
        check: impl FnOnce(&ValidCommand) -> Result<(), E>,
    ) -> Result<&ValidCommand, Rejected> {
        match self.verdict(robot, command, check) {
            Ok(valid) => Ok(self.pending[robot].insert(valid)),
            Err(rejected) => {
                self.invalid_commands += 1;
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
        let objects = self.world.scenario().objects.len();
        let valid = validate_command(command, robot, objects).map_err(Rejected::Invalid)?;
        check(&valid).map_err(|e| Rejected::Refused(e.to_string()))?;
        Ok(valid)
    }

    /// Records a batch of team messages (or the reasons they could not be decoded);
    /// returns the reasons of those dropped, which count as invalid messages.
    pub fn record_team(&mut self, messages: Vec<Result<TeamMessage, String>>) -> Vec<String> {
        self.team_record.record_all(messages)
    }

    /// Declares a robot dead (see [`World::declare_dead`]) and forgets its pending
    /// command. Returns false if it was already dead.
    pub fn declare_dead(&mut self, robot: usize, reason: &str) -> bool {
        let declared = self.world.declare_dead(robot, reason);
        if declared {
            self.pending[robot] = None;
        }
        declared
    }

    /// Steps the world in lockstep: of the pending commands, only those stamped with the
    /// current tick apply. Every pending command is used up. Returns the refused actions.
    pub fn step_lockstep(&mut self) -> Vec<RefusedAction> {
        let tick = self.world.tick();
        let commands: Vec<Option<ValidCommand>> = self
            .take_pending()
            .into_iter()
            .map(|c| c.filter(|c| c.stamp.tick == tick))
            .collect();
        self.world.step(&commands)
    }

    /// Steps the world in realtime: every pending command applies, whatever its tick.
    pub fn step_realtime(&mut self) -> Vec<RefusedAction> {
        let commands = self.take_pending();
        self.world.step(&commands)
    }

    fn take_pending(&mut self) -> Vec<Option<ValidCommand>> {
        std::mem::replace(&mut self.pending, vec![None; self.world.robot_count()])
    }

    /// Messages dropped so far: commands and team messages.
    pub fn invalid_messages(&self) -> u64 {
        self.invalid_commands + self.team_record.invalid()
    }

    /// The episode's summary: the world's, with the announced policies, every plan digest
    /// (ordered by tick and robot) and every dropped message. `wall_time_s` and `clock`
    /// come from the shell.
    pub fn finish(self, wall_time_s: f64, clock: &str) -> Summary {
        let mut summary = self.world.summary(
            wall_time_s,
            clock,
            &self.team_record.policy_label(),
            self.invalid_messages(),
        );
        summary.plans = self.team_record.into_plans();
        summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioSpec;
    use protocol::team::TeamBody;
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

    fn plan(sender: u32, tick: u64, digest: u64) -> Result<TeamMessage, String> {
        Ok(TeamMessage {
            sender,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body: TeamBody::PlanDigest { digest },
        })
    }

    #[test]
    fn lockstep_applies_a_command_for_the_current_tick_and_not_one_for_an_older_tick() {
        let drive = |robot| Command::drive(robot, [0.5, 0.0]);
        let mut referee = Referee::new(scenario());
        referee.admit(0, &stamped(drive(0), 0)).unwrap();
        referee.step_lockstep();
        let current = stamped(drive(0), 0);
        assert_eq!(
            referee.world().state_digest(),
            reference(0, &[valid(&current)])
        );
        assert_ne!(referee.world().state_digest(), reference(0, &[]));

        // Tick 1 now: robot 1's answer to tick 0 arrives late, robot 0 answers tick 1.
        let mut referee = Referee::new(scenario());
        referee.step_lockstep();
        let late = stamped(drive(1), 0);
        let on_time = stamped(Command::drive(0, [0.0, 0.4]), 1);
        referee.admit(1, &late).unwrap();
        referee.admit(0, &on_time).unwrap();
        referee.step_lockstep();
        assert_eq!(
            referee.world().state_digest(),
            reference(1, &[valid(&on_time), None])
        );
        assert_eq!(
            referee.invalid_messages(),
            0,
            "a late answer is not invalid"
        );
    }

    #[test]
    fn realtime_applies_every_pending_command_whatever_its_tick() {
        let mut referee = Referee::new(scenario());
        referee.step_realtime();
        let late = stamped(Command::drive(1, [0.0, -0.5]), 0);
        referee.admit(1, &late).unwrap();
        referee.step_realtime();
        assert_eq!(
            referee.world().state_digest(),
            reference(1, &[None, valid(&late)])
        );
    }

    #[test]
    fn the_newest_valid_command_wins_and_each_applies_once() {
        let mut referee = Referee::new(scenario());
        let first = stamped(Command::pick(0, &[0]), 0);
        let newest = stamped(Command::drive(0, [-0.3, 0.2]), 0);
        let mut control = Referee::new(scenario());
        control.admit(0, &first).unwrap();
        control.step_lockstep();
        assert_eq!(
            control.world().object_census(),
            (2, 1, 0),
            "the pick alone works"
        );

        referee.admit(0, &first).unwrap();
        referee.admit(0, &newest).unwrap();
        referee.step_lockstep();
        assert_eq!(referee.world().object_census(), (3, 0, 0), "no pick");
        assert_eq!(
            referee.world().state_digest(),
            reference(0, &[valid(&newest)])
        );
        assert!(referee.pending.iter().all(Option::is_none), "used up");
    }

    #[test]
    fn invalid_and_refused_commands_are_counted_and_never_applied() {
        let mut referee = Referee::new(scenario());
        // Object 7 does not exist; robot 1's command on robot 0's channel; a robot beyond
        // the arena; a valid command the shell's check refuses.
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
            Err("not the bound publisher")
        });
        assert_eq!(
            refused.unwrap_err(),
            Rejected::Refused("not the bound publisher".into())
        );
        assert!(checked);
        // The shell's check only sees valid commands.
        let never = referee.admit_if(0, &bad_pick, |_| -> Result<(), String> {
            panic!("checked an invalid command")
        });
        assert!(never.is_err());
        assert_eq!(referee.invalid_messages(), 5);
        referee.step_lockstep();
        assert_eq!(referee.world().state_digest(), reference(0, &[]));
        assert_eq!(referee.finish(0.0, "test").invalid_messages, 5);
    }

    #[test]
    fn a_dead_robots_pending_command_is_forgotten() {
        let mut referee = Referee::new(scenario());
        referee
            .admit(0, &stamped(Command::pick(0, &[0]), 0))
            .unwrap();
        assert!(referee.declare_dead(0, "test"));
        assert!(!referee.declare_dead(0, "twice"));
        assert!(referee.pending[0].is_none());
        referee.step_lockstep();
        assert_eq!(referee.world().object_census(), (3, 0, 0));
    }

    #[test]
    fn finish_folds_in_policies_plans_and_every_dropped_message() {
        let mut referee = Referee::new(scenario());
        let hello = |sender| {
            Ok(TeamMessage {
                sender,
                stamp: Stamp::default(),
                body: TeamBody::Hello {
                    policy: "greedy".into(),
                },
            })
        };
        let dropped = referee.record_team(vec![
            hello(1),
            hello(0),
            plan(1, 4, 0xab),
            plan(0, 4, 0xab),
            Err("garbled".into()),
        ]);
        assert_eq!(dropped, ["garbled"]);
        referee.record_team(vec![plan(0, 1, 0xcd)]);
        let _ = referee.admit(0, &stamped(Command::pick(0, &[9]), 0));
        referee
            .admit(0, &stamped(Command::pick(0, &[0]), 0))
            .unwrap();
        referee.step_lockstep();
        let summary = referee.finish(1.5, "in-process");
        assert_eq!(summary.invalid_messages, 2, "one command, one team message");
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
