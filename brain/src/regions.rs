//! Planning at scale: a field of many entities planned region by region.
//!
//! The paper's DP learns over the hybrid state of every entity at once (section III): a
//! state's key grows with the entities, an episode takes about a step per entity and each
//! step chooses among actions for every entity, so one plan costs about E³ and its Q
//! table grows as E² per episode. Beyond the paper's sizes, above [`WHOLE_ENTITIES`]
//! entities, the field is split into regions of at most [`region_entities`], by recursive
//! median bisection across the wider side (a k-d tree's cuts). Each region is learned as
//! the paper learns a field, by the whole team as the regions before left it (its roles
//! and where each robot stands, its clock reset so that the region's rewards are the
//! region's own), in one Q table emptied from region to region.
//! π* is the regions' π* one after another, in the tree's order, and Progressive
//! Reschedule shares it out as for any plan. A plan then costs the number of regions
//! times one region's: linear in the entities for a budget per region, with one region's
//! table as the peak memory. The split depends only on the entity centres and the
//! number of robots planned for, both read off the common view, so every brain computes
//! the same regions from the same view and think-alike holds. Sweeps do not cross a
//! region's border. `plan::plan` learns the regions twice, with sweeps and without, and
//! keeps the better plan.

use crate::learning_model::ScaledModel;
use crate::model::{PlanAction, TeamModel};
use crate::q_learning::{self, Learned, LearningConfig, QTable};

/// The most entities planned whole: the paper's sizes (up to 24 objects, so at most 24
/// entities) are planned exactly as the paper plans them. (Beyond, a team larger than the
/// field's entities gets them all in one region: learned whole too, but as a region is,
/// with a table of its own.)
pub const WHOLE_ENTITIES: usize = 24;

/// The most entities of one region, once a field is split, for teams of up to as many
/// robots. Smaller regions than the paper's fields learn better within the same budget:
/// against regions of up to 24, the plans of 256 objects (3 robots, seeds 1–5) are
/// predicted 3–9 % faster and those of 1024 5 % faster; regions of up to 8 did better at
/// 256 and worse at 1024 (docs/BRAIN.md). A larger team gets larger regions
/// ([`region_entities`]).
pub const REGION_ENTITIES: usize = 16;

/// The most entities of one region for a team of `robots`: [`REGION_ENTITIES`], or one
/// entity a robot if the team is larger. A region is learned by the whole team, so a region
/// with fewer entities than robots leaves most of the team nothing to do in it but walk
/// to the next one: with 32 robots, regions of up to 32 predict plans about a fifth
/// faster at 256 and 1024 objects than regions of up to 16, and regions of up to 48 less
/// so (docs/PERFORMANCE.md, "Whole episodes against greedy").
pub fn region_entities(robots: usize) -> usize {
    REGION_ENTITIES.max(robots)
}

/// Whether a field of `entities` is beyond the paper's sizes: the brain plans it by
/// region. At the paper's sizes everything stays as the paper has it.
pub fn beyond_the_paper(entities: usize) -> bool {
    entities > WHOLE_ENTITIES
}

/// The paper's team: three robots (section V).
pub const PAPER_TEAM: usize = 3;

/// Whether a team of `robots` on a field of `entities` is beyond the paper's sizes in
/// either: Progressive Reschedule then deals its lists as at scale (`plan::reschedule`),
/// even once the field has shrunk to the paper's sizes (while more than three robots are
/// alive: `robots` counts those planned for), and a robot's relearning triggers relax
/// what only costs at scale (`robot_agent::hybrid_q::triggers`). DP's learning still
/// asks [`beyond_the_paper`] of the field alone. The last two dozen piles of a 32-robot
/// field are no field of the paper's: dealt as the paper deals them, list k to the k-th
/// robot of the role, they go to the lowest ids, wherever those robots stand and however
/// long they are still busy; relearned by the paper's triggers, a switch the plan makes
/// mid-list is a surprise and the team relearns the moment the robot obeys.
pub fn team_beyond_the_paper(entities: usize, robots: usize) -> bool {
    beyond_the_paper(entities) || robots > PAPER_TEAM
}

