//! `forage-lab scale`: the brain at scale. One plan (NP → DP → reschedule) on
//! the scaled field's first view, timed and its peak heap measured, over object counts
//! and team sizes; then whole in-process episodes of the brain and of greedy on the same
//! layouts, for their simulated completion times.
//!
//! The fields are `world_server::scenario::fields::scaled`: the default field (or the
//! one given) grown to keep 256 objects' density on 30 × 30 m, the deposit in the centre,
//! the default team.
//! Plans are measured one at a time (a clean clock and a clean heap count; beyond the
//! paper's sizes a plan's two passes, with and without sweeps, run on two threads side by
//! side, and its updates and states are both passes'); episodes run in parallel.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use brain::pipeline::{perceive_and_plan, BrainConfig};
use brain::q_learning::{Budget, QTable};
use brain::regions::{REGION_ENTITIES, WHOLE_ENTITIES};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_agent::policy::Activity;
use world_server::scenario::fields::scaled;
use world_server::scenario::ScenarioSpec;

use crate::episode::{self, RobotConfig};
use crate::output::{self, markdown_table, Csv};
use crate::plot::{self, LinePlot};
use crate::stats::describe;

/// What `scale` is asked to run.
#[derive(Debug, Clone)]
pub struct Scale {
    /// Object counts of the plan measurements.
    pub objects: Vec<usize>,
    /// Team sizes, for plans and episodes.
    pub robots: Vec<usize>,
    /// Object counts of the episodes (each with every team size).
    pub episode_objects: Vec<usize>,
    /// Layouts per (objects, robots) episode cell; 0 runs no episode.
    pub layouts: usize,
    /// Timed repeats of each plan (the median is reported).
    pub repeats: usize,
    pub seed: u64,
    pub budget: u32,
    pub jobs: usize,
    /// The field grown for each object count (`fields::scaled`).
    pub base: ScenarioSpec,
}

impl Scale {
    /// The field of `objects` and `robots`, refused with both named.
    fn field(&self, objects: usize, robots: usize) -> Result<ScenarioSpec, String> {
        scaled(self.base.clone(), objects, robots)
            .map_err(|e| format!("a field of {objects} objects and {robots} robots: {e}"))
    }
}

/// One plan measurement.
#[derive(Debug, Clone)]
pub struct PlanRow {
    pub objects: usize,
    pub robots: usize,
    pub entities: usize,
    pub regions: usize,
    /// Median wall time of a plan, ms.
    pub plan_ms: f64,
    /// Peak heap of one plan, bytes (its Q table, model and scratch).
    pub peak_bytes: usize,
    pub q_states: usize,
    pub q_updates: u64,
    pub predicted_s: f64,
}

/// The regions a plan's entities were learned in.
fn regions_of(team: &brain::pipeline::TeamPlan) -> usize {
    let centres: Vec<[f64; 2]> = team.entities.iter().map(|e| e.center).collect();
    brain::regions::regions_of(&centres, team.robot_ids.len()).len()
}

fn measure_plan(scale: &Scale, objects: usize, robots: usize) -> Result<PlanRow, String> {
    let view = crate::plan::first_view(scale.field(objects, robots)?.build(scale.seed), scale.seed);
    let mut config = BrainConfig::default();
    config.learning.budget = Budget::Episodes(scale.budget);
    config.learning.seed = scale.seed;
    let (team, peak_bytes) =
        crate::heap::peak_of(|| perceive_and_plan(&view, &config, &mut QTable::default()));
    let mut times = Vec::with_capacity(scale.repeats);
    for _ in 0..scale.repeats {
        let started = Instant::now();
        let again = perceive_and_plan(&view, &config, &mut QTable::default());
        times.push(started.elapsed().as_secs_f64() * 1e3);
        if again.plan.digest != team.plan.digest {
            return Err(format!(
                "{objects} objects, {robots} robots: two plans of one view differ"
            ));
        }
    }
    Ok(PlanRow {
        objects,
        robots,
        entities: team.entities.len(),
        regions: regions_of(&team),
        plan_ms: describe(&times).median,
        peak_bytes,
        q_states: team.plan.q_states,
        q_updates: team.plan.q_updates,
        predicted_s: team.plan.predicted_completion_s,
    })
}

