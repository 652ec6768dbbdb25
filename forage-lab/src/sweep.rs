//! `forage-lab sweep`: how reliably the plow moves a pile where a plan says, and how
//! long it takes against the planning model's estimate (section IV's sweep action).
//!
//! Each trial is one sweep in an otherwise empty 20 m × 20 m field, run by the robot's
//! own controller (`robot_agent::task`) in the world's physics: a sweeper starts 1.5 m
//! from a pile of one to four objects, at an angle to the push (0° = behind the pile,
//! 180° = beyond it), and pushes the pile onto a single target object `distance` away.
//! A sweep *lands* when NP, run on the final positions, sees the pile and the target as
//! one entity, which is what the model assumes after a sweep.

use std::fmt::Write as _;
use std::path::Path;

use brain::model::{PlanAction, SweepModel, TeamModel};
use brain::perception::{competitive_entities, Entity, PerceptionConfig};
use brain::pipeline::BrainConfig;
use protocol::team::TeamGoal;
use protocol::validate::validate_command;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_agent::task::{self, Progress, Task};
use world_server::scenario::{RobotSpec, ScenarioSpec};
use world_server::world::World;

use crate::output::{self, markdown_table, Csv};

/// Push distances, m.
pub const DISTANCES: [f32; 5] = [0.5, 1.0, 2.0, 4.0, 8.0];
/// Where the sweeper starts, degrees from "behind the pile".
pub const APPROACHES: [f32; 5] = [0.0, 45.0, 90.0, 135.0, 180.0];
/// Objects in the pushed pile: a single, a pair, and the merged piles of chained sweeps.
pub const PILE_SIZES: [usize; 4] = [1, 2, 3, 4];
/// Simulated time a sweep may take before it counts as stuck.
const TIME_LIMIT_S: f64 = 120.0;
/// The sweeper's start distance from the pile.
const START_DISTANCE: f32 = 1.5;

#[derive(Debug, Clone)]
pub struct SweepStudy {
    /// Trials per (distance, approach, pile size) cell.
    pub trials: usize,
    pub seed: u64,
    pub jobs: usize,
    /// Physics and timing come from this field; arena, deposit and objects are replaced.
    pub field: ScenarioSpec,
}

#[derive(Debug, Clone, Copy)]
pub struct Trial {
    pub distance: f32,
    pub approach_deg: f32,
    pub pile: usize,
    /// Sideways offset of the pile from the push line, m.
    pub offset: f32,
}

#[derive(Debug, Clone)]
pub struct Outcome {
    pub trial: Trial,
    pub landed: bool,
    /// Farthest pile object from the target object at the end, m.
    pub miss_m: f64,
    pub time_s: f64,
    pub predicted_s: f64,
    pub finished: bool,
}

pub fn trials(study: &SweepStudy) -> Vec<Trial> {
    let mut rng = ChaCha8Rng::seed_from_u64(study.seed);
    let mut all = Vec::new();
    for &distance in &DISTANCES {
        for &approach_deg in &APPROACHES {
            for pile in PILE_SIZES {
                for _ in 0..study.trials {
                    all.push(Trial {
                        distance,
                        approach_deg,
                        pile,
                        offset: rng.gen_range(-0.1..0.1),
                    });
                }
            }
        }
    }
    all
}

struct Layout {
    spec: ScenarioSpec,
    from: [f32; 2],
    to: [f32; 2],
}

fn layout(field: &ScenarioSpec, trial: &Trial) -> Layout {
    let from = [6.0, 10.0];
    let to = [from[0] + trial.distance, from[1]];
    // A compact pile, as a landed sweep leaves it: objects 0.12-0.15 m apart.
    let slots = [[0.0, 0.0], [0.05, 0.15], [-0.1, 0.07], [-0.05, -0.12]];
    let pile: Vec<[f32; 2]> = slots[..trial.pile]
        .iter()
        .map(|[dx, dy]| [from[0] + dx, from[1] + trial.offset + dy])
        .collect();
    let centre = geometry::centroid(pile.iter().copied());
    let angle = trial.approach_deg.to_radians();
    // 0°: behind the pile, against the push direction (+x).
    let start = [
        centre[0] - START_DISTANCE * angle.cos(),
        centre[1] + START_DISTANCE * angle.sin(),
    ];
    let mut spec = field.clone();
    spec.arena.width = 20.0;
    spec.arena.height = 20.0;
    spec.deposit.center = [1.5, 1.5];
    spec.objects.count = None;
    spec.objects.positions = Some(std::iter::once(to).chain(pile).collect());
    spec.robots = vec![RobotSpec {
        capability: "S".into(),
        start: Some(start),
    }];
    spec.timing.time_limit_s = TIME_LIMIT_S as f32 + 10.0;
    Layout {
        spec,
        from: centre,
        to,
    }
}

