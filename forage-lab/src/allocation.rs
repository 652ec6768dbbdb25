//! `forage-lab fig6` and `fig7`: Least Workload against Brute Force and the exact
//! allocator, in makespan and computation time (the paper's Figs. 6 and 7).
//!
//! Task costs are uniform in (0, 100) s, as in the paper. Fig. 6: 2 robots, 1–15 tasks,
//! `trials` per task count. Fig. 7: 2–5 robots, `trials` per robot count, each with a
//! task count drawn from a normal distribution around 10 (σ 2.5), rounded and kept within
//! 5–15 — our reading of the paper's "total number of trials in a normal distribution".
//!
//! Brute force runs where it is within its limit (`brain::schedule::BRUTE_FORCE_LIMIT`);
//! elsewhere the exact allocator supplies the optimum, and the report says how many trials
//! brute force skipped. Times are measured one problem at a time on one thread; a solve
//! shorter than 50 µs is repeated and averaged.

use std::path::Path;
use std::time::Instant;

use brain::schedule::{self, Allocation, ScheduleError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::output::{self, markdown_table, Csv};
use crate::plot::{self, LinePlot};
use crate::stats::mean;

/// One random allocation problem and its three solutions.
#[derive(Debug, Clone)]
pub struct Trial {
    pub robots: usize,
    pub tasks: usize,
    pub lpt: Solved,
    pub exact: Solved,
    pub brute: Option<Solved>,
}

#[derive(Debug, Clone, Copy)]
pub struct Solved {
    pub makespan: f64,
    pub micros: f64,
}

fn timed(
    solve: fn(usize, &[f64]) -> Result<Allocation, ScheduleError>,
    robots: usize,
    costs: &[f64],
) -> Result<Solved, String> {
    let started = Instant::now();
    let first = solve(robots, costs).map_err(|e| e.to_string())?;
    let mut elapsed = started.elapsed().as_secs_f64() * 1e6;
    if elapsed < 50.0 {
        let repeats = 200;
        let started = Instant::now();
        for _ in 0..repeats {
            std::hint::black_box(
                solve(robots, std::hint::black_box(costs)).map_err(|e| e.to_string())?,
            );
        }
        elapsed = started.elapsed().as_secs_f64() * 1e6 / repeats as f64;
    }
    Ok(Solved {
        makespan: first.makespan,
        micros: elapsed,
    })
}

pub fn solve(robots: usize, costs: &[f64]) -> Result<Trial, String> {
    let brute = if schedule::brute_force_accepts(robots, costs.len()) {
        Some(timed(schedule::brute_force, robots, costs)?)
    } else {
        None
    };
    Ok(Trial {
        robots,
        tasks: costs.len(),
        lpt: timed(schedule::least_workload, robots, costs)?,
        exact: timed(schedule::exact, robots, costs)?,
        brute,
    })
}

fn costs(rng: &mut ChaCha8Rng, tasks: usize) -> Vec<f64> {
    (0..tasks).map(|_| rng.gen_range(0.0..100.0)).collect()
}

/// Fig. 6's problems: 2 robots, `trials` for each task count 1–15.
pub fn fig6_trials(trials: usize, seed: u64) -> Result<Vec<Trial>, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let problems: Vec<Vec<f64>> = (1..=15)
        .flat_map(|tasks| (0..trials).map(move |_| tasks))
        .map(|tasks| costs(&mut rng, tasks))
        .collect();
    solve_all(2, problems)
}

/// Fig. 7's task count: N(10, 2.5²), rounded, within 5–15.
fn fig7_tasks(rng: &mut ChaCha8Rng) -> usize {
    let (u, v): (f64, f64) = (rng.gen_range(f64::EPSILON..1.0), rng.gen());
    let normal = geometry::box_muller(u, v)[0];
    (10.0 + 2.5 * normal).round().clamp(5.0, 15.0) as usize
}

/// Fig. 7's problems: `trials` for each robot count 2–5.
pub fn fig7_trials(trials: usize, seed: u64) -> Result<Vec<Trial>, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut all = Vec::new();
    for robots in 2..=5 {
        let problems: Vec<Vec<f64>> = (0..trials)
            .map(|_| {
                let tasks = fig7_tasks(&mut rng);
                costs(&mut rng, tasks)
            })
            .collect();
        all.extend(solve_all(robots, problems)?);
    }
    Ok(all)
}

