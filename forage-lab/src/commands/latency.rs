//! `forage-lab latency`'s flags, checked into a [`forage_lab::latency::LatencyStudy`].

use std::ops::RangeInclusive;
use std::path::PathBuf;

use clap::Args;
use forage_lab::teams::default_field;
use robot_agent::noise_flags::BUDGET_EPISODES;
use world_server::scenario::ScenarioSpec;

use super::{bounded, policy_name, SPEEDUP};

#[derive(Debug, Args)]
pub struct LatencyArgs {
    /// Robot processes in the team (the default mix for N robots on the field).
    #[arg(long, default_value_t = 3)]
    robots: usize,
    /// At most this many ticks per team episode, and this many raw exchanges (the
    /// episode may complete earlier).
    #[arg(long, default_value_t = 2000)]
    ticks: u64,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// The robots' policy, as robot-agent's --policy (greedy measures the transport alone).
    #[arg(long, default_value = "hybrid-q")]
    policy: String,
    /// Learning budget T_b, in episodes per plan (hybrid-q).
    #[arg(long, default_value_t = 400)]
    budget: u32,
    /// Run the team in realtime at this speedup instead of lockstep (deadlines).
    #[arg(long)]
    speedup: Option<f64>,
    /// Repeats; figures are their medians.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Episode seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The field (default: the shipped scenarios/default.toml); its robots are replaced by
    /// the default mix for --robots.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// How long the team's processes look for a message before they sleep on its event,
    /// µs, as world-server's and robot-agent's --spin-us; the raw pair waits the same way.
    /// 0: woken by events alone.
    #[arg(long, default_value_t = protocol::ipc::DEFAULT_SPIN_US)]
    spin_us: u64,
}

/// `latency --ticks`: from a handful to a million.
pub const LATENCY_TICKS: RangeInclusive<u64> = 20..=1_000_000;
/// `latency --repeats`.
pub const REPEATS: RangeInclusive<usize> = 1..=100;

pub fn run_latency(args: &LatencyArgs) -> Result<(), String> {
    let robots = bounded("--robots", args.robots, 1..=protocol::limits::MAX_ROBOTS)?;
    let ticks = bounded("--ticks", args.ticks, LATENCY_TICKS)?;
    let repeats = bounded("--repeats", args.repeats, REPEATS)?;
    policy_name(&args.policy)?;
    let budget = bounded("--budget", args.budget, BUDGET_EPISODES)?;
    let spin_us = bounded("--spin-us", args.spin_us, protocol::ipc::SPIN_US)?;
    let speedup = args
        .speedup
        .map(|s| bounded("--speedup", s, SPEEDUP))
        .transpose()?;
    let mut field = match &args.scenario {
        Some(path) => ScenarioSpec::from_file(path)
            .map_err(|e| format!("--scenario {}: {e}", path.display()))?,
        None => default_field(),
    };
    field = field
        .with_default_team(robots)
        .map_err(|e| format!("--robots {robots}: {e}"))?;
    // The episode's time limit is --ticks ticks: within the scenario's limits, which for
    // this field's tick narrows --ticks' range.
    let tick_s = field.physics.tick_s as f64;
    let limits = world_server::scenario::TIME_LIMIT_S;
    let fewest = ((*limits.start() as f64 / tick_s).ceil() as u64).max(*LATENCY_TICKS.start());
    let most = ((*limits.end() as f64 / tick_s).floor() as u64).min(*LATENCY_TICKS.end());
    let ticks = bounded("--ticks", ticks, fewest..=most)?;
    field.timing.time_limit_s = (ticks as f64 * tick_s) as f32;
    field.check().map_err(|e| format!("--ticks {ticks}: {e}"))?;
    let study = forage_lab::latency::LatencyStudy {
        field,
        seed: args.seed,
        ticks,
        policy: args.policy.clone(),
        budget,
        speedup,
        repeats,
        spin_us,
    };
    let outcome = forage_lab::latency::run(&study, &args.out)?;
    println!(
        "{}",
        serde_json::to_string(&outcome).map_err(|e| e.to_string())?
    );
    Ok(())
}
