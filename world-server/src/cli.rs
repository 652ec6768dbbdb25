//! The world-server command line, and the episode setup it resolves to.

use std::path::PathBuf;

use clap::Parser;
use protocol::Namespace;
use world_server::scenario::{Scenario, ScenarioSpec};

/// The default scenario, built in so that the binary runs from anywhere.
const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

#[derive(Debug, Parser)]
#[command(
    version,
    about = "The thinkalike world-server: a rapier2d foraging field over iceoryx2"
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
    /// Run no episode: remove the namespace's iceoryx2 files (shared memory, service and
    /// node files) and exit 0. Only once every process of the namespace has ended (for
    /// launch scripts).
    #[arg(long, conflicts_with_all = [
        "scenario", "seed", "team_size", "realtime", "speedup", "lockstep_timeout_s",
        "startup_timeout_s", "expect_robots", "summary_file",
    ])]
    remove_namespace_files: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    Lockstep,
    Realtime { speedup: f64 },
}

impl Clock {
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
}

impl Cli {
    /// Whether to remove the namespace's iceoryx2 files instead of running an episode.
    pub fn removes_namespace_files(&self) -> bool {
        self.remove_namespace_files
    }

    /// The namespace: --namespace, else $THINKALIKE_NAMESPACE, else the default.
    pub fn namespace(&self) -> Result<Namespace, String> {
        Namespace::resolve(self.namespace.as_deref()).map_err(|e| format!("--namespace: {e}"))
    }

    pub fn setup(&self) -> Result<Setup, String> {
        let namespace = self.namespace()?;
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
        if let Some(t) = self.lockstep_timeout_s {
            spec.timing.lockstep_timeout_s = positive("--lockstep-timeout-s", t)?;
        }
        if let Some(t) = self.startup_timeout_s {
            spec.timing.startup_timeout_s = positive("--startup-timeout-s", t)?;
        }
        let clock = if self.realtime {
            if !(self.speedup.is_finite() && self.speedup > 0.0 && self.speedup <= 1000.0) {
                return Err(format!(
                    "--speedup: {} is not within (0, 1000]",
                    self.speedup
                ));
            }
            Clock::Realtime {
                speedup: self.speedup,
            }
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
        Ok(Setup {
            namespace,
            scenario: spec.build(seed),
            clock,
            summary_file: self.summary_file.clone(),
        })
    }
}

fn positive(flag: &str, value: f32) -> Result<f32, String> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(format!(
            "{flag}: must be a positive number of seconds (got {value})"
        ))
    }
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