/// One episode of one policy.
#[derive(Debug, Clone)]
pub struct EpisodeRow {
    pub objects: usize,
    pub robots: usize,
    pub layout: usize,
    pub layout_seed: u64,
    pub policy: &'static str,
    pub completion_s: f64,
    pub completed: bool,
    pub relearns: f64,
    pub wall_s: f64,
    /// The first plan's predicted completion time (the brain only).
    pub predicted_s: Option<f64>,
    /// Robot-seconds the team spent on each of `Activity::ALL`: where the time went.
    pub activity_s: [f64; Activity::ALL.len()],
}

pub const POLICIES: [&str; 2] = ["hybrid-q", "greedy"];

/// Every episode job: (objects, robots, layout, layout seed, policy), layouts shared by
/// both policies and drawn from the experiment seed.
fn episode_jobs(scale: &Scale) -> Vec<(usize, usize, usize, u64, &'static str)> {
    let mut rng = ChaCha8Rng::seed_from_u64(scale.seed);
    let seeds: Vec<u64> = (0..scale.layouts).map(|_| rng.gen()).collect();
    let mut jobs = Vec::new();
    for &objects in &scale.episode_objects {
        for &robots in &scale.robots {
            for (layout, &seed) in seeds.iter().enumerate() {
                for policy in POLICIES {
                    jobs.push((objects, robots, layout, seed, policy));
                }
            }
        }
    }
    jobs
}

fn run_episodes(scale: &Scale) -> Result<Vec<EpisodeRow>, String> {
    let jobs = episode_jobs(scale);
    crate::parallel::run_all(
        &jobs,
        scale.jobs,
        "scale",
        |&(o, r, layout, seed, policy)| {
            let robots = RobotConfig {
                policy: policy.into(),
                budget: scale.budget,
                brain_seed: seed,
                ..RobotConfig::default()
            };
            let field = scale.field(o, r)?;
            let predicted_s = (policy == "hybrid-q").then(|| {
                crate::plan::predicted_completion_s(field.build(seed), seed, scale.budget)
            });
            let report = episode::run(field.build(seed), &robots)?;
            Ok(EpisodeRow {
                objects: o,
                robots: r,
                layout,
                layout_seed: seed,
                policy,
                completion_s: report.summary.sim_time_s,
                completed: report.summary.completed,
                relearns: report.conduct.mean_relearns(),
                wall_s: report.summary.wall_time_s,
                predicted_s,
                activity_s: report.conduct.team_time_use(),
            })
        },
    )
}

/// Runs the study and writes plan.csv, episodes.csv, plan.png/svg, completion.png/svg and
/// scale.md into `out`.
pub fn run(scale: &Scale, out: &Path) -> Result<(), String> {
    let mut scale = scale.clone();
    for list in [
        &mut scale.objects,
        &mut scale.robots,
        &mut scale.episode_objects,
    ] {
        list.sort_unstable();
        list.dedup();
    }
    let scale = &scale;
    for &o in scale.objects.iter().chain(&scale.episode_objects) {
        for &r in &scale.robots {
            scale.field(o, r)?; // every field is refused before anything runs
        }
    }
    let out = output::prepare(out)?;
    let started = Instant::now();
    let mut plans = Vec::new();
    for &objects in &scale.objects {
        for &robots in &scale.robots {
            plans.push(measure_plan(scale, objects, robots)?);
        }
    }
    let episodes = run_episodes(scale)?;
    let wall = started.elapsed().as_secs_f64();
    save_plans(&plans, &out)?;
    save_episodes(&episodes, &out)?;
    let report = report(scale, &plans, &episodes, wall);
    output::write(&out.join("scale.md"), &report)?;
    print!("{report}");
    Ok(())
}

