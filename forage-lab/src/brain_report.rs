//! `forage-lab brain-report`: the brain's measured figures, as a Markdown table.
//!
//! - Q-learning speed and plan time: one full planning pass (NP + DP + reschedule) on the
//!   default scenario's initial state, for seeds 1..=N, at the default budget.
//! - NP against k-means with the same number of clusters, on the default layouts.
//! - Gap to the exact reference: random small instances (HeRe team, 3–6 objects), the
//!   model objective of Q-learning's π* against the exhaustive optimum.
//! - Least Workload against the exact allocator (and brute force within its limit): random
//!   costs uniform in (0, 100) s, 2–5 robots, 5–15 tasks.
//!
//! Timings are wall-clock medians on whatever machine runs it; run a release build.

use std::time::Instant;

use brain::exact::optimum;
use brain::perception::{competitive_entities, kmeans, PerceptionConfig};
use brain::pipeline::{perceive_and_plan, BrainConfig};
use brain::plan::plan;
use brain::q_learning::QTable;
use brain::schedule;
use brain::sensation::{sense, NoiseModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world_server::scenario::ScenarioSpec;
use world_server::world::World;

const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

pub fn run(seeds: u64) -> Result<(), String> {
    if seeds == 0 {
        return Err("--seeds: must be at least 1".into());
    }
    planning_speed(seeds)?;
    perception_comparison(seeds)?;
    exact_gap(seeds);
    allocation_gap(seeds);
    Ok(())
}

fn planning_speed(seeds: u64) -> Result<(), String> {
    let spec = ScenarioSpec::from_toml(DEFAULT_SCENARIO).map_err(|e| e.to_string())?;
    let config = BrainConfig::default();
    let (mut times, mut rates, mut states, mut predicted) = (vec![], vec![], vec![], vec![]);
    for seed in 1..=seeds {
        let world = World::new(spec.build(seed));
        let view = sense(
            &world.sensation(),
            &NoiseModel::default(),
            &mut ChaCha8Rng::seed_from_u64(seed),
        );
        let mut config = config.clone();
        config.learning.seed = seed;
        let start = Instant::now();
        let team = perceive_and_plan(&view, &config, &mut QTable::default());
        let elapsed = start.elapsed().as_secs_f64();
        times.push(elapsed * 1e3);
        states.push(team.plan.q_states as f64);
        predicted.push(team.plan.predicted_completion_s);
        rates.push(team.plan.q_updates as f64 / elapsed);
    }
    let budget = match config.learning.budget {
        brain::q_learning::Budget::Episodes(n) => format!("{n} episodes"),
        brain::q_learning::Budget::WallClock(d) => format!("{d:?}"),
    };
    println!("## Planning on the default scenario (18 objects, HeRe), budget {budget}, seeds 1..={seeds}\n");
    println!("| measure | median |\n|---|---:|");
    println!(
        "| plan time (NP + DP + reschedule) | {:.1} ms |",
        median(times)
    );
    println!("| Q-updates per second | {:.0} |", median(rates));
    println!("| Q-table states | {:.0} |", median(states));
    println!("| predicted completion | {:.1} s |\n", median(predicted));
    Ok(())
}

/// NP against k-means with the same number of clusters, on the default scenario's layouts.
fn perception_comparison(seeds: u64) -> Result<(), String> {
    let spec = ScenarioSpec::from_toml(DEFAULT_SCENARIO).map_err(|e| e.to_string())?;
    let radius = spec.physics.reach as f64 * BrainConfig::default().pick_radius_factor;
    let arena = [spec.arena.width as f64, spec.arena.height as f64];
    let (mut np_us, mut km_us, mut entities, mut km_fit) = (vec![], vec![], vec![], vec![]);
    for seed in 1..=seeds * 4 {
        let points: Vec<[f64; 2]> = spec
            .build(seed)
            .objects
            .iter()
            .map(|p| [p[0] as f64, p[1] as f64])
            .collect();
        let config = PerceptionConfig::new(radius, arena, seed);
        let start = Instant::now();
        let np = competitive_entities(&points, &config);
        np_us.push(start.elapsed().as_secs_f64() * 1e6);
        let start = Instant::now();
        let km = kmeans(&points, np.len(), seed, 50);
        km_us.push(start.elapsed().as_secs_f64() * 1e6);
        entities.push(np.len() as f64);
        let fits = |e: &brain::perception::Entity| {
            e.members
                .iter()
                .all(|&m| geometry::distance(points[m], e.center) <= radius + 1e-12)
        };
        km_fit.push(km.iter().filter(|e| fits(e)).count() as f64 / km.len().max(1) as f64 * 100.0);
    }
    println!("## NP (competitive learning) against k-means with the same k, default layouts (18 objects), {} layouts\n", seeds * 4);
    println!("| measure | NP | k-means |\n|---|---:|---:|");
    println!("| entities (median) | {:.0} | same k |", median(entities));
    println!(
        "| clusters within the pick radius | 100 % (by construction) | {:.0} % (median) |",
        median(km_fit)
    );
    println!(
        "| time (median) | {:.0} µs | {:.0} µs |\n",
        median(np_us),
        median(km_us)
    );
    Ok(())
}

fn exact_gap(seeds: u64) {
    let trials = 10 * seeds;
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let config = BrainConfig::default();
    let (mut gaps, mut optimal, mut exact_ms) = (vec![], 0, vec![]);
    for trial in 0..trials {
        let model = crate::anytime::small_instance(&mut rng);
        let start = Instant::now();
        let best = optimum(&model).expect("small instances are within the limit");
        exact_ms.push(start.elapsed().as_secs_f64() * 1e3);
        let mut learning = config.learning.clone();
        learning.seed = trial;
        let learned = plan(&model, &learning, &mut QTable::default());
        let mut replay = model.clone();
        for action in &learned.best_actions {
            replay.apply(action);
        }
        let gap = replay.objective() / best.objective - 1.0;
        if gap < 1e-9 {
            optimal += 1;
        }
        gaps.push(gap * 100.0);
    }
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let max = gaps.iter().copied().fold(0.0, f64::max);
    println!(
        "## Q-learning against the exact reference ({trials} random HeRe instances, 3–6 objects)\n"
    );
    println!("| measure | value |\n|---|---:|");
    println!("| π* optimal | {optimal} of {trials} |");
    println!("| mean gap (model completion time) | {mean:.2} % |");
    println!("| largest gap | {max:.2} % |");
    println!(
        "| exact search time (median) | {:.1} ms |\n",
        median(exact_ms)
    );
}

fn allocation_gap(seeds: u64) {
    let trials = 20 * seeds as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    println!("## Least Workload (LPT) against the exact allocator ({trials} trials per row, costs uniform in (0, 100) s)\n");
    println!("| robots | tasks | mean LPT gap | largest LPT gap | LPT time | exact time | brute-force time |");
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for robots in 2..=5usize {
        for tasks in [5usize, 10, 15] {
            let (mut gaps, mut lpt_us, mut exact_us, mut brute_us) =
                (vec![], vec![], vec![], vec![]);
            for _ in 0..trials {
                let costs: Vec<f64> = (0..tasks).map(|_| rng.gen_range(0.0..100.0)).collect();
                let timed = |f: &dyn Fn() -> f64| {
                    let start = Instant::now();
                    let makespan = f();
                    (makespan, start.elapsed().as_secs_f64() * 1e6)
                };
                let (lpt, t) =
                    timed(&|| schedule::least_workload(robots, &costs).unwrap().makespan);
                lpt_us.push(t);
                let (exact, t) = timed(&|| schedule::exact(robots, &costs).unwrap().makespan);
                exact_us.push(t);
                if schedule::brute_force_accepts(robots, tasks) {
                    let (brute, t) =
                        timed(&|| schedule::brute_force(robots, &costs).unwrap().makespan);
                    assert!((brute - exact).abs() < 1e-9, "exact must equal brute force");
                    brute_us.push(t);
                }
                gaps.push((lpt / exact - 1.0) * 100.0);
            }
            let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
            let max = gaps.iter().copied().fold(0.0, f64::max);
            let brute = if brute_us.is_empty() {
                "—".to_owned()
            } else {
                format!("{:.1} µs", median(brute_us))
            };
            println!(
                "| {robots} | {tasks} | {mean:.2} % | {max:.2} % | {:.1} µs | {:.1} µs | {brute} |",
                median(lpt_us),
                median(exact_us)
            );
        }
    }
    println!();
}
