//! `forage-lab noise`: how much perception noise the think-alike assumption tolerates.
//!
//! HeRe on the default field (18 objects), in-process, each robot with its own noise RNG:
//! Gaussian position noise σ (with no misses), then missed detections p (with σ = 0).
//! Per episode it measures:
//! - completion time (simulated) and whether the team completed;
//! - plan disagreement: the fraction of plan events at which the robots' latest plan
//!   digests differ (`episode::plan_disagreement`);
//! - conflicts: times two robots started heading for the same object; orphanings: times
//!   a free object became claimed by nobody's plan (it waits for a relearning);
//! - relearnings per robot.
//!
//! With `--processes K`, the first K layouts at σ = 0, the largest σ and the largest p
//! also run as real processes (world-server and robot-agents in lockstep), and the report
//! compares the two runs.

use std::path::Path;

use brain::sensation::NoiseModel;
use world_server::scenario::ScenarioSpec;

use crate::episode::{self, plan_disagreement, RobotConfig};
use crate::fig5::{layouts, scenario_for, Layout};
use crate::output::{self, markdown_table, Csv};
use crate::plot::{self, LinePlot};
use crate::stats::mean;
use crate::teams::Team;

#[derive(Debug, Clone)]
pub struct NoiseStudy {
    pub sigmas: Vec<f64>,
    pub misses: Vec<f64>,
    pub trials: usize,
    pub seed: u64,
    pub budget: u32,
    pub jobs: usize,
    pub processes: usize,
    pub field: ScenarioSpec,
}

/// One noise setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// "sigma" or "miss".
    pub kind: &'static str,
    pub value: f64,
}

impl Level {
    pub fn noise(&self) -> NoiseModel {
        match self.kind {
            "sigma" => NoiseModel {
                position_sigma: self.value,
                ..NoiseModel::default()
            },
            _ => NoiseModel {
                miss_probability: self.value,
                ..NoiseModel::default()
            },
        }
    }
}

#[derive(Debug, Clone)]
pub struct Outcome {
    pub level: Level,
    pub layout: Layout,
    pub completion_s: f64,
    pub completed: bool,
    pub disagreement: f64,
    pub plan_events: usize,
    pub conflicts: u64,
    pub orphanings: u64,
    pub relearns: f64,
    pub ticks: u64,
    pub deposited: usize,
    pub state_digest: String,
    /// Robots the world declared dead (only a process run can time out).
    pub deaths: usize,
}

fn robots(level: Level, layout: &Layout, budget: u32) -> RobotConfig {
    RobotConfig {
        budget,
        brain_seed: layout.seed,
        noise: level.noise(),
        ..RobotConfig::default()
    }
}

fn field_layouts(study: &NoiseStudy) -> Vec<Layout> {
    let count = study.field.objects.count.unwrap_or(18);
    layouts(study.seed, study.trials, (count, count))
}

pub fn levels(study: &NoiseStudy) -> Vec<Level> {
    let sigma = study.sigmas.iter().map(|&value| Level {
        kind: "sigma",
        value,
    });
    let miss = study.misses.iter().map(|&value| Level {
        kind: "miss",
        value,
    });
    sigma.chain(miss).collect()
}

fn outcome(
    level: Level,
    layout: Layout,
    summary: &world_server::summary::Summary,
    conduct: Option<&episode::Conduct>,
) -> Outcome {
    let (events, disagreeing) = plan_disagreement(&summary.plans);
    Outcome {
        level,
        layout,
        completion_s: summary.sim_time_s,
        completed: summary.completed,
        disagreement: if events == 0 {
            0.0
        } else {
            disagreeing as f64 / events as f64
        },
        plan_events: events,
        conflicts: conduct.map_or(0, |c| c.conflicts),
        orphanings: conduct.map_or(0, |c| c.orphanings),
        relearns: conduct.map_or(0.0, episode::Conduct::mean_relearns),
        ticks: summary.ticks,
        deposited: summary.objects_deposited,
        state_digest: summary.state_digest.clone(),
        deaths: summary.deaths.len(),
    }
}

