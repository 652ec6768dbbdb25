//! Times the exact allocator against LPT on random tasks, costs uniform in (0, 100) s:
//! `cargo run --release -p brain --example exact_timing [SEEDS]`.
//!
//! For each task count and robot count it prints the median and the largest solve time
//! over the seeds, and LPT's mean gap to the optimum.
use rand::{Rng, SeedableRng};
use std::time::Instant;

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("SEEDS must be a whole number"))
        .unwrap_or(20);
    println!("| tasks | robots | median | max | LPT mean gap |");
    println!("|---:|---:|---:|---:|---:|");
    for n in [10usize, 15, 20, 25, 30, 35, 40] {
        for robots in 2..=5 {
            let mut micros = Vec::new();
            let mut gap = 0.0;
            for seed in 0..seeds {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed * 1000 + n as u64);
                let costs: Vec<f64> = (0..n).map(|_| rng.gen_range(0.0..100.0)).collect();
                let started = Instant::now();
                let best = brain::schedule::exact(robots, &costs).unwrap();
                micros.push(started.elapsed().as_secs_f64() * 1e6);
                let lpt = brain::schedule::least_workload(robots, &costs).unwrap();
                gap += lpt.makespan / best.makespan - 1.0;
            }
            micros.sort_by(f64::total_cmp);
            println!(
                "| {n} | {robots} | {:.0} µs | {:.0} µs | {:.3} % |",
                micros[micros.len() / 2],
                micros[micros.len() - 1],
                100.0 * gap / seeds as f64
            );
        }
    }
}
