//! The world-server command line, and the episode setup it resolves to.

use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Parser;
use protocol::bounds::within;
use protocol::limits::MAX_ROBOTS;
use protocol::messages::RobotSecret;
use protocol::Namespace;
use world_server::recording::WorldSetup;
use world_server::referee::{Pace, Referee};
use world_server::scenario::{Scenario, ScenarioSpec, LOCKSTEP_TIMEOUT_S, STARTUP_TIMEOUT_S};
use world_server::snapshot::MAX_BYTES;

/// The default scenario, built in so that the binary runs from anywhere.
const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

/// `--speedup`: how many times faster than real time a realtime run goes (0.01: a
/// hundred times slower).
pub const SPEEDUP: RangeInclusive<f64> = 0.01..=1000.0;
/// `--team-size` and `--expect-robots`: the protocol's team sizes.
pub const TEAM_SIZE: RangeInclusive<usize> = 1..=MAX_ROBOTS;

#[derive(Debug, Parser)]
#[command(
    version,
    about = "The thinkalike world-server: a rapier2d foraging field over iceoryx2",
    allow_negative_numbers = true
)]
pub struct Cli {
    /// Scenario TOML file (default: the built-in scenarios/default.toml).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Episode seed (default: the scenario's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Replace the scenario's robots by the default mix for this many robots.
    #[arg(long)]
    team_size: Option<usize>,
    /// Namespace prefixing every service (default: $THINKALIKE_NAMESPACE, else "thinkalike").
    #[arg(long)]
    namespace: Option<String>,
    /// Run on a fixed wall-clock rate instead of lockstep.
    #[arg(long)]
    realtime: bool,
    /// With --realtime: how many times faster than real time.
    #[arg(long, default_value_t = 1.0)]
    speedup: f64,
    /// Override the scenario's lockstep timeout, s.
    #[arg(long)]
    lockstep_timeout_s: Option<f32>,
    /// Override the scenario's start-up timeout, s.
    #[arg(long)]
    startup_timeout_s: Option<f32>,
    /// Fail unless the scenario has exactly this many robots (for launch scripts).
    #[arg(long)]
    expect_robots: Option<usize>,
    /// Also write the JSON summary to this file.
    #[arg(long)]
    summary_file: Option<PathBuf>,
    /// Switch the team's goal (`time` or `energy`) from tick TICK on (at least 2): the
    /// world announces it on the team channel ahead of TICK.
    #[arg(long, value_name = "TICK:GOAL", value_parser = parse_goal_switch,
          conflicts_with = "remove_namespace_files")]
    switch_goal: Option<GoalSwitch>,
    /// Lockstep: after publishing a tick, look for the robots' commands for up to this
    /// many µs (yielding the core between looks) before sleeping until they wake it.
    #[arg(long, default_value_t = protocol::ipc::DEFAULT_SPIN_US)]
    spin_us: u64,
    /// Write the world's snapshot to FILE (atomically: a temporary file, synced, renamed)
    /// at the start, every --snapshot-every ticks and at the end, for a restarted
    /// world-server to --resume from.
    #[arg(long, value_name = "FILE")]
    snapshot: Option<PathBuf>,
    /// With --snapshot: ticks between two snapshots.
    #[arg(long, default_value_t = 100)]
    snapshot_every: u64,
    /// Resume the episode from this snapshot (written by --snapshot): the world goes on
    /// from the snapshot's tick, one epoch on. The scenario, seed and clock must be the
    /// snapshot's.
    #[arg(long, value_name = "FILE")]
    resume: Option<PathBuf>,
    /// Lossy links: drop, delay, duplicate or reorder the robots' commands at these rates
    /// (`drop=0.2,delay=0.1,delay-ticks=1-3,duplicate=0.05,reorder=0.05,seed=7`; give the
    /// robots the same, for their sensations). Every draw is seeded: runs repeat.
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    link_faults: Option<String>,
    /// Profile the run: write this process's spans and latencies to DIR/parts/ (see
    /// `forage-lab profile DIR`, which merges a team's parts).
    #[arg(long, value_name = "DIR")]
    profile: Option<PathBuf>,
    /// With --profile, in lockstep: profile turns of this many ticks, every other one
    /// (from tick 0; the robots must be given the same), and report the ticks per second
    /// of each kind: what the profile costs, measured within one episode.
    #[arg(
        long,
        value_name = "TICKS",
        requires = "profile",
        conflicts_with = "realtime"
    )]
    profile_by_turns: Option<u64>,
    /// Record the episode to FILE, streamed tick by tick: every sensation as published,
    /// every command as received, the team channel (`forage-lab replay FILE` checks it,
    /// `forage-lab view FILE` shows it). With --resume, the recording goes on at the end
    /// of FILE's readable part.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// With --record: the robots' own flags (after --id and --namespace), for the
    /// recording's header, ended by ';' (the supervisor gives them).
    #[arg(long, num_args = 0.., value_terminator = ";", allow_hyphen_values = true,
          requires = "record", value_name = "ARGS")]
    record_robot_args: Option<Vec<String>>,
    /// Run no episode: remove the namespace's iceoryx2 files (shared memory, service and
    /// node files) and exit 0. Only once every process of the namespace has ended (for
    /// launch scripts).
    #[arg(long, conflicts_with_all = [
        "scenario", "seed", "team_size", "realtime", "speedup", "lockstep_timeout_s",
        "startup_timeout_s", "expect_robots", "summary_file", "check", "profile",
    ])]
    remove_namespace_files: bool,
    /// Run no episode: check the scenario and every flag exactly as a run would, and exit
    /// 0 if they are valid (2, with the error, if not). Creates no iceoryx2 node and no
    /// shared memory (for launch scripts, before they start any robot).
    #[arg(long)]
    check: bool,
}

