//! Q-learning updates per second, outside criterion: `cargo run --release -p brain
//! --example q_updates [RUNS]` runs DP (the default budget, an empty table each time) on
//! the default scenario's first view RUNS times (default 30) and prints the rate and the
//! last run's outcome, which must not change when the learner only gets faster. Under
//! `valgrind --tool=callgrind --branch-sim=yes` it counts instructions and branch
//! mispredictions per update, which this shared machine's clock cannot resolve.

use brain::learning_model::ScaledModel;
use brain::pipeline::{model_for, perceive, BrainConfig};
use brain::q_learning::{learn, QTable};
use brain::sensation::{sense, NoiseModel};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use world_server::scenario::fields::default_field;
use world_server::world::World;

fn main() {
    let runs: u32 = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 30,
        Some(Ok(runs)) if runs > 0 => runs,
        Some(_) => {
            eprintln!("RUNS must be a whole number from 1 up");
            std::process::exit(2);
        }
    };
    let world = World::new(default_field().build(1));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let view = sense(&world.sensation(), &NoiseModel::default(), &mut rng);
    let config = BrainConfig::default();
    let model = model_for(&view, &perceive(&view, &config), &config);
    let start = ScaledModel::whole(&model);
    let began = std::time::Instant::now();
    let mut updates = 0;
    let mut last = None;
    for _ in 0..runs {
        let learned = learn(&start, &config.learning, &mut QTable::default());
        updates += learned.updates;
        last = Some(learned);
    }
    let seconds = began.elapsed().as_secs_f64();
    let last = last.expect("at least one run");
    println!(
        "{updates} updates in {seconds:.3} s: {:.0} k updates/s; last run: return {}, {} states, π* of {} actions",
        updates as f64 / seconds / 1e3,
        last.best_return,
        last.q_states,
        last.best_actions.len()
    );
}
