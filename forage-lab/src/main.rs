//! forage-lab: the experiments command-line tool.
//!
//! - `schedule`, `cluster`, `plan`, `brain-report`: the brain's allocators, perception
//!   and planner on plain files;
//! - `episode`: one in-process episode, printing world-server's JSON summary;
//! - `fig5`, `fig6`, `fig7`, `anytime`, `noise`, `sweep`: the experiments, each writing CSV,
//!   PNG and SVG plots and a Markdown report into `--out`.
//!
//! Bad input gets one line naming the flag, line or field (a flag's value and allowed
//! range too: `protocol::bounds`), and exit code 2. Every command checks all its flags
//! and loads its scenario before it runs a single episode or starts a process; a
//! malformed command line is one line too (`--help` gives the usage).

use std::ops::RangeInclusive;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use commands::chaos::{run_chaos, ChaosArgs};
use commands::latency::{run_latency, LatencyArgs};
use commands::replay::{run_replay, ReplayArgs};
use commands::{bounded, combined_level, each, each_if_any, policy_name};
use forage_lab::episode::RobotConfig;
use forage_lab::teams::{default_field, Team};
use forage_lab::{
    allocation, anytime, brain_report, cluster, course, episode, fig5, noise, plan, schedule, sweep,
};
use protocol::limits::MAX_OBJECTS;
use robot_agent::consensus::Consensus;
use robot_agent::noise_flags::{NoiseFlags, BUDGET_EPISODES, PROBABILITY, SIGMA_M};
use world_server::scenario::ScenarioSpec;

mod commands;

/// `--trials`, `--small-trials`: layouts or problems per cell of an experiment.
const TRIALS: RangeInclusive<usize> = 1..=10_000;
/// `--jobs`: worker threads.
const JOBS: RangeInclusive<usize> = 1..=1024;
/// `brain-report --seeds`.
const SEEDS: RangeInclusive<u64> = 1..=100;

#[derive(Debug, Parser)]
#[command(version, about = "thinkalike experiments")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Args)]
struct Experiment {
    /// Experiment seed: every layout, cost and brain seed derives from it.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory for CSV, plots and the Markdown report.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: the machine's cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// The field to forage (default: the shipped scenarios/default.toml); its robots are
    /// replaced by each team's.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Learning budget T_b, in episodes per plan.
    #[arg(long, default_value_t = plan::DEFAULT_BUDGET)]
    budget: u32,
}

impl Experiment {
    fn jobs(&self) -> Result<usize, String> {
        match self.jobs {
            Some(n) => bounded("--jobs", n, JOBS),
            None => Ok(forage_lab::parallel::default_jobs()),
        }
    }

    fn field(&self) -> Result<ScenarioSpec, String> {
        match &self.scenario {
            Some(path) => ScenarioSpec::from_file(path)
                .map_err(|e| format!("--scenario {}: {e}", path.display())),
            None => Ok(default_field()),
        }
    }

    fn budget(&self) -> Result<u32, String> {
        bounded("--budget", self.budget, BUDGET_EPISODES)
    }

    /// Every flag but the scenario, then the scenario: what every experiment checks
    /// before it runs anything.
    fn checked(&self) -> Result<CheckedExperiment, String> {
        Ok(CheckedExperiment {
            budget: self.budget()?,
            jobs: self.jobs()?,
            field: self.field()?,
        })
    }
}

/// An experiment's shared flags, checked.
struct CheckedExperiment {
    budget: u32,
    jobs: usize,
    field: ScenarioSpec,
}

