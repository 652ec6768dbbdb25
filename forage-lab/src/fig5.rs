//! `forage-lab fig5`: the paper's Fig. 5 — team completion time of HoSr, HeFr and HeRe
//! (and the greedy baseline) on the same random layouts of 12–24 objects.
//!
//! Every layout is run by every team (paired by layout): in-process physics episodes,
//! one brain per robot. The layout seed, and the team's brain seed, come from the
//! experiment seed and the layout number, so every row of the CSV can be re-run alone
//! with `forage-lab episode`.

use std::fmt::Write as _;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world_server::scenario::ScenarioSpec;

use crate::episode::{self, RobotConfig};
use crate::output::{self, markdown_table, Csv};
use crate::plot::{self, BoxPlot};
use crate::stats::{describe, signed_rank};
use crate::teams::Team;
use robot_agent::policy::Activity;

/// What `fig5` is asked to run.
#[derive(Debug, Clone)]
pub struct Fig5 {
    pub trials: usize,
    pub seed: u64,
    pub objects: (usize, usize),
    pub budget: u32,
    pub jobs: usize,
    pub field: ScenarioSpec,
}

/// One layout: its number, object count and episode seed.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    pub index: usize,
    pub objects: usize,
    pub seed: u64,
}

/// The layouts of an experiment seed: reproducible, and the same for every team.
pub fn layouts(seed: u64, trials: usize, objects: (usize, usize)) -> Vec<Layout> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..trials)
        .map(|index| Layout {
            index,
            objects: rng.gen_range(objects.0..=objects.1),
            seed: rng.gen(),
        })
        .collect()
}

/// The scenario of `team` on `layout`: the field, the layout's object count, the team.
pub fn scenario_for(field: &ScenarioSpec, team: Team, layout: &Layout) -> ScenarioSpec {
    let mut spec = team.apply(field);
    spec.objects.count = Some(layout.objects);
    spec.objects.positions = None;
    spec.objects.seed = None; // drawn from the episode seed
    spec
}

/// Checks the scenario of every (team, layout) as a scenario file is checked: the
/// experiments change the team and the object count after the field was loaded, and a
/// field too small for the objects, say, must be refused before anything runs.
pub fn check_scenarios<'a>(
    field: &ScenarioSpec,
    jobs: impl IntoIterator<Item = (Team, &'a Layout)>,
) -> Result<(), String> {
    let mut checked = std::collections::HashSet::new();
    for (team, layout) in jobs {
        if checked.insert((team, layout.objects)) {
            scenario_for(field, team, layout)
                .check()
                .map_err(|e| format!("{} with {} objects: {e}", team.label(), layout.objects))?;
        }
    }
    Ok(())
}

/// The robots of `team` on `layout`.
pub fn robots_for(team: Team, layout: &Layout, budget: u32) -> RobotConfig {
    RobotConfig {
        policy: team.policy().into(),
        budget,
        brain_seed: layout.seed,
        ..RobotConfig::default()
    }
}

/// One row of fig5.csv.
#[derive(Debug, Clone)]
pub struct Row {
    pub layout: Layout,
    pub team: Team,
    /// The first plan's own prediction of the completion time (brain teams only).
    pub predicted_s: Option<f64>,
    pub completion_s: f64,
    pub completed: bool,
    pub deposited: usize,
    pub relearns: f64,
    pub conflicts: u64,
    pub orphanings: u64,
    pub wall_s: f64,
    /// Robot-seconds the team spent on each of `Activity::ALL`.
    pub activity_s: [f64; Activity::ALL.len()],
}

