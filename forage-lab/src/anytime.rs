//! `forage-lab anytime`: plan quality against the learning budget T_b.
//!
//! For each budget: the completion time the brain predicts for its first plan, and the
//! one the team then measures in physics (HeRe, in-process episodes, every robot with
//! that budget for every plan and replan). On small instances (3–6 objects), the gap of
//! Q-learning's π* to the exact reference (`brain::exact`), in the planning model.

use std::path::Path;

use brain::exact::optimum;
use brain::model::{ModelEntity, ModelParams, ModelRobot, TeamModel};
use brain::plan::plan;
use brain::q_learning::{Budget, LearningConfig, QTable};
use protocol::team::TeamGoal;
use protocol::{Capability, Role};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world_server::scenario::ScenarioSpec;

use crate::episode::{self, RobotConfig};
use crate::fig5::{layouts, Layout};
use crate::output::{self, markdown_table, Csv};
use crate::plot::{self, LinePlot};
use crate::stats::mean;
use crate::teams::Team;

#[derive(Debug, Clone)]
pub struct Anytime {
    pub budgets: Vec<u32>,
    pub trials: usize,
    pub small_trials: usize,
    pub seed: u64,
    pub jobs: usize,
    pub field: ScenarioSpec,
}

/// A random small HeRe instance of the planning model (3–6 objects, up to 2 per entity).
pub fn small_instance(rng: &mut ChaCha8Rng) -> TeamModel {
    let objects = rng.gen_range(3..=6u32);
    let mut entities = Vec::new();
    let mut left = objects;
    while left > 0 {
        let count = rng.gen_range(1..=left.min(2));
        left -= count;
        entities.push(ModelEntity {
            position: [rng.gen_range(0.5..9.5), rng.gen_range(0.5..9.5)],
            count,
            ready_at: 0.0,
        });
    }
    let robot = |id, capability, role| ModelRobot::idle(id, capability, role, [5.0, 5.0]);
    TeamModel {
        robots: vec![
            robot(0, Capability::P2, Role::P2),
            robot(1, Capability::P2, Role::P2),
            robot(2, Capability::SweepOrPick1, Role::S),
        ],
        entities,
        params: ModelParams::default_field(),
        goal: TeamGoal::Time,
    }
}

/// π*'s model objective over the exact optimum, minus one, for one small instance.
fn small_gap(model: &TeamModel, budget: u32, seed: u64) -> Result<(f64, f64), String> {
    let best = optimum(model).ok_or("a small instance exceeds the exact reference's limit")?;
    let learning = LearningConfig {
        budget: Budget::Episodes(budget),
        seed,
        ..LearningConfig::default()
    };
    let learned = plan(model, &learning, &mut QTable::default());
    let mut replay = model.clone();
    for action in &learned.best_actions {
        replay.apply(action);
    }
    Ok((replay.objective(), best.objective))
}

struct Physical {
    budget: u32,
    layout: Layout,
    predicted_s: f64,
    measured_s: f64,
    completed: bool,
}