/// The flags of the allocation figures (fig6, fig7).
#[derive(Debug, Args)]
struct AllocationTrials {
    /// Trials per problem size (per task count in fig6, per robot count in fig7).
    #[arg(long, default_value_t = 100)]
    trials: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Allocate task costs to robots: Least Workload (LPT), exact, and brute force.
    #[command(allow_negative_numbers = true)]
    Schedule {
        /// JSON lines: {"robots": m, "costs": [seconds, ...]}
        #[arg(long)]
        input: PathBuf,
    },
    /// Group points into entities with the competitive-learning network.
    #[command(allow_negative_numbers = true)]
    Cluster {
        /// JSON: {"pick_radius": r, "arena": [w, h], "points": [[x, y], ...]}
        #[arg(long)]
        input: PathBuf,
        /// Seed of the network's sample order.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Measure the brain: planning speed, gap to the exact reference, LPT gap and times.
    #[command(allow_negative_numbers = true)]
    BrainReport {
        /// Seeds (and a tenfold or twentyfold number of random trials) to measure over.
        #[arg(long, default_value_t = 5)]
        seeds: u64,
    },
    /// Run ES → NP → DP → reschedule once on a scenario's initial state.
    #[command(allow_negative_numbers = true)]
    Plan {
        /// Scenario TOML file.
        #[arg(long)]
        scenario: PathBuf,
        /// Episode seed (layout and learning).
        #[arg(long)]
        seed: u64,
        /// Learning budget T_b, in episodes.
        #[arg(long, default_value_t = plan::DEFAULT_BUDGET)]
        budget: u32,
    },
    /// One in-process episode; prints the same JSON summary as world-server.
    #[command(allow_negative_numbers = true)]
    Episode(EpisodeArgs),
    /// Replay a recording with fresh robot brains (and, with --world, a fresh world) and
    /// compare every command, plan digest and team message; exit 0 only if all are
    /// identical, 1 naming the first tick, robot and field that differ.
    Replay(ReplayArgs),
    /// Write a recording's field view: DIR/view.html (one self-contained page: play,
    /// pause, scrub, speed, tick stepping) and DIR/paths.png, the robots' paths.
    View {
        /// The recording.
        file: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Fig. 5: completion time of HoSr, HeFr, HeRe and greedy on shared random layouts.
    #[command(allow_negative_numbers = true)]
    Fig5 {
        /// Layouts; every team runs every layout.
        #[arg(long, default_value_t = 200)]
        trials: usize,
        /// Fewest objects in a layout.
        #[arg(long, default_value_t = 12)]
        min_objects: usize,
        /// Most objects in a layout.
        #[arg(long, default_value_t = 24)]
        max_objects: usize,
        #[command(flatten)]
        experiment: Experiment,
    },
    /// The brain at scale: plan time and memory over object counts and team sizes, and
    /// whole episodes of the brain against greedy.
    Scale {
        /// Object counts of the plan measurements, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "18,64,256,1024")]
        objects: Vec<usize>,
        /// Team sizes, for the plans and the episodes, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "3,8,16,32")]
        robots: Vec<usize>,
        /// Object counts of the episodes (each with every team size), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "18,64,256")]
        episode_objects: Vec<usize>,
        /// Layouts per (objects, robots) of the episodes, shared by brain and greedy;
        /// 0 runs plans only.
        #[arg(long, default_value_t = 3)]
        layouts: usize,
        /// Timed repeats of each plan; the median is reported.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// `--scenario` is the field grown for each object count (default: the shipped
        /// default field); `--jobs` runs the episodes in parallel.
        #[command(flatten)]
        experiment: Experiment,
    },
    /// Fig. 6: Least Workload against Brute Force and exact, 2 robots, 1–15 tasks.
    #[command(allow_negative_numbers = true)]
    Fig6(AllocationTrials),
    /// Fig. 7: Least Workload against Brute Force and exact, 2–5 robots, 5–15 tasks.
    #[command(allow_negative_numbers = true)]
    Fig7(AllocationTrials),
    /// Plan quality against the learning budget: predicted, measured, and exact gap.
    #[command(allow_negative_numbers = true)]
    Anytime {
        /// Budgets T_b to compare, comma-separated.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "10,25,50,100,200,400,800,1600"
        )]
        budgets: Vec<u32>,
        /// Physics layouts per budget.
        #[arg(long, default_value_t = 10)]
        trials: usize,
        /// Small model instances per budget, for the exact reference.
        #[arg(long, default_value_t = 30)]
        small_trials: usize,
        #[command(flatten)]
        experiment: Experiment,
    },
    /// Sweep reliability: does the plow land a pile on its target, and how fast?
    #[command(allow_negative_numbers = true)]
    Sweep {
        /// Trials per (distance, approach, pile size) cell.
        #[arg(long, default_value_t = 10)]
        trials: usize,
        #[command(flatten)]
        experiment: Experiment,
    },
    /// HeRe under perception noise: completion, plan disagreement, conflicts, relearning.
    #[command(allow_negative_numbers = true)]
    Noise {
        /// Object position noise levels σ (m), comma-separated.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0,0.01,0.02,0.05,0.1,0.2"
        )]
        sigmas: Vec<f64>,
        /// Robot position noise levels σ (m), comma-separated (none by default).
        #[arg(long, value_delimiter = ',')]
        robot_sigmas: Vec<f64>,
        /// Role misread probabilities, comma-separated (none by default).
        #[arg(long, value_delimiter = ',')]
        roles: Vec<f64>,
        /// Missed-detection probabilities, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "0.01,0.02,0.05,0.1,0.2")]
        misses: Vec<f64>,
        /// A level with every kind at once, `SIGMA:MISS:ROBOT_SIGMA:ROLE` (repeatable).
        #[arg(long, value_name = "SIGMA:MISS:ROBOT_SIGMA:ROLE")]
        combined: Vec<String>,
        /// The modes to compare, comma-separated: the brain's consensus modes (none,
        /// filter, leader) and the talk-alike baseline, cbba.
        #[arg(long, value_delimiter = ',', default_value = "none,filter,leader,cbba")]
        consensus: Vec<String>,
        /// Layouts per level.
        #[arg(long, default_value_t = 20)]
        trials: usize,
        /// Also run the first K layouts at a few levels as real processes, and compare.
        #[arg(long, default_value_t = 0)]
        processes: usize,
        #[command(flatten)]
        experiment: Experiment,
    },
    /// What a tick costs across processes: a team's latency profile next to the raw
    /// iceoryx2 floor and the in-process episode, measured in one run.
    #[command(allow_negative_numbers = true)]
    Latency(LatencyArgs),
    /// Fault injection: episodes as real processes under the supervisor, one fault each at
    /// a random tick, counting what was lost, duplicated, detected and recovered.
    #[command(allow_negative_numbers = true)]
    Chaos(ChaosArgs),
    /// Merge a profiled team's parts (DIR/parts, from `--profile DIR`) into DIR/trace.json,
    /// DIR/latency.csv and DIR/latency.md.
    Profile {
        /// The directory the team was profiled into.
        dir: PathBuf,
    },
    /// One side of `latency`'s raw floor (started by `latency` itself).
    #[command(hide = true)]
    LatencyProbe {
        #[arg(long)]
        role: String,
        #[arg(long)]
        namespace: String,
        #[arg(long)]
        rounds: u64,
        #[arg(long)]
        spin_us: u64,
        #[arg(long)]
        profile: PathBuf,
        /// The echo's robot id (its command service).
        #[arg(long, default_value_t = 0)]
        robot: usize,
        /// How many echoes the ping waits for.
        #[arg(long, default_value_t = 1)]
        echoes: usize,
    },
}