fn solve_all(robots: usize, problems: Vec<Vec<f64>>) -> Result<Vec<Trial>, String> {
    let bar = indicatif::ProgressBar::new(problems.len() as u64);
    let trials = problems
        .iter()
        .map(|costs| {
            bar.inc(1);
            solve(robots, costs)
        })
        .collect();
    bar.finish_and_clear();
    trials
}

fn write_csv(trials: &[Trial], path: &Path) -> Result<(), String> {
    let mut csv = Csv::new(&["robots", "tasks", "method", "makespan_s", "micros"]);
    for t in trials {
        let methods = [
            ("least_workload", Some(t.lpt)),
            ("exact", Some(t.exact)),
            ("brute_force", t.brute),
        ];
        for (name, solved) in methods {
            if let Some(s) = solved {
                csv.row(&[
                    t.robots.to_string(),
                    t.tasks.to_string(),
                    name.into(),
                    format!("{:.6}", s.makespan),
                    format!("{:.3}", s.micros),
                ]);
            }
        }
    }
    csv.save(path)
}

/// Per group (task count for Fig. 6, robot count for Fig. 7): the rows of the report.
struct Group {
    key: usize,
    trials: Vec<Trial>,
}

fn groups(trials: &[Trial], key: fn(&Trial) -> usize) -> Vec<Group> {
    let mut keys: Vec<usize> = trials.iter().map(key).collect();
    keys.sort_unstable();
    keys.dedup();
    keys.into_iter()
        .map(|k| Group {
            key: k,
            trials: trials.iter().filter(|t| key(t) == k).cloned().collect(),
        })
        .collect()
}

impl Group {
    fn mean_of(&self, f: impl Fn(&Trial) -> Option<f64>) -> Option<f64> {
        let values: Vec<f64> = self.trials.iter().filter_map(f).collect();
        (!values.is_empty()).then(|| mean(&values))
    }

    fn gaps(&self) -> Vec<f64> {
        self.trials
            .iter()
            .map(|t| {
                if t.exact.makespan > 0.0 {
                    (t.lpt.makespan / t.exact.makespan - 1.0) * 100.0
                } else {
                    0.0
                }
            })
            .collect()
    }

    fn row(&self) -> Vec<String> {
        let gaps = self.gaps();
        let brute_runs = self.trials.iter().filter(|t| t.brute.is_some()).count();
        let show =
            |v: Option<f64>, digits: usize| v.map_or("—".into(), |v| format!("{v:.digits$}"));
        vec![
            self.key.to_string(),
            self.trials.len().to_string(),
            show(self.mean_of(|t| Some(t.lpt.makespan)), 2),
            show(self.mean_of(|t| Some(t.exact.makespan)), 2),
            show(self.mean_of(|t| t.brute.map(|b| b.makespan)), 2),
            format!("{:.2} %", mean(&gaps)),
            format!("{:.2} %", gaps.iter().copied().fold(0.0, f64::max)),
            show(self.mean_of(|t| Some(t.lpt.micros)), 2),
            show(self.mean_of(|t| Some(t.exact.micros)), 1),
            show(self.mean_of(|t| t.brute.map(|b| b.micros)), 1),
            format!("{brute_runs} / {}", self.trials.len()),
        ]
    }
}

const HEADER: [&str; 11] = [
    "",
    "trials",
    "LW makespan (s)",
    "exact makespan (s)",
    "BF makespan (s)",
    "LW mean gap",
    "LW largest gap",
    "LW time (µs)",
    "exact time (µs)",
    "BF time (µs)",
    "BF ran",
];