fn save_plans(plans: &[PlanRow], out: &Path) -> Result<(), String> {
    let mut csv = Csv::new(&[
        "objects",
        "robots",
        "entities",
        "regions",
        "plan_ms",
        "peak_mb",
        "q_states",
        "q_updates",
        "predicted_s",
    ]);
    for p in plans {
        csv.row(&[
            p.objects.to_string(),
            p.robots.to_string(),
            p.entities.to_string(),
            p.regions.to_string(),
            format!("{:.2}", p.plan_ms),
            format!("{:.2}", p.peak_bytes as f64 / 1e6),
            p.q_states.to_string(),
            p.q_updates.to_string(),
            format!("{:.2}", p.predicted_s),
        ]);
    }
    csv.save(&out.join("plan.csv"))?;
    let mut robots: Vec<usize> = plans.iter().map(|p| p.robots).collect();
    robots.sort_unstable();
    robots.dedup();
    let series = robots
        .iter()
        .map(|&r| {
            let points = plans
                .iter()
                .filter(|p| p.robots == r)
                .map(|p| (p.objects as f64, p.plan_ms))
                .collect();
            (format!("{r} robots"), points)
        })
        .collect();
    plot::save(
        &out.join("plan"),
        &LinePlot {
            title: "One plan (NP + DP + reschedule), median".into(),
            x_label: "objects".into(),
            y_label: "plan time, ms".into(),
            log_y: true,
            log_x: true,
            series,
        },
    )
}

fn save_episodes(episodes: &[EpisodeRow], out: &Path) -> Result<(), String> {
    let activities: Vec<String> = Activity::ALL
        .iter()
        .map(|a| format!("{}_s", a.label()))
        .collect();
    let mut header = vec![
        "objects",
        "robots",
        "layout",
        "layout_seed",
        "policy",
        "completion_s",
        "completed",
        "predicted_s",
        "relearns",
        "wall_s",
    ];
    header.extend(activities.iter().map(String::as_str));
    let mut csv = Csv::new(&header);
    for e in episodes {
        let mut fields = vec![
            e.objects.to_string(),
            e.robots.to_string(),
            e.layout.to_string(),
            e.layout_seed.to_string(),
            e.policy.into(),
            format!("{:.2}", e.completion_s),
            e.completed.to_string(),
            e.predicted_s.map_or(String::new(), |p| format!("{p:.2}")),
            format!("{:.2}", e.relearns),
            format!("{:.3}", e.wall_s),
        ];
        fields.extend(e.activity_s.iter().map(|s| format!("{s:.1}")));
        csv.row(&fields);
    }
    csv.save(&out.join("episodes.csv"))?;
    if episodes.is_empty() {
        return Ok(());
    }
    let series = cells(episodes)
        .iter()
        .flat_map(|&(objects, _)| POLICIES.map(|policy| (objects, policy)))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .map(|(objects, policy)| {
            let points = cells(episodes)
                .into_iter()
                .filter(|&(o, _)| o == objects)
                .map(|(o, r)| (r as f64, median_completion(episodes, o, r, policy)))
                .collect();
            (format!("{policy}, {objects} objects"), points)
        })
        .collect();
    plot::save(
        &out.join("completion"),
        &LinePlot {
            title: "Team completion time, median over layouts".into(),
            x_label: "robots".into(),
            y_label: "simulated completion time, s".into(),
            log_y: true,
            log_x: true,
            series,
        },
    )
}

/// The (objects, robots) cells of the episodes, in run order.
fn cells(episodes: &[EpisodeRow]) -> Vec<(usize, usize)> {
    let mut cells: Vec<(usize, usize)> = episodes.iter().map(|e| (e.objects, e.robots)).collect();
    cells.dedup();
    cells
}

/// The episodes of one (objects, robots) cell run by `policy`.
fn of_cell<'a>(
    episodes: &'a [EpisodeRow],
    o: usize,
    r: usize,
    policy: &'a str,
) -> impl Iterator<Item = &'a EpisodeRow> {
    episodes
        .iter()
        .filter(move |e| e.objects == o && e.robots == r && e.policy == policy)
}

fn completions(episodes: &[EpisodeRow], o: usize, r: usize, policy: &str) -> Vec<f64> {
    of_cell(episodes, o, r, policy)
        .map(|e| e.completion_s)
        .collect()
}

fn median_completion(episodes: &[EpisodeRow], o: usize, r: usize, policy: &str) -> f64 {
    describe(&completions(episodes, o, r, policy)).median
}