#[derive(Debug, Args)]
struct EpisodeArgs {
    /// Scenario TOML file.
    #[arg(long)]
    scenario: PathBuf,
    /// Episode seed (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Replace the scenario's robots by one of the paper's teams (or greedy: HeRe's
    /// robots under the greedy policy).
    #[arg(long)]
    team: Option<String>,
    /// Decision policy, as robot-agent's --policy (default hybrid-q; greedy for --team greedy).
    #[arg(long)]
    policy: Option<String>,
    /// Learning budget T_b in episodes per plan.
    #[arg(long, default_value_t = 400)]
    budget: u32,
    /// The team's brain seed, as robot-agent's --brain-seed.
    #[arg(long, default_value_t = 0)]
    brain_seed: u64,
    #[command(flatten)]
    noise: NoiseFlags,
    /// How the brains agree on a plan under noise, as robot-agent's --consensus.
    #[arg(long, default_value = Consensus::DEFAULT.label())]
    consensus: String,
    /// Record the episode to FILE (as `team.sh --record`), for `forage-lab replay` and
    /// `forage-lab view`.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Write the episode's course over time to FILE (CSV): per interval, the live robots
    /// on each activity on average, the plans made, and the objects free, carried and
    /// deposited.
    #[arg(long, value_name = "FILE")]
    timeline: Option<PathBuf>,
    /// The timeline's interval, s of simulated time [0.01, 86400].
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 5.0,
        requires = "timeline"
    )]
    timeline_every: f64,
}

