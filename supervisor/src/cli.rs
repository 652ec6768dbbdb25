//! The supervisor's command line, checked into a [`Plan`]: who to start, with which
//! arguments, and what to do when one ends.

use std::ops::RangeInclusive;
use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use protocol::bounds::within;
use protocol::limits::MAX_ROBOTS;
use protocol::Namespace;

use crate::policy::{Respawn, RestartPolicy};

#[derive(Debug, Parser)]
#[command(
    version,
    about = "Starts a thinkalike team (a world-server and N robot-agents), watches every \
             process, restarts them per policy and ends them all",
    after_help = "The world's and the robots' own arguments follow --world and --robot, each \
                  list ended by ';':\n  supervisor --robots 3 --namespace t1 --world --seed 4 ';' --robot --policy greedy ';'"
)]
pub struct Cli {
    /// Robot processes: robot-agent --id 0 … N-1.
    #[arg(long)]
    robots: usize,
    /// The team's namespace (every process gets --namespace NS).
    #[arg(long)]
    namespace: String,
    /// Which robot processes are restarted when they end.
    #[arg(long, value_enum, default_value = "on-failure")]
    respawn: Respawn,
    /// Restarts allowed per process over the episode.
    #[arg(long, default_value_t = 3)]
    max_restarts: u32,
    /// The first restart's delay, ms; each further restart of a process doubles it.
    #[arg(long, default_value_t = 100)]
    backoff_ms: u64,
    /// Restart a world-server that fails from its last snapshot (it snapshots every
    /// --snapshot-every ticks into a file of the supervisor's).
    #[arg(long)]
    restart_world: bool,
    /// With --restart-world: ticks between the world's snapshots.
    #[arg(long, default_value_t = 100)]
    snapshot_every: u64,
    /// Write the JSON summary here too (it is always printed on stdout).
    #[arg(long)]
    summary_file: Option<PathBuf>,
    /// Append every start, end and restart of a process here, one JSON object a line
    /// (for fault-injection tools: it names the pids).
    #[arg(long)]
    events: Option<PathBuf>,
    /// Where world-server and robot-agent are (default: beside this executable).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Only check the flags and exit (0 if they are valid), starting nothing.
    #[arg(long)]
    pub check: bool,
    /// The world-server's own arguments, ended by ';'.
    #[arg(long, num_args = 0.., value_terminator = ";", allow_hyphen_values = true)]
    world: Vec<String>,
    /// Every robot-agent's own arguments, ended by ';'.
    #[arg(long, num_args = 0.., value_terminator = ";", allow_hyphen_values = true)]
    robot: Vec<String>,
}

/// `--max-restarts`.
pub const MAX_RESTARTS: RangeInclusive<u32> = 0..=1000;
/// `--backoff-ms`: up to a minute.
pub const BACKOFF_MS: RangeInclusive<u64> = 0..=60_000;
/// `--snapshot-every`, as world-server's.
pub const SNAPSHOT_EVERY: RangeInclusive<u64> = 1..=1_728_000;

/// What the supervisor runs.
#[derive(Debug, Clone)]
pub struct Plan {
    pub robots: usize,
    pub namespace: Namespace,
    pub policy: RestartPolicy,
    pub snapshot_every: u64,
    pub summary_file: Option<PathBuf>,
    pub events: Option<PathBuf>,
    pub world_server: PathBuf,
    pub robot_agent: PathBuf,
    pub world_args: Vec<String>,
    pub robot_args: Vec<String>,
}

/// The allowed range of a numeric flag, for errors clap raises.
pub fn flag_range(flag: &str) -> Option<String> {
    use telemetry::range_text;
    match flag {
        "--robots" => Some(range_text(&(1..=MAX_ROBOTS))),
        "--max-restarts" => Some(range_text(&MAX_RESTARTS)),
        "--backoff-ms" => Some(range_text(&BACKOFF_MS)),
        "--snapshot-every" => Some(range_text(&SNAPSHOT_EVERY)),
        _ => None,
    }
}

impl Cli {
    /// The checked plan, or the flag that is wrong.
    pub fn plan(&self) -> Result<Plan, String> {
        let bounded = |e: protocol::bounds::OutOfRange| e.to_string();
        let robots = within("--robots", self.robots, 1..=MAX_ROBOTS).map_err(bounded)?;
        let max_restarts =
            within("--max-restarts", self.max_restarts, MAX_RESTARTS).map_err(bounded)?;
        let backoff_ms = within("--backoff-ms", self.backoff_ms, BACKOFF_MS).map_err(bounded)?;
        let snapshot_every =
            within("--snapshot-every", self.snapshot_every, SNAPSHOT_EVERY).map_err(bounded)?;
        let namespace = Namespace::new(&self.namespace).map_err(|e| format!("--namespace: {e}"))?;
        let bin_dir = match &self.bin_dir {
            Some(dir) => dir.clone(),
            None => std::env::current_exe()
                .ok()
                .and_then(|exe| exe.parent().map(PathBuf::from))
                .ok_or("cannot find the directory of this executable (give --bin-dir)")?,
        };
        let binary = |name: &str| {
            let path = bin_dir.join(name);
            if path.is_file() {
                Ok(path)
            } else {
                Err(format!(
                    "--bin-dir {}: no {name} there (run `cargo build --release`)",
                    bin_dir.display()
                ))
            }
        };
        for (flag, args) in [("--world", &self.world), ("--robot", &self.robot)] {
            if let Some(own) = args
                .iter()
                .find(|a| matches!(a.as_str(), "--namespace" | "--id"))
            {
                return Err(format!("{flag}: {own} is the supervisor's to give"));
            }
        }
        Ok(Plan {
            robots,
            policy: RestartPolicy {
                respawn: self.respawn,
                max_restarts,
                backoff: Duration::from_millis(backoff_ms),
                restart_world: self.restart_world,
            },
            snapshot_every,
            namespace,
            summary_file: self.summary_file.clone(),
            events: self.events.clone(),
            world_server: binary("world-server")?,
            robot_agent: binary("robot-agent")?,
            world_args: self.world.clone(),
            robot_args: self.robot.clone(),
        })
    }
}