fn plots(out: &Path, name: &str, x_label: &str, groups: &[Group]) -> Result<(), String> {
    let series = |label: &str, f: &dyn Fn(&Group) -> Option<f64>| {
        (
            label.to_owned(),
            groups
                .iter()
                .filter_map(|g| f(g).map(|v| (g.key as f64, v)))
                .collect::<Vec<_>>(),
        )
    };
    plot::save(
        &out.join(format!("{name}a")),
        &LinePlot {
            title: format!("({name}a) mean team completion time"),
            x_label: x_label.into(),
            y_label: "mean makespan (s)".into(),
            log_y: false,
            log_x: false,
            series: vec![
                series("Least Workload", &|g| g.mean_of(|t| Some(t.lpt.makespan))),
                series("Brute Force", &|g| {
                    g.mean_of(|t| t.brute.map(|b| b.makespan))
                }),
                series("exact", &|g| g.mean_of(|t| Some(t.exact.makespan))),
            ],
        },
    )?;
    plot::save(
        &out.join(format!("{name}b")),
        &LinePlot {
            title: format!("({name}b) mean computation time (log scale)"),
            x_label: x_label.into(),
            y_label: "mean time (µs)".into(),
            log_y: true,
            log_x: false,
            series: vec![
                series("Least Workload", &|g| g.mean_of(|t| Some(t.lpt.micros))),
                series("Brute Force", &|g| g.mean_of(|t| t.brute.map(|b| b.micros))),
                series("exact", &|g| g.mean_of(|t| Some(t.exact.micros))),
            ],
        },
    )
}

/// Writes `name`.csv, `name`a/b.png/svg and `name`.md.
fn write_all(
    out: &Path,
    name: &str,
    title: &str,
    key_label: &str,
    trials: &[Trial],
    key: fn(&Trial) -> usize,
) -> Result<(), String> {
    let out = output::prepare(out)?;
    write_csv(trials, &out.join(format!("{name}.csv")))?;
    let groups = groups(trials, key);
    plots(&out, name, key_label, &groups)?;
    let mut header = HEADER;
    header[0] = key_label;
    let rows: Vec<Vec<String>> = groups.iter().map(Group::row).collect();
    let all_gaps: Vec<f64> = groups.iter().flat_map(Group::gaps).collect();
    let within = all_gaps.iter().filter(|g| **g <= 2.5).count();
    let text = format!(
        "# {title}\n\n`{}`\n\nCosts uniform in (0, 100) s. Gaps are Least Workload's makespan over the optimum (exact; brute force agrees wherever it ran). The BF columns average over the trials brute force ran (see the last column), so where it skipped the largest problems its mean makespan is lower than exact's. Over all {} trials the mean gap is {:.2} %, and {} trials ({:.0} %) are within 2.5 %.\n\n{}\n![{name}a]({name}a.png)\n![{name}b]({name}b.png)\n",
        output::command_line(),
        all_gaps.len(),
        mean(&all_gaps),
        within,
        100.0 * within as f64 / all_gaps.len().max(1) as f64,
        markdown_table(&header, &rows),
    );
    output::write(&out.join(format!("{name}.md")), &text)?;
    eprintln!("{name}: {} trials; wrote {}", trials.len(), out.display());
    Ok(())
}

pub fn run_fig6(trials: usize, seed: u64, out: &Path) -> Result<(), String> {
    let all = fig6_trials(trials, seed)?;
    write_all(
        out,
        "fig6",
        "Fig. 6: Least Workload against Brute Force, 2 robots",
        "tasks",
        &all,
        |t| t.tasks,
    )
}

pub fn run_fig7(trials: usize, seed: u64, out: &Path) -> Result<(), String> {
    let all = fig7_trials(trials, seed)?;
    write_all(
        out,
        "fig7",
        "Fig. 7: Least Workload against Brute Force, 2–5 robots",
        "robots",
        &all,
        |t| t.robots,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig6_has_every_task_count_and_optima_agree() {
        let trials = fig6_trials(2, 1).unwrap();
        assert_eq!(trials.len(), 30);
        for t in &trials {
            let brute = t
                .brute
                .expect("2 robots and ≤ 15 tasks are within the limit");
            assert!((brute.makespan - t.exact.makespan).abs() < 1e-9);
            assert!(t.lpt.makespan >= t.exact.makespan - 1e-9);
        }
    }

    #[test]
    fn fig7_task_counts_stay_within_five_to_fifteen() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let counts: Vec<usize> = (0..500).map(|_| fig7_tasks(&mut rng)).collect();
        assert!(counts.iter().all(|n| (5..=15).contains(n)));
        let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
        assert!((mean - 10.0).abs() < 0.5, "{mean}");
    }
}
