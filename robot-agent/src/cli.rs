//! The robot-agent's command line: its flags, and the policy options they describe. In
//! the library, so that a replay (`forage-lab replay`) rebuilds a recorded robot from
//! the flags its recording names, exactly as the process built it.

use std::time::Duration;

use brain::q_learning::Budget;
use clap::Parser;
use protocol::bounds::within;
use protocol::faults::LinkFaults;

use crate::consensus::Consensus;
use crate::noise_flags::{NoiseFlags, BUDGET_EPISODES, BUDGET_MS};
use crate::registry::PolicyOptions;

#[derive(Debug, Parser)]
#[command(
    version,
    about = "A thinkalike robot: one robot-agent process per robot",
    allow_negative_numbers = true
)]
pub struct Cli {
    /// This robot's id: its index in the scenario's robot list.
    #[arg(long)]
    pub id: usize,
    /// Namespace prefixing every service (default: $THINKALIKE_NAMESPACE, else "thinkalike").
    #[arg(long)]
    pub namespace: Option<String>,
    /// Decision policy: "hybrid-q" (the brain), "greedy" (the baseline) or "cbba" (the
    /// talk-alike baseline: an auction over the team channel).
    #[arg(long, default_value = "hybrid-q")]
    pub policy: String,
    /// The team objective to plan for: "time" (completion time) or "energy" (distance).
    #[arg(long, default_value = "time")]
    pub goal: String,
    /// Learning budget T_b in episodes per plan (deterministic).
    #[arg(long, default_value_t = 400, conflicts_with = "budget_ms")]
    pub budget: u32,
    /// Learning budget T_b in wall-clock milliseconds per plan instead (not reproducible).
    #[arg(long)]
    pub budget_ms: Option<u64>,
    /// The brain's seed (NP and DP); think-alike teams must share it.
    #[arg(long, default_value_t = 0)]
    pub brain_seed: u64,
    #[command(flatten)]
    pub noise: NoiseFlags,
    /// How the brains agree on a plan under perception noise: "none" (each plans on its
    /// own view, the paper's), "filter" (its own view, filtered over time) or "leader"
    /// (the lowest-id live robot's view, sent when it relearns).
    #[arg(long, default_value = Consensus::DEFAULT.label())]
    pub consensus: String,
    /// After answering, look for the next sensation for up to this many µs (yielding the
    /// core between looks) before sleeping until the world's event wakes the robot.
    #[arg(long, default_value_t = protocol::ipc::DEFAULT_SPIN_US)]
    pub spin_us: u64,
    /// Give up when no sensation arrives for this long, s.
    #[arg(long, default_value_t = 30.0)]
    pub world_timeout_s: f64,
    /// Profile the run: write this process's spans and latencies to DIR/parts/ (see
    /// `forage-lab profile DIR`, which merges a team's parts).
    #[arg(long, value_name = "DIR")]
    pub profile: Option<std::path::PathBuf>,
    /// With --profile: profile turns of this many ticks, every other one from tick 0, as
    /// the world does with the same flag.
    #[arg(long, value_name = "TICKS", requires = "profile")]
    pub profile_by_turns: Option<u64>,
    /// Lossy links: the sensation half (`drop=0.2,delay=0.1,…,seed=7`, as world-server's
    /// --link-faults, which takes the commands' half): a lost or late sensation leaves the
    /// robot acting on its last view.
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    pub link_faults: Option<String>,
    /// Only check the flags, and exit (0 if they are valid) without joining a team.
    #[arg(long)]
    pub check: bool,
}

impl Cli {
    /// The policy options these flags describe, or the flag that is wrong.
    pub fn policy_options(&self) -> Result<PolicyOptions, String> {
        let mut options = PolicyOptions::new(self.id);
        let brain = &mut options.brain;
        brain.goal = match self.goal.as_str() {
            "time" => protocol::team::TeamGoal::Time,
            "energy" => protocol::team::TeamGoal::Energy,
            other => return Err(format!("--goal: `{other}` is not \"time\" or \"energy\"")),
        };
        let bounded = |e: protocol::bounds::OutOfRange| e.to_string();
        within("--budget", self.budget, BUDGET_EPISODES).map_err(bounded)?;
        brain.learning.budget = match self.budget_ms {
            Some(ms) => Budget::WallClock(Duration::from_millis(
                within("--budget-ms", ms, BUDGET_MS).map_err(bounded)?,
            )),
            None => Budget::Episodes(self.budget),
        };
        brain.learning.seed = self.brain_seed;
        brain.noise = self.noise.model()?;
        options.consensus = Consensus::from_label(&self.consensus)?;
        Ok(options)
    }
}

impl Cli {
    /// `--link-faults`, parsed; `None` when it injects nothing.
    pub fn link_faults(&self) -> Result<Option<LinkFaults>, String> {
        let faults = self
            .link_faults
            .as_deref()
            .map(LinkFaults::parse)
            .transpose()?;
        Ok(faults.filter(|f| !f.is_none()))
    }
}