/// Runs one sweep with the robot's controller and measures where the pile ended.
pub fn run_trial(field: &ScenarioSpec, trial: &Trial) -> Outcome {
    let Layout { spec, from, to } = layout(field, trial);
    let mut world = World::new(spec.build(0));
    let predicted_s = predicted_s(&world, trial, from, to);
    let tick_s = spec.physics.tick_s as f64;
    let mut sweep = Task::sweep(from, to);
    let mut finished = false;
    while world.sim_time_s() < TIME_LIMIT_S {
        let sensation = world.sensation();
        let (command, progress) = task::step(&mut sweep, &sensation, 0);
        if progress == Progress::Done {
            finished = true;
            break;
        }
        let valid = validate_command(&command, 0, sensation.object_count as usize).ok();
        world.step(&[valid]);
    }
    let time_s = world.sim_time_s();
    // Let what was pushed come to rest, the sweeper standing still.
    let objects = world.sensation().object_count as usize;
    let stop = validate_command(&protocol::Command::drive(0, [0.0, 0.0]), 0, objects).ok();
    for _ in 0..(1.0 / tick_s) as usize {
        world.step(std::slice::from_ref(&stop));
    }
    let sensation = world.sensation();
    let positions: Vec<[f64; 2]> = (0..sensation.object_count as usize)
        .map(|o| {
            let p = sensation.objects[o].position;
            [p[0] as f64, p[1] as f64]
        })
        .collect();
    let reach = spec.physics.reach as f64;
    let pick_radius = reach * BrainConfig::default().pick_radius_factor;
    let config = PerceptionConfig::new(pick_radius, [20.0, 20.0], 0);
    let landed = competitive_entities(&positions, &config).len() == 1;
    let target = positions[0];
    let miss_m = positions[1..]
        .iter()
        .map(|p| geometry::distance(*p, target))
        .fold(0.0, f64::max);
    Outcome {
        trial: *trial,
        landed,
        miss_m,
        time_s,
        predicted_s,
        finished,
    }
}

