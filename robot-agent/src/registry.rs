//! Builds the policies by name: what `--policy` accepts, and what a policy is built with.

use crate::cbba::Cbba;
use crate::consensus::Consensus;
use crate::greedy::Greedy;
use crate::hybrid_q::{HybridQ, PlannerKind};
use crate::policy::Policy;

/// The policies `--policy` accepts; the first is the default.
pub const POLICY_NAMES: [&str; 3] = ["hybrid-q", "greedy", "cbba"];

/// What a policy is built with.
#[derive(Debug, Clone)]
pub struct PolicyOptions {
    /// This robot's id.
    pub robot: usize,
    /// The brain's configuration (hybrid-q; cbba takes its noise, object memory and
    /// seed); its learning seed must be the team's.
    pub brain: brain::pipeline::BrainConfig,
    /// Ticks between the start of a (re)plan and its adoption (hybrid-q).
    pub plan_lag_ticks: u64,
    /// Where plans are computed (hybrid-q): a worker thread by default, as the
    /// robot-agent process does. Every planner adopts the same plan at the same tick.
    pub planner: PlannerKind,
    /// How the team agrees on a plan under perception noise (hybrid-q).
    pub consensus: Consensus,
}

impl PolicyOptions {
    pub fn new(robot: usize) -> Self {
        Self {
            robot,
            brain: brain::pipeline::BrainConfig::default(),
            plan_lag_ticks: 4,
            planner: PlannerKind::default(),
            consensus: Consensus::default(),
        }
    }
}

/// Builds the policy named `name`, or says which names exist.
pub fn by_name(name: &str, options: &PolicyOptions) -> Result<Box<dyn Policy>, String> {
    match name {
        "greedy" => Ok(Box::<Greedy>::default()),
        "cbba" => Ok(Box::new(Cbba::new(&options.brain, options.robot))),
        "hybrid-q" => Ok(Box::new(
            HybridQ::with_planner(
                options.brain.clone(),
                options.robot,
                options.plan_lag_ticks,
                options.planner.build(),
            )
            .with_consensus(options.consensus),
        )),
        other => Err(format!(
            "unknown policy `{other}`; expected one of: {}",
            POLICY_NAMES.join(", ")
        )),
    }
}
