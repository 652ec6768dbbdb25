//! The noise study's files: `noise.csv` (one row per episode), `noise.md` (per level and
//! mode, with the in-process/process comparison) and the plots (per noise kind: completion
//! time, plan disagreement and team bytes, one line per mode; σ on a log axis).

use std::path::Path;

use super::{levels, Comparison, Level, Mode, NoiseStudy, Outcome};
use crate::output::{self, markdown_table, Csv};
use crate::plot::{self, LinePlot};
use crate::stats::mean;

/// What one (level, mode) averaged over its layouts.
struct Stats {
    level: Level,
    mode: Mode,
    completion: f64,
    completed: usize,
    disagreement: f64,
    conflicts: f64,
    orphanings: f64,
    relearns: f64,
    bytes: f64,
}

fn stats(level: Level, mode: Mode, outcomes: &[Outcome]) -> Stats {
    let of: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.level == level && o.mode == mode)
        .collect();
    let m = |f: &dyn Fn(&Outcome) -> f64| mean(&of.iter().map(|o| f(o)).collect::<Vec<_>>());
    Stats {
        level,
        mode,
        completion: m(&|o| o.completion_s),
        completed: of.iter().filter(|o| o.completed).count(),
        disagreement: m(&|o| o.disagreement * 100.0),
        conflicts: m(&|o| o.conflicts as f64),
        orphanings: m(&|o| o.orphanings as f64),
        relearns: m(&|o| o.relearns),
        bytes: m(&|o| o.team_bytes_per_robot),
    }
}

const KINDS: [(&str, &str, bool); 5] = [
    ("sigma", "object position noise σ (m)", true),
    ("robot-sigma", "robot position noise σ (m)", true),
    ("role", "role misread probability", false),
    ("miss", "missed-detection probability", false),
    ("combined", "combined noise, object σ (m)", true),
];

pub(super) fn write(
    study: &NoiseStudy,
    outcomes: &[Outcome],
    comparisons: &[Comparison],
    wall: f64,
    out: &Path,
) -> Result<(), String> {
    write_csv(outcomes, &out.join("noise.csv"))?;
    let all: Vec<Stats> = levels(study)
        .into_iter()
        .flat_map(|level| study.modes.iter().map(move |&mode| (level, mode)))
        .map(|(level, mode)| stats(level, mode, outcomes))
        .collect();
    for (kind, axis, log_x) in KINDS {
        plot_kind(&all, study, kind, axis, log_x, out)?;
    }
    output::write(
        &out.join("noise.md"),
        &markdown(study, &all, comparisons, wall),
    )
}

fn write_csv(outcomes: &[Outcome], path: &Path) -> Result<(), String> {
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
        "mode",
        "team_bytes_per_robot",
    ]);
    for o in outcomes {
        csv.row(&[
            o.level.kind.into(),
            o.level.label(),
            o.layout.index.to_string(),
            format!("{:.2}", o.completion_s),
            o.completed.to_string(),
            format!("{:.4}", o.disagreement),
            o.plan_events.to_string(),
            o.conflicts.to_string(),
            o.orphanings.to_string(),
            format!("{:.2}", o.relearns),
            o.mode.label().into(),
            format!("{:.1}", o.team_bytes_per_robot),
        ]);
    }
    csv.save(path)
}

/// The three plots of one noise kind, if the study has levels of it. On a log axis the
/// noise-free level has no place: it is left out (the report's table has it).
fn plot_kind(
    all: &[Stats],
    study: &NoiseStudy,
    kind: &str,
    axis: &str,
    log_x: bool,
    out: &Path,
) -> Result<(), String> {
    let plotted = |s: &&Stats| s.level.kind == kind && (!log_x || s.level.value > 0.0);
    if !all.iter().any(|s| plotted(&s)) {
        return Ok(());
    }
    let series = |f: &dyn Fn(&Stats) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        study
            .modes
            .iter()
            .map(|&mode| {
                let points = all
                    .iter()
                    .filter(plotted)
                    .filter(|s| s.mode == mode)
                    .map(|s| (s.level.value, f(s)))
                    .collect();
                (mode.label().to_owned(), points)
            })
            .collect()
    };
    for (name, y_label, log_y, f) in [
        (
            "time",
            "mean completion time (s)",
            false,
            &(|s: &Stats| s.completion) as &dyn Fn(&Stats) -> f64,
        ),
        (
            "conduct",
            "plan disagreement (% of plan events)",
            false,
            &|s: &Stats| s.disagreement,
        ),
        (
            "bytes",
            "team bytes per robot per episode",
            true,
            &|s: &Stats| s.bytes.max(1.0),
        ),
    ] {
        plot::save(
            &out.join(format!("noise_{kind}_{name}")),
            &LinePlot {
                title: format!("HeRe under {axis}"),
                x_label: axis.into(),
                y_label: y_label.into(),
                log_y,
                log_x,
                series: series(f),
            },
        )?;
    }
    Ok(())
}

