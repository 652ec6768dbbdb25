//! `forage-lab noise`: how much perception noise the think-alike assumption tolerates,
//! in each consensus mode, against the talk-alike baseline (CBBA).
//!
//! HeRe on the default field (18 objects), in-process, each robot with its own noise RNG.
//! Noise kinds, each alone: Gaussian noise on the objects' positions (`sigma`), on the
//! robots' positions (`robot-sigma`), role misreads (`role`), missed detections (`miss`);
//! and `combined` levels, all four at once. Every level runs in every mode: the brain
//! with `--consensus none | filter | leader`, and `cbba`. Per episode it measures:
//! - completion time (simulated) and whether the team completed;
//! - plan disagreement: the fraction of plan events at which the robots' latest plan
//!   digests differ (`episode::plan_disagreement`);
//! - conflicts: times two robots started heading for the same object; orphanings: times
//!   a free object became claimed by nobody's plan (it waits for a relearning);
//! - relearnings per robot;
//! - team bytes per robot: everything the robots said on the team channel, encoded, over
//!   the team's size.
//!
//! With `--processes K`, the first K layouts at σ = 0, the largest σ and the largest
//! miss probability also run as real processes in every mode (world-server and
//! robot-agents in lockstep), and the report compares the two runs.

mod report;

use std::path::Path;

use brain::sensation::NoiseModel;
use robot_agent::consensus::Consensus;
use world_server::scenario::ScenarioSpec;

use crate::episode::{self, plan_disagreement, RobotConfig};
use crate::fig5::{layouts, scenario_for, Layout};
use crate::output;
use crate::teams::Team;

#[derive(Debug, Clone)]
pub struct NoiseStudy {
    pub sigmas: Vec<f64>,
    pub robot_sigmas: Vec<f64>,
    pub roles: Vec<f64>,
    pub misses: Vec<f64>,
    /// Levels with every kind of noise at once.
    pub combined: Vec<NoiseModel>,
    pub modes: Vec<Mode>,
    pub trials: usize,
    pub seed: u64,
    pub budget: u32,
    pub jobs: usize,
    pub processes: usize,
    pub field: ScenarioSpec,
}

/// How a team decides: the brain in one consensus mode, or CBBA.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Brain(Consensus),
    Cbba,
}

impl Mode {
    pub fn label(self) -> &'static str {
        match self {
            Mode::Brain(consensus) => consensus.label(),
            Mode::Cbba => "cbba",
        }
    }

    /// The mode named `label` (a consensus mode, or `cbba`).
    pub fn parse(label: &str) -> Result<Self, String> {
        if label == "cbba" {
            return Ok(Mode::Cbba);
        }
        Consensus::from_label(label)
            .map(Mode::Brain)
            .map_err(|e| format!("{e}, cbba"))
    }

    fn robots(self, noise: NoiseModel, layout: &Layout, budget: u32) -> RobotConfig {
        let (policy, consensus) = match self {
            Mode::Brain(consensus) => ("hybrid-q", consensus),
            Mode::Cbba => ("cbba", Consensus::default()),
        };
        RobotConfig {
            policy: policy.into(),
            budget,
            brain_seed: layout.seed,
            noise,
            consensus,
        }
    }
}

/// One noise setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// "sigma", "robot-sigma", "role", "miss" or "combined".
    pub kind: &'static str,
    /// Its value on the kind's axis (a combined level's object σ).
    pub value: f64,
    pub noise: NoiseModel,
}

impl Level {
    /// The level as the CSV and the report show it: the value, or a combined level's
    /// `σ/p/σ_robot/role`.
    pub fn label(&self) -> String {
        if self.kind == "combined" {
            let n = &self.noise;
            format!(
                "{}/{}/{}/{}",
                n.position_sigma,
                n.miss_probability,
                n.robot_position_sigma,
                n.role_misread_probability
            )
        } else {
            self.value.to_string()
        }
    }
}

#[derive(Debug, Clone)]
pub struct Outcome {
    pub level: Level,
    pub mode: Mode,
    pub layout: Layout,
    pub completion_s: f64,
    pub completed: bool,
    pub disagreement: f64,
    pub plan_events: usize,
    pub conflicts: u64,
    pub orphanings: u64,
    pub relearns: f64,
    pub team_bytes_per_robot: f64,
    pub ticks: u64,
    pub deposited: usize,
    pub state_digest: String,
    /// Robots the world declared dead (only a process run can time out).
    pub deaths: usize,
}

fn field_layouts(study: &NoiseStudy) -> Vec<Layout> {
    let count = study.field.objects.count.unwrap_or(18);
    layouts(study.seed, study.trials, (count, count))
}

