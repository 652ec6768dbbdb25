//! `forage-lab chaos`'s flags, checked into a [`forage_lab::chaos::Chaos`] campaign.

use std::ops::RangeInclusive;
use std::path::PathBuf;

use clap::Args;
use forage_lab::teams::default_field;
use world_server::scenario::ScenarioSpec;

use super::{bounded, policy_name, SPEEDUP};

#[derive(Debug, Args)]
pub struct ChaosArgs {
    /// Episodes, each on a layout and fault tick of its own.
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// kill-robot, stop-robot, kill-world, drop, delay, duplicate or mixed.
    #[arg(long)]
    fault: String,
    /// Link-fault rate (drop, delay, duplicate).
    #[arg(long, default_value_t = 0.2)]
    rate: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
    /// Robots in the team (the default mix on the field).
    #[arg(long, default_value_t = 3)]
    robots: usize,
    /// The robots' policy.
    #[arg(long, default_value = "hybrid-q")]
    policy: String,
    /// Realtime at this speedup instead of lockstep.
    #[arg(long)]
    speedup: Option<f64>,
    /// The supervisor's --respawn: never or on-failure.
    #[arg(long, default_value = "on-failure")]
    respawn: String,
    /// How long stop-robot stops a robot, ms: shorter than --lockstep-timeout-s, nobody
    /// dies; longer, it is declared dead, and it is resumed (SIGCONT) as soon as it is, or
    /// after this long if sooner, and rejoins.
    #[arg(long, default_value_t = 1500)]
    stop_ms: u64,
    /// The world's lockstep timeout, s.
    #[arg(long, default_value_t = 1.0)]
    lockstep_timeout_s: f32,
    /// The earliest and latest tick a fault lands at, `A-B`.
    #[arg(long, default_value = "20-600")]
    ticks: String,
    /// The field (default: the shipped scenarios/default.toml), with the default team.
    #[arg(long)]
    scenario: Option<PathBuf>,
}

/// `chaos --episodes`.
pub const EPISODES: RangeInclusive<usize> = 1..=10_000;
/// `chaos --stop-ms`: up to a minute.
pub const STOP_MS: RangeInclusive<u64> = 1..=60_000;

pub fn run_chaos(args: &ChaosArgs) -> Result<(), String> {
    let episodes = bounded("--episodes", args.episodes, EPISODES)?;
    if !forage_lab::chaos::FAULTS.contains(&args.fault.as_str()) {
        return Err(format!(
            "--fault: unknown fault `{}`; expected one of: {}",
            args.fault,
            forage_lab::chaos::FAULTS.join(", ")
        ));
    }
    let rate = bounded("--rate", args.rate, 0.0..=1.0)?;
    let robots = bounded("--robots", args.robots, 1..=protocol::limits::MAX_ROBOTS)?;
    policy_name(&args.policy)?;
    let speedup = args
        .speedup
        .map(|s| bounded("--speedup", s, SPEEDUP))
        .transpose()?;
    if !["never", "on-failure"].contains(&args.respawn.as_str()) {
        return Err(format!(
            "--respawn: `{}` is not never or on-failure",
            args.respawn
        ));
    }
    let stop_ms = bounded("--stop-ms", args.stop_ms, STOP_MS)?;
    let lockstep_timeout_s = bounded(
        "--lockstep-timeout-s",
        args.lockstep_timeout_s,
        world_server::scenario::LOCKSTEP_TIMEOUT_S,
    )?;
    let ticks = parse_tick_range(&args.ticks)?;
    let field = match &args.scenario {
        Some(path) => ScenarioSpec::from_file(path)
            .map_err(|e| format!("--scenario {}: {e}", path.display()))?,
        None => default_field(),
    }
    .with_default_team(robots)
    .map_err(|e| format!("--robots {robots}: {e}"))?;
    let chaos = forage_lab::chaos::Chaos {
        episodes,
        fault: args.fault.clone(),
        rate,
        seed: args.seed,
        field,
        policy: args.policy.clone(),
        speedup,
        respawn: args.respawn.clone(),
        stop_ms,
        lockstep_timeout_s,
        ticks,
    };
    let outcome = forage_lab::chaos::run(&chaos, &args.out)?;
    println!(
        "{}",
        serde_json::to_string(&outcome).map_err(|e| e.to_string())?
    );
    Ok(())
}

/// `--ticks A-B`: 1 ≤ A ≤ B ≤ 10⁶.
fn parse_tick_range(text: &str) -> Result<(u64, u64), String> {
    let bad = || format!("--ticks: `{text}` is not A-B with 1 <= A <= B <= 1000000");
    let (a, b) = text.split_once('-').ok_or_else(bad)?;
    let (a, b): (u64, u64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if a < 1 || a > b || b > 1_000_000 {
        return Err(bad());
    }
    Ok((a, b))
}