pub fn run_rows(fig: &Fig5) -> Result<Vec<Row>, String> {
    let jobs: Vec<(Layout, Team)> = layouts(fig.seed, fig.trials, fig.objects)
        .into_iter()
        .flat_map(|l| Team::ALL.map(|t| (l, t)))
        .collect();
    check_scenarios(&fig.field, jobs.iter().map(|(l, t)| (*t, l)))?;
    crate::parallel::run_all(&jobs, fig.jobs, "fig5", |(layout, team)| {
        let spec = scenario_for(&fig.field, *team, layout);
        let predicted_s = (*team != Team::Greedy).then(|| {
            crate::plan::predicted_completion_s(spec.build(layout.seed), layout.seed, fig.budget)
        });
        let report = episode::run(
            spec.build(layout.seed),
            &robots_for(*team, layout, fig.budget),
        )?;
        Ok(Row {
            layout: *layout,
            team: *team,
            predicted_s,
            completion_s: report.summary.sim_time_s,
            completed: report.summary.completed,
            deposited: report.summary.objects_deposited,
            relearns: report.conduct.mean_relearns(),
            conflicts: report.conduct.conflicts,
            orphanings: report.conduct.orphanings,
            wall_s: report.summary.wall_time_s,
            activity_s: report.conduct.team_time_use(),
        })
    })
}

/// Runs the experiment and writes fig5.csv, fig5.png/svg and fig5.md into `out`.
pub fn run(fig: &Fig5, out: &Path) -> Result<(), String> {
    let out = output::prepare(out)?;
    let started = std::time::Instant::now();
    let rows = run_rows(fig)?;
    let wall = started.elapsed().as_secs_f64();
    let activity_columns: Vec<String> = Activity::ALL
        .iter()
        .map(|a| format!("{}_s", a.label()))
        .collect();
    let mut columns = vec![
        "layout",
        "objects",
        "team",
        "completion_s",
        "completed",
        "predicted_s",
        "deposited",
        "layout_seed",
        "relearns",
        "conflicts",
        "orphanings",
        "wall_s",
    ];
    columns.extend(activity_columns.iter().map(String::as_str));
    let mut csv = Csv::new(&columns);
    for r in &rows {
        let mut fields = vec![
            r.layout.index.to_string(),
            r.layout.objects.to_string(),
            r.team.label().into(),
            format!("{:.2}", r.completion_s),
            r.completed.to_string(),
            r.predicted_s.map_or(String::new(), |p| format!("{p:.2}")),
            r.deposited.to_string(),
            r.layout.seed.to_string(),
            format!("{:.2}", r.relearns),
            r.conflicts.to_string(),
            r.orphanings.to_string(),
            format!("{:.3}", r.wall_s),
        ];
        fields.extend(r.activity_s.iter().map(|s| format!("{s:.1}")));
        csv.row(&fields);
    }
    csv.save(&out.join("fig5.csv"))?;
    let groups: Vec<(String, Vec<f64>)> = Team::ALL
        .iter()
        .map(|&t| (t.label().to_owned(), completion_of(&rows, t)))
        .collect();
    plot::save(
        &out.join("fig5"),
        &BoxPlot {
            title: format!(
                "Team completion time, {} layouts of {}–{} objects",
                fig.trials, fig.objects.0, fig.objects.1
            ),
            y_label: "team completion time (s, simulated)".into(),
            groups,
        },
    )?;
    output::write(&out.join("fig5.md"), &report(fig, &rows, wall))?;
    eprintln!(
        "fig5: {} episodes in {wall:.1} s; wrote {}",
        rows.len(),
        out.display()
    );
    Ok(())
}

fn completion_of(rows: &[Row], team: Team) -> Vec<f64> {
    rows.iter()
        .filter(|r| r.team == team)
        .map(|r| r.completion_s)
        .collect()
}