/// The allowed range of a numeric flag, for errors about values clap could not parse.
pub fn flag_range(flag: &str) -> Option<String> {
    use telemetry::range_text;
    match flag {
        "--speedup" => Some(range_text(&SPEEDUP)),
        "--spin-us" => Some(range_text(&protocol::ipc::SPIN_US)),
        "--snapshot-every" => Some(range_text(&SNAPSHOT_EVERY)),
        "--profile-by-turns" => Some(range_text(&telemetry::profile::TURN_TICKS)),
        "--team-size" | "--expect-robots" => Some(range_text(&TEAM_SIZE)),
        "--lockstep-timeout-s" => Some(range_text(&LOCKSTEP_TIMEOUT_S)),
        "--startup-timeout-s" => Some(range_text(&STARTUP_TIMEOUT_S)),
        "--seed" => Some(range_text(&(0..=u64::MAX))),
        _ => None,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    Lockstep,
    Realtime { speedup: f64 },
}

impl Clock {
    /// The referee's pace for this clock.
    pub fn pace(self) -> Pace {
        match self {
            Clock::Lockstep => Pace::Lockstep,
            Clock::Realtime { speedup } => Pace::Realtime { speedup },
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Clock::Lockstep => "lockstep",
            Clock::Realtime { .. } => "realtime",
        }
    }
}

/// Everything an episode run needs, checked.
#[derive(Debug)]
pub struct Setup {
    pub namespace: Namespace,
    pub scenario: Scenario,
    pub clock: Clock,
    pub summary_file: Option<PathBuf>,
    /// `--switch-goal`: the goal switch the world announces.
    pub switch_goal: Option<GoalSwitch>,
    /// One secret per robot from `$THINKALIKE_ROBOT_SECRETS` (robot K's commands must
    /// carry the K-th), or `None` when it is not set.
    pub secrets: Option<Vec<RobotSecret>>,
    /// `--spin-us`: how long a lockstep world looks for commands before it sleeps.
    pub spin: Duration,
    /// `--snapshot FILE` and `--snapshot-every`: where and how often snapshots go.
    pub snapshots: Option<(PathBuf, u64)>,
    /// `--resume FILE`: the checked snapshot bytes the episode resumes from.
    pub resume: Option<Vec<u8>>,
    /// `--link-faults`: the command half of lossy links.
    pub link_faults: protocol::faults::LinkFaults,
    /// `--record`: where the episode is recorded, and what its header says.
    pub record: Option<RecordTo>,
    /// `--profile-by-turns`: the ticks of a turn.
    pub profile_turns: Option<u64>,
}

impl Setup {
    /// The world's setup, as a recording's header holds it and as the referee is built
    /// from it.
    pub fn world_setup(&self) -> WorldSetup {
        WorldSetup {
            scenario: self.scenario.clone(),
            pace: self.clock.pace(),
            link_faults: self.link_faults.clone(),
            switch_goal: self.switch_goal.map(|s| (s.goal, s.from_tick)),
        }
    }
}

/// `--record FILE` and the flags its header names.
#[derive(Debug, Clone)]
pub struct RecordTo {
    pub path: PathBuf,
    /// This process's own flags.
    pub world_args: Vec<String>,
    /// `--record-robot-args`.
    pub robot_args: Option<Vec<String>>,
}

/// `--snapshot-every`: from every tick to a day's worth at 20 Hz.
pub const SNAPSHOT_EVERY: RangeInclusive<u64> = 1..=1_728_000;

/// A team goal switch from tick `from_tick` on (`--switch-goal TICK:GOAL`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalSwitch {
    pub goal: protocol::team::TeamGoal,
    pub from_tick: u64,
}