pub fn levels(study: &NoiseStudy) -> Vec<Level> {
    let single = |kind: &'static str, values: &[f64], noise: fn(f64) -> NoiseModel| {
        values
            .iter()
            .map(move |&value| Level {
                kind,
                value,
                noise: noise(value),
            })
            .collect::<Vec<_>>()
    };
    let mut all = single("sigma", &study.sigmas, |v| NoiseModel {
        position_sigma: v,
        ..NoiseModel::default()
    });
    all.extend(single("robot-sigma", &study.robot_sigmas, |v| NoiseModel {
        robot_position_sigma: v,
        ..NoiseModel::default()
    }));
    all.extend(single("role", &study.roles, |v| NoiseModel {
        role_misread_probability: v,
        ..NoiseModel::default()
    }));
    all.extend(single("miss", &study.misses, |v| NoiseModel {
        miss_probability: v,
        ..NoiseModel::default()
    }));
    all.extend(study.combined.iter().map(|&noise| Level {
        kind: "combined",
        value: noise.position_sigma,
        noise,
    }));
    all
}

fn outcome(
    level: Level,
    mode: Mode,
    layout: Layout,
    summary: &world_server::summary::Summary,
    conduct: Option<&episode::Conduct>,
) -> Outcome {
    let (events, disagreeing) = plan_disagreement(&summary.plans);
    let team = summary.robots.len().max(1) as f64;
    let bytes: u64 = summary.team_bytes.iter().map(|t| t.bytes).sum();
    Outcome {
        level,
        mode,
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
        team_bytes_per_robot: bytes as f64 / team,
        ticks: summary.ticks,
        deposited: summary.objects_deposited,
        state_digest: summary.state_digest.clone(),
        deaths: summary.deaths.len(),
    }
}

fn in_process(
    study: &NoiseStudy,
    level: Level,
    mode: Mode,
    layout: Layout,
) -> Result<Outcome, String> {
    let spec = scenario_for(&study.field, Team::HeRe, &layout);
    let robots = mode.robots(level.noise, &layout, study.budget);
    let report = episode::run(spec.build(layout.seed), &robots)?;
    Ok(outcome(
        level,
        mode,
        layout,
        &report.summary,
        Some(&report.conduct),
    ))
}

pub fn run_outcomes(study: &NoiseStudy) -> Result<Vec<Outcome>, String> {
    let mut jobs: Vec<(Level, Mode, Layout)> = Vec::new();
    for level in levels(study) {
        for &mode in &study.modes {
            for layout in field_layouts(study) {
                jobs.push((level, mode, layout));
            }
        }
    }
    crate::fig5::check_scenarios(&study.field, jobs.iter().map(|(_, _, l)| (Team::HeRe, l)))?;
    crate::parallel::run_all(&jobs, study.jobs, "noise", |&(level, mode, layout)| {
        in_process(study, level, mode, layout)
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
            && a.team_bytes_per_robot == b.team_bytes_per_robot
    }
}

/// The levels that also run as processes: σ = 0, and the largest of each kind.
fn process_levels(study: &NoiseStudy) -> Vec<Level> {
    let all = levels(study);
    let mut points: Vec<Level> = vec![Level {
        kind: "sigma",
        value: 0.0,
        noise: NoiseModel::default(),
    }];
    for kind in ["sigma", "robot-sigma", "role", "miss", "combined"] {
        let largest = all
            .iter()
            .filter(|l| l.kind == kind && !l.noise.is_off())
            .max_by(|a, b| a.value.total_cmp(&b.value));
        points.extend(largest.copied());
    }
    points
}

fn compare_with_processes(
    study: &NoiseStudy,
    outcomes: &[Outcome],
) -> Result<Vec<Comparison>, String> {
    let mut comparisons = Vec::new();
    for level in process_levels(study) {
        for &mode in &study.modes {
            for layout in field_layouts(study).into_iter().take(study.processes) {
                let spec = scenario_for(&study.field, Team::HeRe, &layout);
                let tag = format!("noise{}", comparisons.len());
                let robots = mode.robots(level.noise, &layout, study.budget);
                let summary = crate::processes::run(&spec, layout.seed, &robots, &tag)?;
                let same = |o: &&Outcome| {
                    o.level == level && o.mode == mode && o.layout.index == layout.index
                };
                let in_process = match outcomes.iter().find(same) {
                    Some(o) => o.clone(),
                    None => in_process(study, level, mode, layout)?,
                };
                comparisons.push(Comparison {
                    processes: outcome(level, mode, layout, &summary, None),
                    in_process,
                });
            }
        }
    }
    Ok(comparisons)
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
    report::write(study, &outcomes, &comparisons, wall, &out)?;
    eprintln!(
        "noise: {} episodes in {wall:.1} s; wrote {}",
        outcomes.len(),
        out.display()
    );
    Ok(())
}
