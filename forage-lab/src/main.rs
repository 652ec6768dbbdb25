//! forage-lab: the experiments command-line tool.
//!
//! - `schedule`, `cluster`, `plan`, `brain-report`: the brain's allocators, perception
//!   and planner on plain files;
//! - `episode`: one in-process episode, printing world-server's JSON summary;
//! - `fig5`, `fig6`, `fig7`, `anytime`, `noise`, `sweep`: the experiments, each writing CSV,
//!   PNG and SVG plots and a Markdown report into `--out`.
//!
//! Bad input gets an error naming the flag, line or field, and exit code 2.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use forage_lab::episode::RobotConfig;
use forage_lab::teams::{default_field, Team};
use forage_lab::{
    allocation, anytime, brain_report, cluster, episode, fig5, noise, plan, schedule, sweep,
};
use robot_agent::noise_flags::NoiseFlags;
use world_server::scenario::ScenarioSpec;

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
            Some(0) => Err("--jobs: must be at least 1".into()),
            Some(n) => Ok(n),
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
        if self.budget == 0 {
            return Err("--budget: must be at least 1 episode".into());
        }
        Ok(self.budget)
    }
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
    Schedule {
        /// JSON lines: {"robots": m, "costs": [seconds, ...]}
        #[arg(long)]
        input: PathBuf,
    },
    /// Group points into entities with the competitive-learning network.
    Cluster {
        /// JSON: {"pick_radius": r, "arena": [w, h], "points": [[x, y], ...]}
        #[arg(long)]
        input: PathBuf,
        /// Seed of the network's sample order.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Measure the brain: planning speed, gap to the exact reference, LPT gap and times.
    BrainReport {
        /// Seeds (and a tenfold or twentyfold number of random trials) to measure over.
        #[arg(long, default_value_t = 5)]
        seeds: u64,
    },
    /// Run ES → NP → DP → reschedule once on a scenario's initial state.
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
    Episode(EpisodeArgs),
    /// Fig. 5: completion time of HoSr, HeFr, HeRe and greedy on shared random layouts.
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
    /// Fig. 6: Least Workload against Brute Force and exact, 2 robots, 1–15 tasks.
    Fig6(AllocationTrials),
    /// Fig. 7: Least Workload against Brute Force and exact, 2–5 robots, 5–15 tasks.
    Fig7(AllocationTrials),
    /// Plan quality against the learning budget: predicted, measured, and exact gap.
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
    Sweep {
        /// Trials per (distance, approach, pile size) cell.
        #[arg(long, default_value_t = 10)]
        trials: usize,
        #[command(flatten)]
        experiment: Experiment,
    },
    /// HeRe under perception noise: completion, plan disagreement, conflicts, relearning.
    Noise {
        /// Position noise levels σ (m), comma-separated.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0,0.01,0.02,0.05,0.1,0.2"
        )]
        sigmas: Vec<f64>,
        /// Missed-detection probabilities, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "0.01,0.02,0.05,0.1,0.2")]
        misses: Vec<f64>,
        /// Layouts per level.
        #[arg(long, default_value_t = 20)]
        trials: usize,
        /// Also run the first K layouts at a few levels as real processes, and compare.
        #[arg(long, default_value_t = 0)]
        processes: usize,
        #[command(flatten)]
        experiment: Experiment,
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
}

fn run_episode(args: &EpisodeArgs) -> Result<(), String> {
    let mut spec = ScenarioSpec::from_file(&args.scenario)
        .map_err(|e| format!("--scenario {}: {e}", args.scenario.display()))?;
    let mut policy = "hybrid-q".to_owned();
    if let Some(label) = &args.team {
        let team = Team::parse(label).map_err(|e| format!("--team: {e}"))?;
        spec = team.apply(&spec);
        policy = team.policy().to_owned();
    }
    if let Some(p) = &args.policy {
        policy = p.clone();
    }
    if args.budget == 0 {
        return Err("--budget: must be at least 1 episode".into());
    }
    let noise = args.noise.model()?;
    let robots = RobotConfig {
        policy,
        budget: args.budget,
        brain_seed: args.brain_seed,
        noise,
    };
    let seed = args.seed.unwrap_or(spec.seed);
    let report = episode::run(spec.build(seed), &robots)?;
    println!("{}", report.summary.to_json());
    Ok(())
}

fn check_levels(flag: &str, values: &[f64], max: f64) -> Result<(), String> {
    match values
        .iter()
        .find(|v| !(v.is_finite() && **v >= 0.0 && **v <= max))
    {
        Some(v) => Err(format!("{flag}: {v} is not within [0, {max}]")),
        None => Ok(()),
    }
}

fn dispatch(command: &Command) -> Result<(), String> {
    match command {
        Command::Schedule { input } => schedule::run(input),
        Command::Cluster { input, seed } => cluster::run(input, *seed),
        Command::BrainReport { seeds } => brain_report::run(*seeds),
        Command::Plan {
            scenario,
            seed,
            budget,
        } => plan::run(scenario, *seed, *budget),
        Command::Episode(args) => run_episode(args),
        Command::Fig5 {
            trials,
            min_objects,
            max_objects,
            experiment,
        } => {
            if min_objects > max_objects || *min_objects == 0 {
                return Err(format!("--min-objects {min_objects} and --max-objects {max_objects}: need 1 ≤ min ≤ max"));
            }
            if *max_objects > protocol::limits::MAX_OBJECTS {
                return Err(format!(
                    "--max-objects: at most {}",
                    protocol::limits::MAX_OBJECTS
                ));
            }
            let fig = fig5::Fig5 {
                trials: *trials,
                seed: experiment.seed,
                objects: (*min_objects, *max_objects),
                budget: experiment.budget()?,
                jobs: experiment.jobs()?,
                field: experiment.field()?,
            };
            fig5::run(&fig, &experiment.out)
        }
        Command::Fig6(t) => allocation::run_fig6(t.trials, t.seed, &t.out),
        Command::Fig7(t) => allocation::run_fig7(t.trials, t.seed, &t.out),
        Command::Anytime {
            budgets,
            trials,
            small_trials,
            experiment,
        } => {
            if budgets.is_empty() || budgets.contains(&0) {
                return Err("--budgets: give one or more budgets of at least 1 episode".into());
            }
            let any = anytime::Anytime {
                budgets: budgets.clone(),
                trials: *trials,
                small_trials: *small_trials,
                seed: experiment.seed,
                jobs: experiment.jobs()?,
                field: experiment.field()?,
            };
            anytime::run(&any, &experiment.out)
        }
        Command::Sweep { trials, experiment } => {
            let study = sweep::SweepStudy {
                trials: *trials,
                seed: experiment.seed,
                jobs: experiment.jobs()?,
                field: experiment.field()?,
            };
            sweep::run(&study, &experiment.out)
        }
        Command::Noise {
            sigmas,
            misses,
            trials,
            processes,
            experiment,
        } => {
            check_levels("--sigmas", sigmas, 10.0)?;
            check_levels("--misses", misses, 1.0)?;
            let study = noise::NoiseStudy {
                sigmas: sigmas.clone(),
                misses: misses.clone(),
                trials: *trials,
                seed: experiment.seed,
                budget: experiment.budget()?,
                jobs: experiment.jobs()?,
                processes: *processes,
                field: experiment.field()?,
            };
            noise::run(&study, &experiment.out)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    telemetry::init("warn");
    match dispatch(&cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("forage-lab: {message}");
            ExitCode::from(2)
        }
    }
}
