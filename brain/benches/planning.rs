//! The brain's speed (`cargo bench -p brain`): Q-learning updates per second on the
//! default scenario (one learning run of the default budget, DP alone), and one planning
//! pass (NP → DP → reschedule) on the scaled field at 18, 64, 256 and 1024 objects with 3
//! robots.
//!
//! Each plan starts from an empty Q table, as a robot's first plan does, with the
//! default budget of 400 episodes (per region and per pass, at scale: `brain::plan`).

use std::hint::black_box;

use brain::learning_model::ScaledModel;
use brain::pipeline::{model_for, perceive, perceive_and_plan, BrainConfig};
use brain::q_learning::{learn, QTable};
use brain::sensation::{sense, NoiseModel, View};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use world_server::scenario::fields::{default_field, scaled_field};
use world_server::scenario::ScenarioSpec;
use world_server::world::World;

const SEED: u64 = 1;

/// The first view of `spec`'s layout for [`SEED`], without noise.
fn first_view(spec: &ScenarioSpec) -> View {
    let world = World::new(spec.build(SEED));
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    sense(&world.sensation(), &NoiseModel::default(), &mut rng)
}

fn q_updates(c: &mut Criterion) {
    let config = BrainConfig::default();
    let view = first_view(&default_field());
    let model = model_for(&view, &perceive(&view, &config), &config);
    let start = ScaledModel::whole(&model);
    let updates = learn(&start, &config.learning, &mut QTable::default()).updates;
    let mut group = c.benchmark_group("q_learning");
    group.throughput(Throughput::Elements(updates));
    group.bench_function("default_scenario", |b| {
        b.iter(|| learn(black_box(&start), &config.learning, &mut QTable::default()))
    });
    group.finish();
}

fn plan_time(c: &mut Criterion) {
    let config = BrainConfig::default();
    let mut group = c.benchmark_group("plan");
    for objects in [18, 64, 256, 1024] {
        let spec = scaled_field(objects, 3).expect("a scaled field builds");
        let view = first_view(&spec);
        if objects >= 256 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::new("objects", objects), &view, |b, view| {
            b.iter(|| perceive_and_plan(black_box(view), &config, &mut QTable::default()))
        });
    }
    group.finish();
}

criterion_group!(benches, q_updates, plan_time);
criterion_main!(benches);