/// `TICK:GOAL`, TICK at least 2 (the world announces a switch at tick 1 at the earliest,
/// once every robot is up, and always before its tick), GOAL `time` or `energy`.
fn parse_goal_switch(value: &str) -> Result<GoalSwitch, String> {
    let (tick, goal) = value
        .split_once(':')
        .ok_or_else(|| format!("`{value}` is not TICK:GOAL (say, 200:energy)"))?;
    let from_tick: u64 = tick
        .parse()
        .map_err(|_| format!("TICK `{tick}` is not a tick number within 2..={}", u64::MAX))?;
    if from_tick < 2 {
        return Err(format!("TICK {from_tick} is not within 2..={}", u64::MAX));
    }
    let goal = protocol::team::TeamGoal::from_label(goal)
        .ok_or_else(|| format!("GOAL `{goal}` is not \"time\" or \"energy\""))?;
    Ok(GoalSwitch { goal, from_tick })
}

impl Cli {
    /// Whether to remove the namespace's iceoryx2 files instead of running an episode.
    pub fn removes_namespace_files(&self) -> bool {
        self.remove_namespace_files
    }

    /// Whether only to check the scenario and the flags (`--check`).
    /// The profile this run writes, if `--profile` asks for one (its directory is created).
    pub fn profile(&self) -> Result<Option<telemetry::profile::Profile>, String> {
        self.profile
            .as_deref()
            .map(|dir| telemetry::profile::Profile::new(dir, telemetry::profile::Process::World))
            .transpose()
    }

    pub fn checks_only(&self) -> bool {
        self.check
    }

    /// The namespace: --namespace, else $THINKALIKE_NAMESPACE, else the default.
    pub fn namespace(&self) -> Result<Namespace, String> {
        Namespace::resolve(self.namespace.as_deref()).map_err(|e| format!("--namespace: {e}"))
    }