/// The clean run's completion time in `mode`, if the study has it.
fn clean(all: &[Stats], mode: Mode) -> Option<f64> {
    all.iter()
        .find(|s| s.mode == mode && s.level.noise.is_off())
        .map(|s| s.completion)
}

fn markdown(study: &NoiseStudy, all: &[Stats], comparisons: &[Comparison], wall: f64) -> String {
    let cbba_bytes = |level: &Level| {
        all.iter()
            .find(|s| s.mode == Mode::Cbba && &s.level == level)
            .map(|s| s.bytes)
    };
    let rows: Vec<Vec<String>> = all
        .iter()
        .map(|s| {
            let versus_clean = clean(all, s.mode).map_or("–".into(), |c| {
                format!("{:+.1} %", (s.completion / c - 1.0) * 100.0)
            });
            let versus_cbba = cbba_bytes(&s.level)
                .filter(|&b| b > 0.0)
                .map_or("–".into(), |b| format!("{:.3}", s.bytes / b));
            vec![
                s.level.kind.into(),
                s.level.label(),
                s.mode.label().into(),
                format!("{:.1}", s.completion),
                versus_clean,
                format!("{} / {}", s.completed, study.trials),
                format!("{:.1} %", s.disagreement),
                format!("{:.1}", s.conflicts),
                format!("{:.1}", s.orphanings),
                format!("{:.1}", s.relearns),
                format!("{:.0}", s.bytes),
                versus_cbba,
            ]
        })
        .collect();
    let mut text = format!(
        "# Think-alike under perception noise (HeRe)\n\n`{}`\n\n{} layouts per level and mode, learning budget {}, {:.1} s of wall time. A combined level is `σ/p/σ_robot/role`. *vs clean*: completion against the same mode without noise; *bytes vs cbba*: team bytes per robot against CBBA's at the same level.\n\n{}\n",
        output::command_line(),
        study.trials,
        study.budget,
        wall,
        markdown_table(
            &["noise", "level", "mode", "completion (s)", "vs clean", "completed", "plan disagreement", "conflicts", "orphanings", "relearnings per robot", "team bytes per robot", "bytes vs cbba"],
            &rows
        )
    );
    if !comparisons.is_empty() {
        text += "\n## In-process against real processes (lockstep)\n\n";
        text += &comparison_table(comparisons);
    }
    for (kind, _, _) in KINDS {
        if all.iter().any(|s| s.level.kind == kind) {
            for name in ["time", "conduct", "bytes"] {
                text += &format!("\n![noise_{kind}_{name}](noise_{kind}_{name}.png)");
            }
            text += "\n";
        }
    }
    text
}

fn comparison_table(comparisons: &[Comparison]) -> String {
    let rows: Vec<Vec<String>> = comparisons
        .iter()
        .map(|c| {
            let (a, b) = (&c.in_process, &c.processes);
            vec![
                format!("{} = {}", a.level.kind, a.level.label()),
                a.mode.label().into(),
                a.layout.index.to_string(),
                format!("{} / {}", a.ticks, b.ticks),
                format!("{} / {}", a.deposited, b.deposited),
                format!(
                    "{:.1} % / {:.1} %",
                    a.disagreement * 100.0,
                    b.disagreement * 100.0
                ),
                format!(
                    "{:.0} / {:.0}",
                    a.team_bytes_per_robot, b.team_bytes_per_robot
                ),
                format!("{} / {}", a.deaths, b.deaths),
                if c.agree() {
                    "identical".into()
                } else {
                    "DIFFERENT".into()
                },
            ]
        })
        .collect();
    markdown_table(
        &[
            "noise",
            "mode",
            "layout",
            "ticks (in-process / processes)",
            "deposited",
            "plan disagreement",
            "team bytes per robot",
            "deaths",
            "end state",
        ],
        &rows,
    )
}
