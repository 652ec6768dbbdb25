//! Times the exact allocator against LPT on random tasks: `cargo run --release -p brain --example exact_timing`.
use rand::{Rng, SeedableRng};
fn main() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
    for n in [10usize, 15, 20, 25] {
        for robots in 2..=5 {
            let costs: Vec<f64> = (0..n).map(|_| rng.gen_range(0.0..100.0)).collect();
            let t = std::time::Instant::now();
            let best = brain::schedule::exact(robots, &costs).unwrap();
            let lpt = brain::schedule::least_workload(robots, &costs).unwrap();
            println!(
                "n={n} m={robots} exact={:.4} lpt={:.4} floor={:.4} {:?}",
                best.makespan,
                lpt.makespan,
                costs.iter().sum::<f64>() / robots as f64,
                t.elapsed()
            );
        }
    }
}