    /// The checked setup of a run. Every check a run makes before it starts is here (and
    /// nothing here touches iceoryx2), so `--check` is exactly this.
    pub fn setup(&self) -> Result<Setup, String> {
        let namespace = self.namespace()?;
        // Flags first, so that a bad flag is reported whatever the scenario.
        let speedup = within("--speedup", self.speedup, SPEEDUP).map_err(|e| e.to_string())?;
        if let Some(n) = self.team_size {
            within("--team-size", n, TEAM_SIZE).map_err(|e| e.to_string())?;
        }
        if let Some(n) = self.expect_robots {
            within("--expect-robots", n, TEAM_SIZE).map_err(|e| e.to_string())?;
        }
        let lockstep_timeout_s = self
            .lockstep_timeout_s
            .map(|t| within("--lockstep-timeout-s", t, LOCKSTEP_TIMEOUT_S))
            .transpose()
            .map_err(|e| e.to_string())?;
        let startup_timeout_s = self
            .startup_timeout_s
            .map(|t| within("--startup-timeout-s", t, STARTUP_TIMEOUT_S))
            .transpose()
            .map_err(|e| e.to_string())?;
        if let Some(path) = &self.summary_file {
            check_summary_file(path)?;
        }
        let mut spec = match &self.scenario {
            Some(path) => {
                ScenarioSpec::from_file(path).map_err(|e| format!("{}: {e}", path.display()))?
            }
            None => ScenarioSpec::from_toml(DEFAULT_SCENARIO)
                .map_err(|e| format!("built-in scenario: {e}"))?,
        };
        if let Some(n) = self.team_size {
            spec = spec
                .with_default_team(n)
                .map_err(|e| format!("--team-size {n}: {e}"))?;
        }
        if let Some(t) = lockstep_timeout_s {
            spec.timing.lockstep_timeout_s = t;
        }
        if let Some(t) = startup_timeout_s {
            spec.timing.startup_timeout_s = t;
        }
        let clock = if self.realtime {
            // The clock's tick period: within a Duration for every tick_s the scenario
            // allows, or refused here rather than overflowing in the run.
            let period = spec.physics.tick_s as f64 / speedup;
            if Duration::try_from_secs_f64(period).is_err() {
                return Err(format!(
                    "--speedup {speedup}: physics.tick_s {} / speedup = {period} s is not a tick period the clock can keep",
                    spec.physics.tick_s
                ));
            }
            Clock::Realtime { speedup }
        } else {
            Clock::Lockstep
        };
        if let Some(expected) = self.expect_robots {
            if spec.robots.len() != expected {
                return Err(format!(
                    "--expect-robots {expected}: the scenario has {} robots",
                    spec.robots.len()
                ));
            }
        }
        let seed = self.seed.unwrap_or(spec.seed);
        let secrets = robot_secrets(spec.robots.len())?;
        let link_faults = match &self.link_faults {
            Some(spec) => protocol::faults::LinkFaults::parse(spec)?,
            None => protocol::faults::LinkFaults::default(),
        };
        let snapshot_every = within("--snapshot-every", self.snapshot_every, SNAPSHOT_EVERY)
            .map_err(|e| e.to_string())?;
        if let Some(path) = &self.snapshot {
            check_writable_dir("--snapshot", path)?;
        }
        if let Some(path) = &self.record {
            check_writable_dir("--record", path)?;
        }
        let spin_us =
            within("--spin-us", self.spin_us, protocol::ipc::SPIN_US).map_err(|e| e.to_string())?;
        let profile_turns = self
            .profile_by_turns
            .map(|ticks| within("--profile-by-turns", ticks, telemetry::profile::TURN_TICKS))
            .transpose()
            .map_err(|e| e.to_string())?;
        let scenario = spec.build(seed);
        let resume = match &self.resume {
            Some(path) => Some(resumable(path, &scenario, clock, &link_faults)?),
            None => None,
        };
        Ok(Setup {
            profile_turns,
            snapshots: self.snapshot.clone().map(|path| (path, snapshot_every)),
            resume,
            spin: Duration::from_micros(spin_us),
            secrets,
            namespace,
            scenario,
            clock,
            summary_file: self.summary_file.clone(),
            switch_goal: self.switch_goal,
            link_faults,
            record: self.record.clone().map(|path| RecordTo {
                path,
                world_args: std::env::args().skip(1).collect(),
                robot_args: self.record_robot_args.clone(),
            }),
        })
    }
}

/// Whether the directory of `flag`'s file takes files, before the episode starts.
fn check_writable_dir(flag: &str, path: &Path) -> Result<(), String> {
    let temp =
        beside(path, "check").ok_or_else(|| format!("{flag} {}: names no file", path.display()))?;
    if path.is_dir() {
        return Err(format!("{flag} {}: is a directory", path.display()));
    }
    std::fs::write(&temp, b"")
        .and_then(|()| std::fs::remove_file(&temp))
        .map_err(|e| format!("{flag} {}: cannot write there: {e}", path.display()))
}

