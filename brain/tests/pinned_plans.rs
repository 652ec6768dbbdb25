//! The plans this brain makes, pinned. A change meant only to speed the brain up must
//! leave them as they are, bit for bit (docs/PERFORMANCE.md, "The brain at scale"); a
//! change meant to change plans updates these values and says which documented figures
//! it changes.

use brain::model::PlanAction;
use brain::pipeline::{perceive_and_plan, BrainConfig, TeamPlan};
use brain::q_learning::{Budget, QTable};
use brain::sensation::{sense, NoiseModel};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use world_server::scenario::fields::{default_field, scaled_field};
use world_server::scenario::ScenarioSpec;
use world_server::world::World;

/// The first plan of `spec`'s layout for `seed`, as `forage-lab plan` makes it.
fn first_plan(spec: &ScenarioSpec, seed: u64) -> TeamPlan {
    let world = World::new(spec.build(seed));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let view = sense(&world.sensation(), &NoiseModel::default(), &mut rng);
    let mut config = BrainConfig::default();
    config.learning.budget = Budget::Episodes(400);
    config.learning.seed = seed;
    perceive_and_plan(&view, &config, &mut QTable::default())
}

#[test]
fn the_default_fields_first_plans_are_pinned() {
    // `forage-lab plan --scenario scenarios/default.toml --seed S` prints these digests.
    let pinned = [
        (1, 0xc64d_cf36_e544_e045),
        (2, 0x354e_e0a6_366d_05cd),
        (3, 0x12be_3729_695d_5307),
    ];
    for (seed, digest) in pinned {
        let plan = first_plan(&default_field(), seed).plan;
        assert_eq!(plan.digest, digest, "seed {seed}: {:016x}", plan.digest);
    }
}

#[test]
fn a_plan_by_regions_is_pinned() {
    // 256 objects on the scaled field, 3 robots, as `forage-lab scale --seed 5` plans it.
    let spec = scaled_field(256, 3).expect("a scaled field builds");
    let plan = first_plan(&spec, 5).plan;
    // Learned twice, with sweeps (69 836 states, 107 574 updates) and without (55 663,
    // 99 368); the plan with sweeps is weighed better (it is predicted at 2726.34 s, the
    // plan without at 2971.99 s) and kept.
    assert_eq!((plan.q_states, plan.q_updates), (125_499, 206_942));
    assert_eq!(format!("{:.2}", plan.predicted_completion_s), "2726.34");
    let mut actions = plan.tasks.iter().flatten();
    assert!(actions.any(|a| matches!(a, PlanAction::Sweep { .. })));
}

#[test]
fn plans_on_scaled_fields_are_pinned() {
    // The first plan of seed 1 on the scaled field, as `forage-lab scale --seed 1` plans
    // it, up to and past the paper's sizes of the field (regions) and of the team (more
    // than 3 robots: the lists are dealt by `plan::deal`, and their ends evened out by
    // `plan::ends`). (digest, (states, updates)).
    let pinned = [
        (24, 3, 0x24c6_030c_ec06_74d0, (8_599, 10_334)),
        (64, 3, 0x8dba_7199_9479_93dd, (28_818, 50_490)),
        (128, 8, 0xb230_c0d5_56c7_065c, (68_953, 112_719)),
        (256, 32, 0xd038_6cef_c7bd_de0b, (188_702, 218_482)),
    ];
    for (objects, robots, digest, learned) in pinned {
        let spec = scaled_field(objects, robots).expect("a scaled field builds");
        let plan = first_plan(&spec, 1).plan;
        let size = format!("{objects} objects, {robots} robots");
        assert_eq!(plan.digest, digest, "{size}: {:016x}", plan.digest);
        assert_eq!((plan.q_states, plan.q_updates), learned, "{size}");
    }
}