pub fn run_outcomes(study: &NoiseStudy) -> Result<Vec<Outcome>, String> {
    let jobs: Vec<(Level, Layout)> = levels(study)
        .into_iter()
        .flat_map(|level| field_layouts(study).into_iter().map(move |l| (level, l)))
        .collect();
    crate::fig5::check_scenarios(&study.field, jobs.iter().map(|(_, l)| (Team::HeRe, l)))?;
    crate::parallel::run_all(&jobs, study.jobs, "noise", |&(level, layout)| {
        let spec = scenario_for(&study.field, Team::HeRe, &layout);
        let report = episode::run(
            spec.build(layout.seed),
            &robots(level, &layout, study.budget),
        )?;
        Ok(outcome(
            level,
            layout,
            &report.summary,
            Some(&report.conduct),
        ))
    })
}

/// The in-process and the process run of one point, side by side.
pub struct Comparison {
    pub in_process: Outcome,
    pub processes: Outcome,
}

impl Comparison {
    pub fn agree(&self) -> bool {
        let (a, b) = (&self.in_process, &self.processes);
        a.ticks == b.ticks
            && a.deposited == b.deposited
            && a.state_digest == b.state_digest
            && a.plan_events == b.plan_events
    }
}

fn compare_with_processes(
    study: &NoiseStudy,
    outcomes: &[Outcome],
) -> Result<Vec<Comparison>, String> {
    let all = levels(study);
    let largest = |kind: &str| {
        all.iter()
            .filter(|l| l.kind == kind)
            .max_by(|a, b| a.value.total_cmp(&b.value))
            .copied()
    };
    let mut points: Vec<Level> = vec![Level {
        kind: "sigma",
        value: 0.0,
    }];
    points.extend(largest("sigma").filter(|l| l.value > 0.0));
    points.extend(largest("miss"));
    let mut comparisons = Vec::new();
    for level in points {
        for layout in field_layouts(study).into_iter().take(study.processes) {
            let spec = scenario_for(&study.field, Team::HeRe, &layout);
            let tag = format!("noise{}", comparisons.len());
            let summary = crate::processes::run(
                &spec,
                layout.seed,
                &robots(level, &layout, study.budget),
                &tag,
            )?;
            let in_process = match outcomes
                .iter()
                .find(|o| o.level == level && o.layout.index == layout.index)
            {
                Some(o) => o.clone(),
                None => {
                    let report = episode::run(
                        spec.build(layout.seed),
                        &robots(level, &layout, study.budget),
                    )?;
                    outcome(level, layout, &report.summary, Some(&report.conduct))
                }
            };
            comparisons.push(Comparison {
                processes: outcome(level, layout, &summary, None),
                in_process,
            });
        }
    }
    Ok(comparisons)
}

struct LevelStats {
    level: Level,
    completion: f64,
    completed: usize,
    disagreement: f64,
    conflicts: f64,
    orphanings: f64,
    relearns: f64,
}

fn level_stats(level: Level, outcomes: &[Outcome]) -> LevelStats {
    let of: Vec<&Outcome> = outcomes.iter().filter(|o| o.level == level).collect();
    let m = |f: &dyn Fn(&Outcome) -> f64| mean(&of.iter().map(|o| f(o)).collect::<Vec<_>>());
    LevelStats {
        level,
        completion: m(&|o| o.completion_s),
        completed: of.iter().filter(|o| o.completed).count(),
        disagreement: m(&|o| o.disagreement * 100.0),
        conflicts: m(&|o| o.conflicts as f64),
        orphanings: m(&|o| o.orphanings as f64),
        relearns: m(&|o| o.relearns),
    }
}

