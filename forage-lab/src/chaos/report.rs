//! A chaos campaign's reports: chaos.csv (a row per episode), chaos.json (the JSON line)
//! and chaos.md, with detection and recovery percentiles.

use std::path::Path;

use super::plan::{Chaos, Outcome, Row};
use crate::output::{self, markdown_table, Csv};
use crate::stats::finite_quantile;

pub(super) fn summarize(chaos: &Chaos, rows: &[Row]) -> Outcome {
    let detect: Vec<f64> = rows.iter().filter_map(|r| r.detect_ms).collect();
    let recover: Vec<f64> = rows.iter().filter_map(|r| r.recover_ms).collect();
    let completed: Vec<f64> = rows
        .iter()
        .filter(|r| r.completed)
        .map(|r| r.completion_s)
        .collect();
    Outcome {
        fault: chaos.fault.clone(),
        episodes: rows.len(),
        completed: completed.len(),
        objects_lost: rows.iter().map(|r| r.objects_lost).sum(),
        objects_duplicated: rows.iter().map(|r| r.objects_duplicated).sum(),
        deaths: rows.iter().map(|r| r.deaths).sum(),
        rejoins: rows.iter().map(|r| r.rejoins).sum(),
        leftover_files: rows.iter().map(|r| r.leftover_files).sum(),
        restarts: rows.iter().map(|r| r.restarts).sum(),
        rejoined_and_worked: rows
            .iter()
            .filter(|r| r.rejoined_and_worked == Some(true))
            .count(),
        detect_ms_p50: finite_quantile(detect.iter().copied(), 0.5),
        detect_ms_p99: finite_quantile(detect.iter().copied(), 0.99),
        recover_ms_p50: finite_quantile(recover.iter().copied(), 0.5),
        recover_ms_p99: finite_quantile(recover.iter().copied(), 0.99),
        completion_s_mean: crate::stats::mean(&completed),
    }
}

const COLUMNS: &[&str] = &[
    "seed",
    "fault",
    "tick",
    "completed",
    "objects_total",
    "objects_deposited",
    "objects_lost",
    "objects_duplicated",
    "deaths",
    "restarts",
    "detect_ms",
    "recover_ms",
    "completion_s",
    "rejoins",
    "rejoined_and_worked",
    "leftover_files",
];

fn fields(row: &Row) -> Vec<String> {
    let ms = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.1}"));
    vec![
        row.seed.to_string(),
        row.fault.clone(),
        row.tick.to_string(),
        row.completed.to_string(),
        row.objects_total.to_string(),
        row.objects_deposited.to_string(),
        row.objects_lost.to_string(),
        row.objects_duplicated.to_string(),
        row.deaths.to_string(),
        row.restarts.to_string(),
        ms(row.detect_ms),
        ms(row.recover_ms),
        format!("{:.2}", row.completion_s),
        row.rejoins.to_string(),
        row.rejoined_and_worked
            .map_or(String::new(), |w| w.to_string()),
    ]
}

pub(super) fn write_reports(
    chaos: &Chaos,
    rows: &[Row],
    outcome: &Outcome,
    out: &Path,
) -> Result<(), String> {
    let mut csv = Csv::new(COLUMNS);
    for row in rows {
        csv.row(&fields(row));
    }
    csv.save(&out.join("chaos.csv"))?;
    let json = serde_json::to_string(outcome).map_err(|e| e.to_string())?;
    output::write(&out.join("chaos.json"), &(json + "\n"))?;
    let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
    let clock = chaos
        .speedup
        .map_or("lockstep".to_owned(), |s| format!("realtime x{s}"));
    let summary = markdown_table(
        &[
            "fault",
            "episodes",
            "completed",
            "lost",
            "duplicated",
            "deaths",
            "restarts",
            "rejoined and worked",
            "detect p50 / p99 ms",
            "recover p50 / p99 ms",
            "completion (mean, s)",
        ],
        &[vec![
            outcome.fault.clone(),
            outcome.episodes.to_string(),
            outcome.completed.to_string(),
            outcome.objects_lost.to_string(),
            outcome.objects_duplicated.to_string(),
            outcome.deaths.to_string(),
            outcome.restarts.to_string(),
            outcome.rejoined_and_worked.to_string(),
            format!(
                "{} / {}",
                ms(outcome.detect_ms_p50),
                ms(outcome.detect_ms_p99)
            ),
            format!(
                "{} / {}",
                ms(outcome.recover_ms_p50),
                ms(outcome.recover_ms_p99)
            ),
            format!("{:.2}", outcome.completion_s_mean),
        ]],
    );
    let rows_table = markdown_table(COLUMNS, &rows.iter().map(fields).collect::<Vec<_>>());
    let text = format!(
        "# Chaos: {fault}\n\n{episodes} episodes of {robots} robots ({policy}, {clock}), seed \
         {seed}, --respawn {respawn}, link-fault rate {rate}, stop {stop} ms, lockstep \
         timeout {timeout} s.\n\n{summary}\n## Episodes\n\n{rows_table}",
        fault = chaos.fault,
        episodes = rows.len(),
        robots = chaos.field.robots.len(),
        policy = chaos.policy,
        seed = chaos.seed,
        respawn = chaos.respawn,
        rate = chaos.rate,
        stop = chaos.stop_ms,
        timeout = chaos.lockstep_timeout_s,
    );
    output::write(&out.join("chaos.md"), &text)
}