fn run_episode(args: &EpisodeArgs) -> Result<(), String> {
    // The flags, then the scenario, before the episode.
    let team = args
        .team
        .as_deref()
        .map(|label| Team::parse(label).map_err(|e| format!("--team: {e}")))
        .transpose()?;
    if let Some(p) = &args.policy {
        policy_name(p)?;
    }
    bounded("--budget", args.budget, BUDGET_EPISODES)?;
    let noise = args.noise.model()?;
    let consensus = Consensus::from_label(&args.consensus)?;
    let every = bounded("--timeline-every", args.timeline_every, course::EVERY_S)?;
    let mut spec = ScenarioSpec::from_file(&args.scenario)
        .map_err(|e| format!("--scenario {}: {e}", args.scenario.display()))?;
    let mut policy = "hybrid-q".to_owned();
    if let Some(team) = team {
        spec = team.apply(&spec);
        policy = team.policy().to_owned();
    }
    if let Some(p) = &args.policy {
        policy = p.clone();
    }
    let robots = RobotConfig {
        policy,
        budget: args.budget,
        brain_seed: args.brain_seed,
        noise,
        consensus,
    };
    let seed = args.seed.unwrap_or(spec.seed);
    let scenario = spec.build(seed);
    let options = episode::EpisodeOptions {
        timeline_every_s: args.timeline.is_some().then_some(every),
        ..episode::EpisodeOptions::default()
    };
    // Checked before the episode: a run whose course cannot be written is not worth it.
    let course_file = args.timeline.as_deref().map(ready_to_write).transpose()?;
    let report = run_recorded_if_asked(args.record.as_deref(), scenario, &robots, &options);
    if let Some((path, created)) = &course_file {
        match &report {
            Ok(report) => course::write_csv(&report.timeline, path)?,
            // Leave nothing of a file this run made, and an older one as it was.
            Err(_) if *created => drop(std::fs::remove_file(path)),
            Err(_) => {}
        }
    }
    println!("{}", report?.summary.to_json());
    Ok(())
}

/// `--timeline FILE` can be written: its directory made, the file opened without
/// truncating one that exists. Returns the path, and whether this run made the file.
fn ready_to_write(path: &std::path::Path) -> Result<(PathBuf, bool), String> {
    let flag = |e: &dyn std::fmt::Display| format!("--timeline {}: {e}", path.display());
    make_parent(path).map_err(|e| flag(&e))?;
    let existed = path.exists();
    let open = std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path);
    open.map_err(|e| flag(&e))?;
    Ok((path.to_path_buf(), !existed))
}

/// Creates the directory a file of `path` goes in, if it names one.
fn make_parent(path: &std::path::Path) -> std::io::Result<()> {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => std::fs::create_dir_all(dir),
        None => Ok(()),
    }
}

/// The episode, recorded to `record` if given (`--record FILE`).
fn run_recorded_if_asked(
    record: Option<&std::path::Path>,
    scenario: world_server::scenario::Scenario,
    robots: &RobotConfig,
    options: &episode::EpisodeOptions,
) -> Result<episode::EpisodeReport, String> {
    let Some(path) = record else {
        return episode::run_with(scenario, robots, options);
    };
    let flag = |e: &dyn std::fmt::Display| format!("--record {}: {e}", path.display());
    make_parent(path).map_err(|e| flag(&e))?;
    let command_line = std::env::args().skip(1).collect();
    let header = episode::recording_header(&scenario, robots, options, command_line)?;
    let mut writer = protocol::recording::create_file(path, &header).map_err(|e| flag(&e))?;
    episode::run_recorded(scenario, robots, options, &mut writer).map_err(|e| flag(&e))
}