fn report(scale: &Scale, plans: &[PlanRow], episodes: &[EpisodeRow], wall: f64) -> String {
    let mut text = format!(
        "# The brain at scale\n\n`{}` ({wall:.0} s wall; budget {} episodes per plan, per \
         region of at most {REGION_ENTITIES} entities, or one per robot in a larger team, \
         and per pass (with and without sweeps) beyond {WHOLE_ENTITIES}; seed {})\n\n\
         ## One plan\n\n",
        output::command_line(),
        scale.budget,
        scale.seed,
    );
    let rows: Vec<Vec<String>> = plans
        .iter()
        .map(|p| {
            vec![
                p.objects.to_string(),
                p.robots.to_string(),
                p.entities.to_string(),
                p.regions.to_string(),
                format!("{:.1}", p.plan_ms),
                format!("{:.1}", p.peak_bytes as f64 / 1e6),
                p.q_states.to_string(),
                format!("{:.2}", p.q_updates as f64 / p.plan_ms / 1e3),
            ]
        })
        .collect();
    text += &markdown_table(
        &[
            "objects",
            "robots",
            "entities",
            "regions",
            "plan, ms (median)",
            "peak heap, MB",
            "Q states",
            "M updates/s (both passes, per wall s)",
        ],
        &rows,
    );
    text += &growth(plans);
    if !episodes.is_empty() {
        text += &episode_table(episodes);
    }
    text
}

/// The exponent k of plan time ∝ objectsᵏ between successive object counts.
fn growth(plans: &[PlanRow]) -> String {
    let mut text = String::from("\nGrowth of the plan time, k in time ∝ objectsᵏ:\n\n");
    let mut robots: Vec<usize> = plans.iter().map(|p| p.robots).collect();
    robots.sort_unstable();
    robots.dedup();
    for r in robots {
        let line: Vec<&PlanRow> = plans.iter().filter(|p| p.robots == r).collect();
        let steps: Vec<String> = line
            .windows(2)
            .map(|w| {
                let k = (w[1].plan_ms / w[0].plan_ms).ln()
                    / (w[1].objects as f64 / w[0].objects as f64).ln();
                format!("{}→{}: {k:.2}", w[0].objects, w[1].objects)
            })
            .collect();
        let _ = writeln!(text, "- {r} robots: {}", steps.join(", "));
    }
    text
}

fn episode_table(episodes: &[EpisodeRow]) -> String {
    let rows: Vec<Vec<String>> = cells(episodes)
        .into_iter()
        .map(|(o, r)| {
            let brain = completions(episodes, o, r, "hybrid-q");
            let greedy = completions(episodes, o, r, "greedy");
            let wins = brain.iter().zip(&greedy).filter(|(b, g)| b <= g).count();
            let done = |policy| {
                of_cell(episodes, o, r, policy)
                    .filter(|e| e.completed)
                    .count()
            };
            let (b, g) = (describe(&brain).median, describe(&greedy).median);
            let of_the_brain = |field: fn(&EpisodeRow) -> Option<f64>| {
                let values: Vec<f64> = of_cell(episodes, o, r, "hybrid-q")
                    .filter_map(field)
                    .collect();
                describe(&values).median
            };
            vec![
                o.to_string(),
                r.to_string(),
                format!("{b:.1}"),
                format!("{g:.1}"),
                format!("{:.3}", b / g),
                format!("{wins}/{}", brain.len()),
                format!("{}/{}", done("hybrid-q"), done("greedy")),
                format!("{:.1}", of_the_brain(|e| e.predicted_s)),
                format!("{:.1}", of_the_brain(|e| Some(e.relearns))),
            ]
        })
        .collect();
    format!(
        "\n## Whole episodes, in-process\n\n{}",
        markdown_table(
            &[
                "objects",
                "robots",
                "brain, s (median)",
                "greedy, s (median)",
                "brain / greedy",
                "layouts brain ≤ greedy",
                "completed (brain/greedy)",
                "brain's first plan predicts, s (median)",
                "brain: relearns per robot (median)",
            ],
            &rows,
        )
    )
}