/// The Markdown report: per-team statistics and paired tests.
pub fn report(fig: &Fig5, rows: &[Row], wall_s: f64) -> String {
    let mut text = format!(
        "# Fig. 5: team completion time by team configuration\n\n`{}`\n\n{} layouts of {}–{} objects, every team on every layout; learning budget {} episodes; {} episodes in {:.1} s of wall time on {} threads.\n\n",
        output::command_line(), fig.trials, fig.objects.0, fig.objects.1, fig.budget, rows.len(), wall_s, fig.jobs
    );
    let table: Vec<Vec<String>> = Team::ALL
        .iter()
        .map(|&team| {
            let values = completion_of(rows, team);
            let d = describe(&values);
            let done = rows
                .iter()
                .filter(|r| r.team == team && r.completed)
                .count();
            let relearns: Vec<f64> = rows
                .iter()
                .filter(|r| r.team == team)
                .map(|r| r.relearns)
                .collect();
            let predicted: Vec<f64> = rows
                .iter()
                .filter(|r| r.team == team)
                .filter_map(|r| r.predicted_s)
                .collect();
            vec![
                team.label().into(),
                format!("{done} / {}", d.n),
                format!("{:.1}", d.mean),
                format!("{:.1}", d.median),
                format!("{:.1}", d.q1),
                format!("{:.1}", d.q3),
                format!("{:.1}", crate::stats::mean(&relearns)),
                if predicted.is_empty() {
                    "—".into()
                } else {
                    format!("{:.1}", crate::stats::mean(&predicted))
                },
            ]
        })
        .collect();
    text += &markdown_table(
        &[
            "team",
            "completed",
            "mean (s)",
            "median (s)",
            "Q1 (s)",
            "Q3 (s)",
            "relearns per robot",
            "first plan's prediction, mean (s)",
        ],
        &table,
    );
    text += "\nTimes are simulated seconds; an episode that hit the time limit counts with its limit.\n\n## Paired comparisons (Wilcoxon signed-rank, by layout)\n\n";
    let pairs = [
        (Team::HeRe, Team::HeFr),
        (Team::HeFr, Team::HoSr),
        (Team::HeRe, Team::HoSr),
        (Team::HeRe, Team::Greedy),
    ];
    let tests: Vec<Vec<String>> = pairs
        .iter()
        .map(|&(a, b)| {
            let (x, y) = (completion_of(rows, a), completion_of(rows, b));
            let t = signed_rank(&x, &y);
            let faster = x.iter().zip(&y).filter(|(p, q)| p < q).count();
            let diff = crate::stats::mean(&x) - crate::stats::mean(&y);
            vec![
                format!("{} − {}", a.label(), b.label()),
                format!("{diff:+.1} s"),
                format!("{faster} / {}", x.len()),
                format!("{:.2}", t.z),
                format!("{:.2e}", t.p),
            ]
        })
        .collect();
    text += &markdown_table(
        &[
            "pair",
            "mean difference",
            "first faster",
            "z",
            "p (two-sided)",
        ],
        &tests,
    );
    text += &time_use(rows);
    let _ = writeln!(text, "\n![fig5](fig5.png)");
    text
}

/// Where the robots' time goes, per team: mean robot-seconds per episode.
fn time_use(rows: &[Row]) -> String {
    let table: Vec<Vec<String>> = Team::ALL
        .iter()
        .map(|&team| {
            let mine: Vec<&Row> = rows.iter().filter(|r| r.team == team).collect();
            let n = mine.len().max(1) as f64;
            let mut row = vec![team.label().to_owned()];
            row.extend((0..Activity::ALL.len()).map(|a| {
                format!(
                    "{:.1}",
                    mine.iter().map(|r| r.activity_s[a]).sum::<f64>() / n
                )
            }));
            row
        })
        .collect();
    let mut header = vec!["team"];
    header.extend(Activity::ALL.iter().map(|a| a.label()));
    format!(
        "\n## Where the time goes\n\nMean robot-seconds per episode, summed over the team's \
         robots (a robot carrying objects counts as delivering).\n\n{}",
        markdown_table(&header, &table)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_reproducible_and_within_the_range() {
        let a = layouts(5, 20, (12, 24));
        let b = layouts(5, 20, (12, 24));
        assert!(a
            .iter()
            .zip(&b)
            .all(|(x, y)| x.seed == y.seed && x.objects == y.objects));
        assert!(a.iter().all(|l| (12..=24).contains(&l.objects)));
    }

    #[test]
    fn every_team_sees_the_same_objects_on_a_layout() {
        let field = crate::teams::default_field();
        let layout = layouts(1, 1, (12, 24))[0];
        let objects: Vec<_> = Team::ALL
            .iter()
            .map(|&t| scenario_for(&field, t, &layout).build(layout.seed).objects)
            .collect();
        assert!(objects.windows(2).all(|w| w[0] == w[1]));
        assert_eq!(objects[0].len(), layout.objects);
    }
}