/// The regions of entities centred at `centres`, for a team of `robots`: lists of entity
/// indices, each in increasing order, in the bisection tree's order (lower half first).
/// Up to [`WHOLE_ENTITIES`], one region of them all; beyond, regions of at most
/// [`region_entities`].
pub fn regions_of(centres: &[[f64; 2]], robots: usize) -> Vec<Vec<usize>> {
    if !beyond_the_paper(centres.len()) {
        return vec![(0..centres.len()).collect()];
    }
    geometry::cells::median_cells(centres, region_entities(robots))
}

/// The regions of `model`'s entities ([`regions_of`] their positions, for its team).
pub fn split(model: &TeamModel) -> Vec<Vec<usize>> {
    let centres: Vec<[f64; 2]> = model.entities.iter().map(|e| e.position).collect();
    regions_of(&centres, model.robots.len())
}

/// The model of `region` as the team stands in `team`: its entities only, renumbered in
/// the region's order, and the robots where they are, in their roles, with nothing to do.
fn region_model(team: &TeamModel, region: &[usize]) -> TeamModel {
    let mut model = TeamModel {
        robots: team.robots.clone(),
        entities: region.iter().map(|&e| team.entities[e].clone()).collect(),
        params: team.params.clone(),
        goal: team.goal,
    };
    for robot in &mut model.robots {
        robot.busy_until = 0.0;
        robot.distance = 0.0;
    }
    for entity in &mut model.entities {
        entity.ready_at = 0.0;
    }
    model
}

/// A region's action in the whole model's entity numbering.
fn to_whole(action: PlanAction, region: &[usize]) -> PlanAction {
    match action {
        PlanAction::Collect { entity, role } => PlanAction::collect(region[entity as usize], role),
        PlanAction::Sweep { from, to } => {
            PlanAction::sweep(region[from as usize], region[to as usize])
        }
        switch @ PlanAction::Switch { .. } => switch,
    }
}

/// DP region by region: π* of the whole model, made of the regions' π*. `q_states`
/// counts the states of every region's table; `best_return` is −(the whole model's
/// objective after π*), unscaled, where `q_learning::learn` returns a scaled return.
///
/// A region is learned with the team's clocks reset, but its π* is taken in the whole
/// model with the clocks as they are, where an action goes to the robot of its role free
/// first: which robot takes an action can differ from the region's model. Progressive
/// Reschedule decides who does what in the end anyway.
pub fn learn_by_region(model: &TeamModel, config: &LearningConfig) -> Learned<PlanAction> {
    let regions = split(model);
    let mut team = model.clone();
    let mut table = QTable::default();
    let mut whole = Learned {
        best_actions: Vec::new(),
        best_return: 0.0,
        episodes: 0,
        updates: 0,
        q_states: 0,
    };
    for (index, region) in regions.iter().enumerate() {
        let region_config = LearningConfig {
            budget: config.budget.shared_by(regions.len()),
            seed: config.seed.wrapping_add(index as u64),
            ..config.clone()
        };
        table.clear();
        let start = ScaledModel::whole(&region_model(&team, region));
        let learned = q_learning::learn(&start, &region_config, &mut table);
        let before = team.objective();
        for action in learned.best_actions {
            let action = to_whole(action, region);
            if team.apply(&action).is_some() {
                whole.best_actions.push(action);
            }
        }
        complete_naively(&mut team, region, &mut whole.best_actions);
        whole.best_return -= team.objective() - before;
        whole.episodes += learned.episodes;
        whole.updates += learned.updates;
        whole.q_states += table.states();
    }
    whole
}