pub fn run(study: &NoiseStudy, out: &Path) -> Result<(), String> {
    let out = output::prepare(out)?;
    if study.processes > 0 {
        // Before the long in-process part, so that a stale build fails at once.
        crate::processes::check_binaries()?;
    }
    let started = std::time::Instant::now();
    let outcomes = run_outcomes(study)?;
    let comparisons = if study.processes > 0 {
        compare_with_processes(study, &outcomes)?
    } else {
        Vec::new()
    };
    let wall = started.elapsed().as_secs_f64();
    let mut csv = Csv::new(&[
        "kind",
        "level",
        "layout",
        "completion_s",
        "completed",
        "disagreement",
        "plan_events",
        "conflicts",
        "orphanings",
        "relearns",
    ]);
    for o in &outcomes {
        csv.row(&[
            o.level.kind.into(),
            o.level.value.to_string(),
            o.layout.index.to_string(),
            format!("{:.2}", o.completion_s),
            o.completed.to_string(),
            format!("{:.4}", o.disagreement),
            o.plan_events.to_string(),
            o.conflicts.to_string(),
            o.orphanings.to_string(),
            format!("{:.2}", o.relearns),
        ]);
    }
    csv.save(&out.join("noise.csv"))?;
    let stats: Vec<LevelStats> = levels(study)
        .into_iter()
        .map(|l| level_stats(l, &outcomes))
        .collect();
    for (kind, axis) in [
        ("sigma", "position noise σ (m)"),
        ("miss", "missed-detection probability"),
    ] {
        let of: Vec<&LevelStats> = stats.iter().filter(|s| s.level.kind == kind).collect();
        if of.is_empty() {
            continue;
        }
        let line = |f: &dyn Fn(&LevelStats) -> f64| {
            of.iter().map(|s| (s.level.value, f(s))).collect::<Vec<_>>()
        };
        plot::save(
            &out.join(format!("noise_{kind}_time")),
            &LinePlot {
                title: format!("HeRe completion time against {axis}"),
                x_label: axis.into(),
                y_label: "mean completion time (s)".into(),
                log_y: false,
                log_x: false,
                series: vec![("completion time".into(), line(&|s| s.completion))],
            },
        )?;
        plot::save(
            &out.join(format!("noise_{kind}_conduct")),
            &LinePlot {
                title: format!("Think-alike under {axis}"),
                x_label: axis.into(),
                y_label: "per episode".into(),
                log_y: false,
                log_x: false,
                series: vec![
                    (
                        "plan disagreement (% of plan events)".into(),
                        line(&|s| s.disagreement),
                    ),
                    ("conflicts".into(), line(&|s| s.conflicts)),
                    ("orphanings".into(), line(&|s| s.orphanings)),
                    ("relearnings per robot".into(), line(&|s| s.relearns)),
                ],
            },
        )?;
    }
    output::write(
        &out.join("noise.md"),
        &report(study, &stats, &comparisons, wall),
    )?;
    eprintln!(
        "noise: {} episodes in {wall:.1} s; wrote {}",
        outcomes.len(),
        out.display()
    );
    Ok(())
}

fn report(
    study: &NoiseStudy,
    stats: &[LevelStats],
    comparisons: &[Comparison],
    wall: f64,
) -> String {
    let rows: Vec<Vec<String>> = stats
        .iter()
        .map(|s| {
            vec![
                s.level.kind.into(),
                s.level.value.to_string(),
                format!("{:.1}", s.completion),
                format!("{} / {}", s.completed, study.trials),
                format!("{:.1} %", s.disagreement),
                format!("{:.1}", s.conflicts),
                format!("{:.1}", s.orphanings),
                format!("{:.1}", s.relearns),
            ]
        })
        .collect();
    let mut text = format!(
        "# Think-alike under perception noise (HeRe)\n\n`{}`\n\n{} layouts per level, learning budget {}, {:.1} s of wall time.\n\n{}\n",
        output::command_line(),
        study.trials,
        study.budget,
        wall,
        markdown_table(
            &["noise", "level", "completion (s)", "completed", "plan disagreement", "conflicts", "orphanings", "relearnings per robot"],
            &rows
        )
    );
    if !comparisons.is_empty() {
        let rows: Vec<Vec<String>> = comparisons
            .iter()
            .map(|c| {
                vec![
                    format!("{} = {}", c.in_process.level.kind, c.in_process.level.value),
                    c.in_process.layout.index.to_string(),
                    format!("{} / {}", c.in_process.ticks, c.processes.ticks),
                    format!("{} / {}", c.in_process.deposited, c.processes.deposited),
                    format!(
                        "{:.1} % / {:.1} %",
                        c.in_process.disagreement * 100.0,
                        c.processes.disagreement * 100.0
                    ),
                    format!("{} / {}", c.in_process.deaths, c.processes.deaths),
                    if c.agree() {
                        "identical".into()
                    } else {
                        "DIFFERENT".into()
                    },
                ]
            })
            .collect();
        text += "\n## In-process against real processes (lockstep)\n\n";
        text += &markdown_table(
            &[
                "noise",
                "layout",
                "ticks (in-process / processes)",
                "deposited",
                "plan disagreement",
                "deaths",
                "end state",
            ],
            &rows,
        );
    }
    for kind in ["sigma", "miss"] {
        text += &format!("\n![noise_{kind}_time](noise_{kind}_time.png)\n![noise_{kind}_conduct](noise_{kind}_conduct.png)\n");
    }
    text
}