pub fn run(any: &Anytime, out: &Path) -> Result<(), String> {
    let out = output::prepare(out)?;
    let jobs: Vec<(u32, Layout)> = any
        .budgets
        .iter()
        .flat_map(|&b| {
            layouts(any.seed, any.trials, (18, 18))
                .into_iter()
                .map(move |l| (b, l))
        })
        .collect();
    crate::fig5::check_scenarios(&any.field, jobs.iter().map(|(_, l)| (Team::HeRe, l)))?;
    let physical = crate::parallel::run_all(&jobs, any.jobs, "anytime", |&(budget, layout)| {
        let spec = crate::fig5::scenario_for(&any.field, Team::HeRe, &layout);
        let predicted_s =
            crate::plan::predicted_completion_s(spec.build(layout.seed), layout.seed, budget);
        let robots = RobotConfig {
            budget,
            brain_seed: layout.seed,
            ..RobotConfig::default()
        };
        let report = episode::run(spec.build(layout.seed), &robots)?;
        Ok::<_, String>(Physical {
            budget,
            layout,
            predicted_s,
            measured_s: report.summary.sim_time_s,
            completed: report.summary.completed,
        })
    })?;
    let mut rng = ChaCha8Rng::seed_from_u64(any.seed ^ 0x5a11);
    let small: Vec<TeamModel> = (0..any.small_trials)
        .map(|_| small_instance(&mut rng))
        .collect();
    let mut gaps = Vec::new(); // (budget, trial, learned, optimum)
    for &budget in &any.budgets {
        for (trial, model) in small.iter().enumerate() {
            let (learned, best) = small_gap(model, budget, trial as u64)?;
            gaps.push((budget, trial, learned, best));
        }
    }
    let mut csv = Csv::new(&[
        "kind",
        "budget",
        "trial",
        "predicted_s",
        "measured_s",
        "completed",
        "optimum_s",
    ]);
    for p in &physical {
        csv.row(&[
            "physical".into(),
            p.budget.to_string(),
            p.layout.index.to_string(),
            format!("{:.2}", p.predicted_s),
            format!("{:.2}", p.measured_s),
            p.completed.to_string(),
            String::new(),
        ]);
    }
    for &(budget, trial, learned, best) in &gaps {
        csv.row(&[
            "small".into(),
            budget.to_string(),
            trial.to_string(),
            format!("{learned:.3}"),
            String::new(),
            String::new(),
            format!("{best:.3}"),
        ]);
    }
    csv.save(&out.join("anytime.csv"))?;
    let per_budget = |f: &dyn Fn(&Physical) -> f64, b: u32| {
        mean(
            &physical
                .iter()
                .filter(|p| p.budget == b)
                .map(f)
                .collect::<Vec<_>>(),
        )
    };
    let gap_of = |b: u32| -> Vec<f64> {
        gaps.iter()
            .filter(|g| g.0 == b)
            .map(|g| (g.2 / g.3 - 1.0) * 100.0)
            .collect()
    };
    let rows: Vec<Vec<String>> = any
        .budgets
        .iter()
        .map(|&b| {
            let g = gap_of(b);
            let optimal = g.iter().filter(|x| **x < 1e-7).count();
            let done = physical
                .iter()
                .filter(|p| p.budget == b && p.completed)
                .count();
            vec![
                b.to_string(),
                format!("{:.1}", per_budget(&|p| p.predicted_s, b)),
                format!("{:.1}", per_budget(&|p| p.measured_s, b)),
                format!("{done} / {}", any.trials),
                format!("{:.2} %", mean(&g)),
                format!("{optimal} / {}", g.len()),
            ]
        })
        .collect();
    plot::save(
        &out.join("anytime"),
        &LinePlot {
            title: format!(
                "HeRe, {} layouts of 18 objects: completion time against T_b",
                any.trials
            ),
            x_label: "learning budget T_b (episodes per plan)".into(),
            y_label: "mean completion time (s)".into(),
            log_y: false,
            log_x: true,
            series: vec![
                (
                    "predicted (first plan)".into(),
                    any.budgets
                        .iter()
                        .map(|&b| (b as f64, per_budget(&|p| p.predicted_s, b)))
                        .collect(),
                ),
                (
                    "measured (physics)".into(),
                    any.budgets
                        .iter()
                        .map(|&b| (b as f64, per_budget(&|p| p.measured_s, b)))
                        .collect(),
                ),
            ],
        },
    )?;
    plot::save(
        &out.join("anytime_gap"),
        &LinePlot {
            title: format!(
                "Gap of π* to the exact reference, {} small instances",
                any.small_trials
            ),
            x_label: "learning budget T_b (episodes)".into(),
            y_label: "mean gap (%)".into(),
            log_y: false,
            log_x: true,
            series: vec![(
                "Q-learning π*".into(),
                any.budgets
                    .iter()
                    .map(|&b| (b as f64, mean(&gap_of(b))))
                    .collect(),
            )],
        },
    )?;
    let text = format!(
        "# Plan quality against the learning budget T_b\n\n`{}`\n\nPhysical: HeRe on the default field, {} layouts of 18 objects, every plan and replan with budget T_b; predicted is the first plan's own estimate. Small: {} random HeRe model instances with 3–6 objects, π*'s model completion time against the exhaustive optimum.\n\n{}\n![anytime](anytime.png)\n![anytime_gap](anytime_gap.png)\n",
        output::command_line(),
        any.trials,
        any.small_trials,
        markdown_table(&["T_b", "predicted (s)", "measured (s)", "completed", "small: mean gap", "small: optimal"], &rows)
    );
    output::write(&out.join("anytime.md"), &text)?;
    eprintln!("anytime: wrote {}", out.display());
    Ok(())
}
