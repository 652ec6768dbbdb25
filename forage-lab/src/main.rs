//! forage-lab: the experiments command-line tool.
//!
//! Today it exposes the brain's allocators and perception on plain files:
//! - `forage-lab schedule --input FILE.jsonl`: LPT, exact and (for small n) brute-force
//!   allocations, one JSON line out per line in;
//! - `forage-lab cluster --input FILE.json`: the competitive-learning entities of a point set;
//! - `forage-lab plan --scenario FILE --seed S [--budget EPISODES]`: one planning pass of
//!   the brain on a scenario's initial state.
//!
//! Bad input gets an error naming the line and field, and exit code 2.

mod brain_report;
mod cluster;
mod plan;
mod schedule;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(version, about = "thinkalike experiments")]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Schedule { input } => schedule::run(input),
        Command::Cluster { input, seed } => cluster::run(input, *seed),
        Command::BrainReport { seeds } => brain_report::run(*seeds),
        Command::Plan {
            scenario,
            seed,
            budget,
        } => plan::run(scenario, *seed, *budget),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("forage-lab: {message}");
            ExitCode::from(2)
        }
    }
}

/// Reads a whole input file, naming it in the error.
fn read_input(path: &std::path::Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}
