//! ES → NP → DP in one call: from a robot's view to the team plan.
//!
//! Every robot runs this same function; with the same view and seed, every robot gets the
//! same plan (its digest shows it), which is the think-alike assumption.

use crate::model::{Goal, PlanAction, SweepModel, TeamModel};
use crate::perception::{competitive_entities, Entity, PerceptionConfig};
use crate::plan::{plan, Plan};
use crate::q_learning::{LearningConfig, QTable};
use crate::sensation::{NoiseModel, View};

#[derive(Debug, Clone, PartialEq)]
pub struct BrainConfig {
    pub learning: LearningConfig,
    pub goal: Goal,
    /// NP's cluster size: objects within this distance of a centre are taken together.
    /// By default 0.8 × the pick reach, so that a robot stopped at the centre reaches all.
    pub pick_radius_factor: f64,
    /// Pushing with the plow runs at this fraction of the top speed (model only). The
    /// sweep controller pushes at full speed; with 1.0 the model's sweep times are
    /// within 10 % of the physical ones (`forage-lab sweep`).
    pub sweep_speed_factor: f64,
    /// The model's sweeps push an entity at most this far, m.
    pub max_push_m: f64,
    pub noise: NoiseModel,
    /// Relearn when an object moved more than this, m, without being carried.
    pub relearn_tolerance: f64,
    /// A free object missed this many ticks in a row is taken as gone (object memory).
    pub miss_memory_ticks: u64,
    /// Relearning warm-starts from the previous Q table while it holds at most this many
    /// states; a larger table is dropped and learning starts afresh. Without the bound,
    /// a noisy run that relearns thousands of times grows the table by gigabytes.
    pub max_warm_states: usize,
}

/// The default longest push, m: `forage-lab sweep` lands every isolated push up to 8 m,
/// but in a field longer pushes sweep up other objects and shed parts of the pile.
pub const MAX_PUSH_M: f64 = 2.5;

impl Default for BrainConfig {
    fn default() -> Self {
        Self {
            learning: LearningConfig::default(),
            goal: Goal::Time,
            pick_radius_factor: 0.8,
            sweep_speed_factor: 1.0,
            max_push_m: MAX_PUSH_M,
            noise: NoiseModel::default(),
            relearn_tolerance: 0.05,
            miss_memory_ticks: 20,
            max_warm_states: 50_000,
        }
    }
}

/// A plan, with the entities it refers to (entity index → object ids).
#[derive(Debug, Clone, PartialEq)]
pub struct TeamPlan {
    pub entities: Vec<Entity>,
    /// `object_ids[e]`: the arena's ids of entity e's members.
    pub object_ids: Vec<Vec<usize>>,
    /// Arena robot id of each model robot (dead robots are not planned for).
    pub robot_ids: Vec<usize>,
    pub plan: Plan,
}

impl TeamPlan {
    /// The tasks of arena robot `robot`, or none if it is not in the plan.
    pub fn tasks_of(&self, robot: usize) -> &[PlanAction] {
        self.robot_ids
            .iter()
            .position(|&r| r == robot)
            .map_or(&[], |i| self.plan.tasks[i].as_slice())
    }
}

/// NP then DP for `view`, warm-starting from `table`.
pub fn perceive_and_plan(
    view: &View,
    config: &BrainConfig,
    table: &mut QTable<crate::hybrid_state::StateKey, PlanAction>,
) -> TeamPlan {
    let points: Vec<[f64; 2]> = view.objects.iter().map(|o| o.position).collect();
    let perception = PerceptionConfig::new(
        view.info.reach as f64 * config.pick_radius_factor,
        [view.info.arena[0] as f64, view.info.arena[1] as f64],
        config.learning.seed,
    );
    let entities = competitive_entities(&points, &perception);
    let object_ids = entities
        .iter()
        .map(|e| e.members.iter().map(|&m| view.objects[m].id).collect())
        .collect();
    let sweep = SweepModel {
        speed_factor: config.sweep_speed_factor,
        max_push: config.max_push_m,
    };
    let model = TeamModel::from_view(view, &entities, config.goal, sweep);
    let robot_ids = model.robots.iter().map(|r| r.id).collect();
    let plan = plan(&model, &config.learning, table);
    TeamPlan {
        entities,
        object_ids,
        robot_ids,
        plan,
    }
}