fn dispatch(command: &Command) -> Result<(), String> {
    match command {
        Command::Schedule { input } => schedule::run(input),
        Command::Cluster { input, seed } => cluster::run(input, *seed),
        Command::BrainReport { seeds } => brain_report::run(bounded("--seeds", *seeds, SEEDS)?),
        Command::Plan {
            scenario,
            seed,
            budget,
        } => plan::run(
            scenario,
            *seed,
            bounded("--budget", *budget, BUDGET_EPISODES)?,
        ),
        Command::Episode(args) => run_episode(args),
        // Its exit code says whether the replay is identical: main runs it.
        Command::Replay(args) => run_replay(args).map(|_| ()),
        Command::View { file, out } => {
            let written = forage_lab::view::run(file, out)?;
            println!(
                "{}",
                serde_json::to_string(&written).map_err(|e| e.to_string())?
            );
            Ok(())
        }
        Command::Fig5 {
            trials,
            min_objects,
            max_objects,
            experiment,
        } => {
            let trials = bounded("--trials", *trials, TRIALS)?;
            let max = bounded("--max-objects", *max_objects, 1..=MAX_OBJECTS)?;
            // min ≤ max: the range of --min-objects ends at --max-objects.
            let min = bounded("--min-objects", *min_objects, 1..=max)?;
            let checked = experiment.checked()?;
            let fig = fig5::Fig5 {
                trials,
                seed: experiment.seed,
                objects: (min, max),
                budget: checked.budget,
                jobs: checked.jobs,
                field: checked.field,
            };
            fig5::run(&fig, &experiment.out)
        }
        Command::Scale {
            objects,
            robots,
            episode_objects,
            layouts,
            repeats,
            experiment,
        } => {
            each("--objects", objects, 1..=MAX_OBJECTS)?;
            each("--robots", robots, 1..=protocol::limits::MAX_ROBOTS)?;
            each("--episode-objects", episode_objects, 1..=MAX_OBJECTS)?;
            let checked = experiment.checked()?;
            let scale = forage_lab::scale::Scale {
                objects: objects.clone(),
                robots: robots.clone(),
                episode_objects: episode_objects.clone(),
                layouts: bounded("--layouts", *layouts, 0..=1000)?,
                repeats: bounded("--repeats", *repeats, 1..=100)?,
                seed: experiment.seed,
                budget: checked.budget,
                jobs: checked.jobs,
                base: checked.field,
            };
            forage_lab::scale::run(&scale, &experiment.out)
        }
        Command::Fig6(t) => {
            allocation::run_fig6(bounded("--trials", t.trials, TRIALS)?, t.seed, &t.out)
        }
        Command::Fig7(t) => {
            allocation::run_fig7(bounded("--trials", t.trials, TRIALS)?, t.seed, &t.out)
        }
        Command::Anytime {
            budgets,
            trials,
            small_trials,
            experiment,
        } => {
            each("--budgets", budgets, BUDGET_EPISODES)?;
            let trials = bounded("--trials", *trials, TRIALS)?;
            let small_trials = bounded("--small-trials", *small_trials, TRIALS)?;
            // --budget is not used here (--budgets is), but a flag given is a flag checked.
            let checked = experiment.checked()?;
            let any = anytime::Anytime {
                budgets: budgets.clone(),
                trials,
                small_trials,
                seed: experiment.seed,
                jobs: checked.jobs,
                field: checked.field,
            };
            anytime::run(&any, &experiment.out)
        }
        Command::Sweep { trials, experiment } => {
            let trials = bounded("--trials", *trials, TRIALS)?;
            let checked = experiment.checked()?;
            let study = sweep::SweepStudy {
                trials,
                seed: experiment.seed,
                jobs: checked.jobs,
                field: checked.field,
            };
            sweep::run(&study, &experiment.out)
        }
        Command::Noise {
            sigmas,
            robot_sigmas,
            roles,
            misses,
            combined,
            consensus,
            trials,
            processes,
            experiment,
        } => {
            each("--sigmas", sigmas, SIGMA_M)?;
            each_if_any("--robot-sigmas", robot_sigmas, SIGMA_M)?;
            each_if_any("--roles", roles, PROBABILITY)?;
            each("--misses", misses, PROBABILITY)?;
            let combined = combined
                .iter()
                .map(|spec| combined_level(spec))
                .collect::<Result<Vec<_>, _>>()?;
            bounded("--combined (number of values)", combined.len(), 0..=32)?;
            let modes = consensus
                .iter()
                .map(|label| noise::Mode::parse(label))
                .collect::<Result<Vec<_>, _>>()?;
            if let Some(twice) = modes
                .iter()
                .find(|m| modes.iter().filter(|o| o == m).count() > 1)
            {
                return Err(format!("--consensus: `{}` is named twice", twice.label()));
            }
            let trials = bounded("--trials", *trials, TRIALS)?;
            // The process runs repeat in-process layouts: at most --trials of them.
            let processes = bounded("--processes", *processes, 0..=trials)?;
            let checked = experiment.checked()?;
            let study = noise::NoiseStudy {
                sigmas: sigmas.clone(),
                robot_sigmas: robot_sigmas.clone(),
                roles: roles.clone(),
                misses: misses.clone(),
                combined,
                modes,
                trials,
                seed: experiment.seed,
                budget: checked.budget,
                jobs: checked.jobs,
                processes,
                field: checked.field,
            };
            noise::run(&study, &experiment.out)
        }
        Command::Latency(args) => run_latency(args),
        Command::Chaos(args) => run_chaos(args),
        Command::Profile { dir } => {
            let report = telemetry::profile::merge(dir)?;
            println!(
                "{}: trace.json, latency.csv and latency.md from {} processes",
                dir.display(),
                report.processes.len()
            );
            Ok(())
        }
        Command::LatencyProbe {
            role,
            namespace,
            rounds,
            spin_us,
            robot,
            echoes,
            ..
        } => forage_lab::latency::probe(&forage_lab::latency::Probe {
            role: role.clone(),
            namespace: namespace.clone(),
            rounds: *rounds,
            spin_us: *spin_us,
            robot: *robot,
            echoes: *echoes,
        }),
    }
}