/// The snapshot at `path`, checked: it decodes, and it is of this scenario (and seed) and
/// clock, so that a restarted world resumes its own episode.
fn resumable(
    path: &Path,
    scenario: &Scenario,
    clock: Clock,
    link_faults: &protocol::faults::LinkFaults,
) -> Result<Vec<u8>, String> {
    let what = |problem: String| format!("--resume {}: {problem}", path.display());
    let size = std::fs::metadata(path)
        .map_err(|e| what(format!("cannot read it: {e}")))?
        .len();
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) || size > MAX_BYTES as u64 {
        return Err(what(format!(
            "not a snapshot file of at most {MAX_BYTES} bytes ({size} bytes)"
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| what(format!("cannot read it: {e}")))?;
    let referee = Referee::resume(&bytes).map_err(|e| what(e.to_string()))?;
    let theirs = referee.world().scenario();
    if theirs != scenario {
        return Err(what(format!(
            "the snapshot is of scenario `{}`, seed {}, {} robots, {} objects: not the one \
             these flags describe (`{}`, seed {}, {} robots, {} objects)",
            theirs.name,
            theirs.seed,
            theirs.robots.len(),
            theirs.objects.len(),
            scenario.name,
            scenario.seed,
            scenario.robots.len(),
            scenario.objects.len()
        )));
    }
    if referee.pace() != clock.pace() {
        return Err(what(format!(
            "the snapshot's clock is {:?}, not {}",
            referee.pace(),
            clock.label()
        )));
    }
    let theirs = referee.link_faults().cloned().unwrap_or_default();
    if &theirs != link_faults {
        return Err(what(format!(
            "the snapshot's --link-faults is `{theirs}`, not `{link_faults}`"
        )));
    }
    Ok(bytes)
}

/// The robots' secrets from `$THINKALIKE_ROBOT_SECRETS`, or `None` if it is not set.
fn robot_secrets(robots: usize) -> Result<Option<Vec<RobotSecret>>, String> {
    let var = RobotSecret::WORLD_ENV;
    let bad = |detail: String| format!("${var}: {detail}");
    let list = match std::env::var(var) {
        Ok(list) => list,
        Err(std::env::VarError::NotPresent) => return Ok(None),
        // Not `e`'s text: it would show the value, a secret.
        Err(std::env::VarError::NotUnicode(_)) => {
            return Err(bad("not valid Unicode (the value is not shown)".into()))
        }
    };
    let secrets = RobotSecret::list_from_hex(&list).map_err(bad)?;
    if secrets.len() < robots {
        return Err(bad(format!(
            "{} secrets for {robots} robots (one per robot, robot 0 first)",
            secrets.len()
        )));
    }
    Ok(Some(secrets))
}

/// A hidden file beside `path`, in the same directory, named after it, this process and
/// `suffix` (`.NAME.PID.SUFFIX`): where the summary is written before it is renamed onto
/// `path`. `None` if `path` names no file.
pub fn beside(path: &Path, suffix: &str) -> Option<PathBuf> {
    let name = path.file_name()?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let pid = std::process::id();
    Some(dir.join(format!(".{}.{pid}.{suffix}", name.to_string_lossy())))
}

/// As [`beside`], without the pid: the same name for every process (`.<name>.<suffix>`).
pub fn beside_shared(path: &Path, suffix: &str) -> Option<PathBuf> {
    let name = path.file_name()?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    Some(dir.join(format!(".{}.{suffix}", name.to_string_lossy())))
}

/// Whether the summary can be written to `path` at the end of the episode, checked before
/// it starts: `path` names a file (not a directory) in a directory where this process can
/// create files (the summary is written to a temporary file there, then renamed). The
/// probe file is removed at once.
fn check_summary_file(path: &Path) -> Result<(), String> {
    let flag = format!("--summary-file {}", path.display());
    let Some(probe) = beside(path, "check") else {
        return Err(format!("{flag}: names no file"));
    };
    if path.is_dir() {
        return Err(format!("{flag}: is a directory"));
    }
    let dir = probe.parent().unwrap_or(Path::new("."));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| format!("{flag}: cannot create a file in {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::{CommandFactory, Parser};

    use super::Cli;

    #[test]
    fn the_command_line_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn removing_namespace_files_takes_only_the_namespace() {
        let cli = Cli::try_parse_from(["world-server", "--remove-namespace-files"]).unwrap();
        assert!(cli.removes_namespace_files());
        let cli = Cli::try_parse_from([
            "world-server",
            "--namespace",
            "team-1",
            "--remove-namespace-files",
        ])
        .unwrap();
        assert_eq!(cli.namespace().unwrap().as_str(), "team-1");
        for episode_flag in [["--seed", "3"], ["--team-size", "2"], ["--speedup", "2"]] {
            let mut args = vec!["world-server", "--remove-namespace-files"];
            args.extend(episode_flag);
            assert!(Cli::try_parse_from(&args).is_err(), "{args:?}");
        }
        assert!(!Cli::try_parse_from(["world-server"])
            .unwrap()
            .removes_namespace_files());
    }
}

#[cfg(test)]
mod switch_goal_tests {
    use clap::Parser;
    use protocol::team::TeamGoal;

    use super::{Cli, GoalSwitch};

    #[test]
    fn a_goal_switch_is_tick_colon_goal_from_tick_2() {
        let cli = Cli::try_parse_from(["world-server", "--switch-goal", "200:energy"]).unwrap();
        let expected = GoalSwitch {
            goal: TeamGoal::Energy,
            from_tick: 200,
        };
        assert_eq!(cli.switch_goal, Some(expected));
        assert_eq!(cli.setup().unwrap().switch_goal, Some(expected));
        for bad in [
            "200",
            "200:speed",
            "x:time",
            "1:time",
            "18446744073709551616:time",
            ":energy",
        ] {
            let error = Cli::try_parse_from(["world-server", "--switch-goal", bad]).unwrap_err();
            assert!(
                error.to_string().contains("--switch-goal"),
                "{bad}: {error}"
            );
        }
        assert!(Cli::try_parse_from([
            "world-server",
            "--remove-namespace-files",
            "--switch-goal",
            "9:time"
        ])
        .is_err());
    }
}