/// The planning model's duration of the same sweep, from the brain's own team model.
fn predicted_s(world: &World, trial: &Trial, from: [f32; 2], to: [f32; 2]) -> f64 {
    let view = brain::sensation::sense(
        &world.sensation(),
        &brain::sensation::NoiseModel::default(),
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    let entity = |members: Vec<usize>, p: [f32; 2]| Entity {
        members,
        center: [p[0] as f64, p[1] as f64],
    };
    // Object 0 is the target; the pile follows it.
    let entities = [
        entity(vec![0], to),
        entity((1..=trial.pile).collect(), from),
    ];
    let config = BrainConfig::default();
    let sweep = SweepModel {
        speed_factor: config.sweep_speed_factor,
        max_push: f64::INFINITY,
    };
    let mut model = TeamModel::from_view(&view, &entities, TeamGoal::Time, sweep);
    model
        .apply(&PlanAction::Sweep { from: 1, to: 0 })
        .map_or(f64::NAN, |outcome| outcome.cost)
}

pub fn run_rows(study: &SweepStudy) -> Result<Vec<Outcome>, String> {
    let all = trials(study);
    crate::parallel::run_all(&all, study.jobs, "sweep", |t| {
        Ok::<_, String>(run_trial(&study.field, t))
    })
}

/// Runs the study and writes sweep.csv and sweep.md into `out`.
pub fn run(study: &SweepStudy, out: &Path) -> Result<(), String> {
    if study.trials == 0 {
        return Err("--trials: must be at least 1".into());
    }
    let out = output::prepare(out)?;
    let started = std::time::Instant::now();
    let rows = run_rows(study)?;
    let wall = started.elapsed().as_secs_f64();
    let mut csv = Csv::new(&[
        "distance_m",
        "approach_deg",
        "pile",
        "offset_m",
        "landed",
        "miss_m",
        "time_s",
        "predicted_s",
        "finished",
    ]);
    for r in &rows {
        csv.row(&[
            format!("{}", r.trial.distance),
            format!("{}", r.trial.approach_deg),
            r.trial.pile.to_string(),
            format!("{:.3}", r.trial.offset),
            r.landed.to_string(),
            format!("{:.3}", r.miss_m),
            format!("{:.2}", r.time_s),
            format!("{:.2}", r.predicted_s),
            r.finished.to_string(),
        ]);
    }
    csv.save(&out.join("sweep.csv"))?;
    output::write(&out.join("sweep.md"), &report(study, &rows, wall))?;
    println!("{}", out.join("sweep.md").display());
    Ok(())
}

fn share(rows: &[&Outcome]) -> String {
    let landed = rows.iter().filter(|r| r.landed).count();
    format!("{:.0} %", 100.0 * landed as f64 / rows.len().max(1) as f64)
}

fn report(study: &SweepStudy, rows: &[Outcome], wall: f64) -> String {
    let mut text = format!(
        "# Sweeps: does the plow put the pile where the plan says?\n\n`{}`\n\n\
         {} sweeps ({} per cell) in {wall:.1} s of wall time. A sweep lands when NP sees \
         the pushed pile and its target as one entity afterwards.\n\n\
         ## Landed, by push distance and where the sweeper starts\n\n",
        output::command_line(),
        rows.len(),
        study.trials * PILE_SIZES.len(),
    );
    let mut header = vec!["distance".to_owned()];
    header.extend(APPROACHES.iter().map(|a| format!("{a:.0}°")));
    header.push("all".into());
    header.push("time / predicted (median)".into());
    let table: Vec<Vec<String>> = DISTANCES
        .iter()
        .map(|&d| {
            let at: Vec<&Outcome> = rows.iter().filter(|r| r.trial.distance == d).collect();
            let mut row = vec![format!("{d} m")];
            for &a in &APPROACHES {
                let cell: Vec<&Outcome> = at
                    .iter()
                    .copied()
                    .filter(|r| r.trial.approach_deg == a)
                    .collect();
                row.push(share(&cell));
            }
            row.push(share(&at));
            let mut ratios: Vec<f64> = at.iter().map(|r| r.time_s / r.predicted_s).collect();
            ratios.sort_by(f64::total_cmp);
            row.push(format!("{:.2}", crate::stats::quantile(&ratios, 0.5)));
            row
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    text.push_str(&markdown_table(&header, &table));
    let all: Vec<&Outcome> = rows.iter().collect();
    let stuck = rows.iter().filter(|r| !r.finished).count();
    let _ = writeln!(
        text,
        "\nAll sweeps: {} landed; {stuck} did not finish within {TIME_LIMIT_S:.0} s.",
        share(&all)
    );
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_lands_its_pile_whether_it_starts_behind_or_beyond_it() {
        for approach_deg in [0.0, 180.0] {
            let trial = Trial {
                distance: 2.0,
                approach_deg,
                pile: 2,
                offset: 0.05,
            };
            let outcome = run_trial(&crate::teams::default_field(), &trial);
            assert!(outcome.finished, "from {approach_deg}°");
            assert!(
                outcome.landed,
                "from {approach_deg}°: the pile ended {:.2} m from its target",
                outcome.miss_m
            );
        }
    }

    #[test]
    fn trials_are_reproducible_from_the_seed() {
        let study = SweepStudy {
            trials: 2,
            seed: 5,
            jobs: 1,
            field: crate::teams::default_field(),
        };
        let offsets = |s: &SweepStudy| trials(s).iter().map(|t| t.offset).collect::<Vec<_>>();
        assert_eq!(offsets(&study), offsets(&study));
        assert_eq!(
            trials(&study).len(),
            DISTANCES.len() * APPROACHES.len() * PILE_SIZES.len() * 2
        );
    }
}