/// The command line, or the exit code: 0 after `--help` or `--version`, 2 with the usage
/// when no command is given, else 2 after one line naming the problem.
fn parse_command_line() -> Result<Cli, ExitCode> {
    match Cli::try_parse() {
        Ok(cli) => Ok(cli),
        Err(e)
            if !e.use_stderr()
                || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            let _ = e.print();
            Err(ExitCode::from(if e.use_stderr() { 2 } else { 0 }))
        }
        Err(e) => Err(fail(&telemetry::one_line_with_range(&e, flag_range))),
    }
}

fn main() -> ExitCode {
    let cli = match parse_command_line() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    // A probe is profiled, as one process of a team is.
    let profile = match &cli.command {
        Command::LatencyProbe {
            role,
            profile,
            spin_us,
            robot,
            echoes,
            ..
        } => {
            let process = forage_lab::latency::probe_process(role, *spin_us, *robot, *echoes);
            match telemetry::profile::Profile::new(profile, process) {
                Ok(profile) => Some(profile),
                Err(message) => return fail(&message),
            }
        }
        _ => None,
    };
    let profiled = telemetry::init_profiled("warn", profile);
    if let Command::Replay(args) = &cli.command {
        return match run_replay(args) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::from(1),
            Err(message) => fail(&message),
        };
    }
    let result = dispatch(&cli.command);
    if let Some(profiled) = profiled {
        if let Err(message) = profiled.finish(telemetry::profile::RunMeta::default()) {
            return fail(&message);
        }
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => fail(&message),
    }
}

/// The allowed range of a numeric flag, for errors about values clap could not parse
/// (the ranges that depend on other flags, such as `--min-objects`, at their widest).
fn flag_range(flag: &str) -> Option<String> {
    use robot_agent::noise_flags::{BUDGET_EPISODES, PROBABILITY, SIGMA_M};
    use telemetry::range_text;
    match flag {
        "--jobs" => Some(range_text(&JOBS)),
        "--budget" => Some(range_text(&BUDGET_EPISODES)),
        "--seeds" => Some(range_text(&SEEDS)),
        "--trials" | "--small-trials" => Some(range_text(&TRIALS)),
        "--max-objects" | "--min-objects" => Some(range_text(&(1..=MAX_OBJECTS))),
        "--processes" => Some(range_text(&(0..=*TRIALS.end()))),
        "--noise-sigma" | "--sigmas" => Some(range_text(&SIGMA_M)),
        "--miss-probability" | "--role-misread-probability" | "--misses" => {
            Some(range_text(&PROBABILITY))
        }
        "--budgets" => Some(range_text(&BUDGET_EPISODES)),
        "--seed" => Some(range_text(&(0..=u64::MAX))),
        "--robots" => Some(range_text(&(1..=protocol::limits::MAX_ROBOTS))),
        "--episodes" => Some(range_text(&commands::chaos::EPISODES)),
        "--stop-ms" => Some(range_text(&commands::chaos::STOP_MS)),
        "--ticks" => Some(range_text(&commands::latency::LATENCY_TICKS)),
        "--repeats" => Some(range_text(&commands::latency::REPEATS)),
        "--speedup" => Some(range_text(&commands::SPEEDUP)),
        "--timeline-every" => Some(range_text(&course::EVERY_S)),
        _ => None,
    }
}

/// One line on stderr and exit code 2 (not eprintln!: it panics when stderr is closed).
fn fail(message: &str) -> ExitCode {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "forage-lab: {message}");
    ExitCode::from(2)
}
