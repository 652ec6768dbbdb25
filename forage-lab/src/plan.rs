//! `forage-lab plan`: one pass of ES → NP → DP → reschedule on a scenario's initial state.

use std::path::Path;

use brain::model::PlanAction;
use brain::pipeline::{perceive_and_plan, BrainConfig, TeamPlan};
use brain::q_learning::{Budget, QTable};
use brain::sensation::{sense, NoiseModel, View};
use rand_chacha::rand_core::SeedableRng;
use serde::Serialize;
use serde_json::{json, Value};
use world_server::scenario::{Scenario, ScenarioSpec};
use world_server::world::World;

pub const DEFAULT_BUDGET: u32 = 400;

#[derive(Serialize)]
struct Output {
    digest: String,
    predicted_completion_s: f64,
    tasks: Vec<Vec<Value>>,
    roles: Vec<&'static str>,
    learning_episodes: u32,
    q_states: usize,
    /// π*, the best learned episode, before rescheduling.
    best_actions: Vec<Value>,
}

fn describe(action: &PlanAction, team: &TeamPlan) -> Value {
    match *action {
        PlanAction::Collect { entity, role } => json!({
            "action": "collect", "entity": entity, "objects": team.object_ids[entity as usize],
            "role": role.label(),
        }),
        PlanAction::Sweep { from, to } => json!({
            "action": "sweep", "from": from, "to": to,
            "objects": team.object_ids[from as usize], "onto": team.object_ids[to as usize],
        }),
        PlanAction::Switch { to } => json!({"action": "switch", "role": to.label()}),
    }
}

/// A scenario's first sensation as a brain seeded with `brain_seed` sees it, without noise.
pub fn first_view(scenario: Scenario, brain_seed: u64) -> View {
    let world = World::new(scenario);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(brain_seed);
    sense(&world.sensation(), &NoiseModel::default(), &mut rng)
}

/// One planning pass on a scenario's initial state, without noise: what every robot of
/// the team computes first. Returns the view it planned on and the plan.
pub fn initial_plan(scenario: Scenario, brain_seed: u64, budget: u32) -> (View, TeamPlan) {
    let view = first_view(scenario, brain_seed);
    let mut config = BrainConfig::default();
    config.learning.budget = Budget::Episodes(budget);
    config.learning.seed = brain_seed;
    let team = perceive_and_plan(&view, &config, &mut QTable::default());
    (view, team)
}

/// The completion time the team's first plan predicts (`initial_plan`): what the brain
/// expects before the episode runs.
pub fn predicted_completion_s(scenario: Scenario, brain_seed: u64, budget: u32) -> f64 {
    initial_plan(scenario, brain_seed, budget)
        .1
        .plan
        .predicted_completion_s
}

pub fn run(path: &Path, seed: u64, budget: u32) -> Result<(), String> {
    if budget == 0 {
        return Err("--budget: must be at least 1 episode".into());
    }
    let spec = ScenarioSpec::from_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (view, team) = initial_plan(spec.build(seed), seed, budget);
    let mut tasks = vec![Vec::new(); view.robots.len()];
    let mut roles: Vec<&'static str> = view.robots.iter().map(|r| r.role.label()).collect();
    for (slot, &robot) in team.robot_ids.iter().enumerate() {
        tasks[robot] = team.plan.tasks[slot]
            .iter()
            .map(|a| describe(a, &team))
            .collect();
        roles[robot] = team.plan.roles[slot].label();
    }
    let output = Output {
        digest: format!("{:016x}", team.plan.digest),
        predicted_completion_s: team.plan.predicted_completion_s,
        tasks,
        roles,
        learning_episodes: team.plan.learning_episodes,
        q_states: team.plan.q_states,
        best_actions: team
            .plan
            .best_actions
            .iter()
            .map(|a| describe(a, &team))
            .collect(),
    };
    println!(
        "{}",
        serde_json::to_string_pretty(&output).expect("plans serialize")
    );
    Ok(())
}