/// Collects whatever `region` still holds in `team` (a region whose every episode was
/// cut off has no π*), the naive way (`learning_model::complete_naively`): a region's
/// model as the team stands, completed, and its actions taken in `team`.
fn complete_naively(team: &mut TeamModel, region: &[usize], actions: &mut Vec<PlanAction>) {
    let mut model = region_model(team, region);
    let geometry = crate::plan_geometry::PlanGeometry::of(&model);
    for action in crate::learning_model::complete_naively(&mut model, &geometry) {
        let action = to_whole(action, region);
        if team.apply(&action).is_some() {
            actions.push(action);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::model;
    use crate::q_learning::Budget;
    use protocol::{Capability, Role};

    /// `n` single-object entities on a grid of 1 m, 10 to a row.
    fn grid(n: usize) -> Vec<([f64; 2], u32)> {
        (0..n)
            .map(|i| ([(i % 10) as f64 + 0.5, (i / 10) as f64 + 0.5], 1))
            .collect()
    }

    const TEAM: [(Capability, Role); 3] = [
        (Capability::P2, Role::P2),
        (Capability::P2, Role::P2),
        (Capability::SweepOrPick1, Role::S),
    ];

    /// `m` after `actions`, each of which must be possible.
    fn replayed(m: &TeamModel, actions: &[PlanAction]) -> TeamModel {
        let mut after = m.clone();
        for action in actions {
            after.apply(action).expect("every action of π* is possible");
        }
        after
    }

    #[test]
    fn fields_up_to_the_papers_sizes_are_one_region() {
        assert_eq!(split(&model(&TEAM, &grid(24))).len(), 1);
        assert_eq!(split(&model(&TEAM, &grid(25))).len(), 2);
    }

    #[test]
    fn a_team_larger_than_a_region_gets_regions_of_up_to_one_entity_a_robot() {
        let sizes = |robots: usize| {
            let team = vec![(Capability::P2, Role::P2); robots];
            let regions = split(&model(&team, &grid(100)));
            let largest = regions.iter().map(Vec::len).max().unwrap();
            (regions.len(), largest)
        };
        // 100 entities halve to 50, 25 and 12.5: regions of up to 16 need three cuts.
        assert_eq!(sizes(3), (8, 13));
        assert_eq!(sizes(REGION_ENTITIES), (8, 13));
        assert_eq!(sizes(25), (4, 25), "up to one entity a robot: two cuts");
        assert_eq!(sizes(32), (4, 25));
        assert_eq!(sizes(50), (2, 50));
    }

    #[test]
    fn every_region_s_state_key_is_held_inline() {
        let largest = region_entities(protocol::limits::MAX_ROBOTS);
        assert!(largest.max(WHOLE_ENTITIES) <= crate::hybrid_state::INLINE_ENTITIES);
    }

    #[test]
    fn a_regional_plan_collects_everything_and_is_deterministic() {
        let m = model(&TEAM, &grid(70));
        let config = LearningConfig {
            budget: Budget::Episodes(50),
            seed: 5,
            ..LearningConfig::default()
        };
        let learned = learn_by_region(&m, &config);
        assert_eq!(learned, learn_by_region(&m, &config));
        let after = replayed(&m, &learned.best_actions);
        assert!(after.is_complete());
        assert_eq!(learned.episodes, 50 * split(&m).len() as u32);
        assert!((learned.best_return + after.objective()).abs() < 1e-6);
    }

    #[test]
    fn a_region_without_a_learned_plan_is_collected_naively_even_by_sweepers() {
        let sweepers = [(Capability::SweepOrPick1, Role::S); 2];
        let m = model(&sweepers, &grid(40));
        let config = LearningConfig {
            budget: Budget::Episodes(2),
            max_steps: 1,
            ..LearningConfig::default()
        };
        let learned = learn_by_region(&m, &config);
        let after = replayed(&m, &learned.best_actions);
        assert!(after.is_complete(), "the sweepers switch to picking");
    }

    #[test]
    fn a_region_without_a_learned_plan_is_collected_naively() {
        let m = model(&TEAM, &grid(40));
        let config = LearningConfig {
            budget: Budget::Episodes(5),
            max_steps: 1, // every episode is cut off: no region learns a π*
            ..LearningConfig::default()
        };
        let learned = learn_by_region(&m, &config);
        let after = replayed(&m, &learned.best_actions);
        assert!(after.is_complete());
    }
}
