//! Latency profiling across a team's processes: a profiled lockstep team leaves a trace
//! with spans from every process and a latency table whose counts are the episode's
//! messages; `forage-lab latency` measures the raw floor and the team in one run. No
//! timing is asserted: only what was recorded, and that percentiles are in order.

use std::path::{Path, PathBuf};

use serde_json::Value;
use telemetry::profile::{self, Report};
use thinkalike::harness::{binaries, unique_namespace, Team};

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(unique_namespace(test));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn assert_percentiles_in_order(report: &Report) {
    for s in &report.stages {
        assert!(s.count > 0, "{s:?}");
        assert!(
            s.p50_us <= s.p90_us
                && s.p90_us <= s.p99_us
                && s.p99_us <= s.p999_us
                && s.p999_us <= s.max_us,
            "{s:?}"
        );
    }
}

fn trace_events(dir: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(dir.join("trace.json")).unwrap();
    let trace: Value = serde_json::from_str(&text).unwrap();
    trace["traceEvents"].as_array().unwrap().clone()
}

/// The parts' records of `stage` as (start, end) ns, over every part whose label starts
/// with `label`.
fn records(dir: &Path, label: &str, stage: &str) -> Vec<(u64, u64)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir.join(profile::PARTS_DIR)).unwrap() {
        let part = profile::Part::read(&entry.unwrap().path()).unwrap();
        if !part.label.starts_with(label) {
            continue;
        }
        for span in &part.spans {
            if part.names[span.name as usize] == stage {
                found.push((span.start_ns, span.start_ns + span.duration_ns));
            }
        }
    }
    found.sort_unstable();
    found
}

/// One clock across processes: a robot's sensation flight starts at the world's stamp
/// (`CLOCK_MONOTONIC`, read while it publishes), and the world's publish spans were
/// read on its span clock (the time-stamp counter, converted when the part was taken).
/// Every stamp lies in a publish span, give or take 20 µs for the conversion's anchors on
/// a loaded machine; a wrong conversion is off by milliseconds or more.
fn assert_stamps_lie_in_the_world_s_publish_spans(dir: &Path) {
    const SLACK_NS: u64 = 20_000;
    let publishes = records(dir, "world-server", "publish");
    let stamps = records(dir, "robot", "sensation");
    assert!(!publishes.is_empty() && !stamps.is_empty());
    for &(stamp, _) in &stamps {
        let before = publishes.partition_point(|&(start, _)| start <= stamp + SLACK_NS);
        let inside = publishes[..before]
            .iter()
            .rev()
            .take(2)
            .any(|&(start, end)| start <= stamp + SLACK_NS && stamp <= end + SLACK_NS);
        assert!(
            inside,
            "stamp {stamp} ns is in no publish span of the world"
        );
    }
}

#[test]
fn a_profiled_lockstep_team_traces_every_process_and_counts_every_message() {
    let dir = scratch("profiled");
    let dir_arg = dir.to_str().unwrap();
    let world = ["--team-size", "3", "--seed", "21", "--profile", dir_arg];
    let mut team = Team::start_with("profiled", &world, &[0, 1, 2], &["--profile", dir_arg]);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    let exits = team.wait_all_robots();
    assert!(
        exits.iter().all(|s| s.is_some_and(|s| s.success())),
        "{exits:?}"
    );
    assert!(team.shutdown().is_empty(), "no shared memory left");
    assert_eq!(summary["invalid_messages"], 0, "every message counts");
    let ticks = summary["ticks"].as_u64().unwrap();
    assert!(ticks > 100);

    let report = profile::merge(&dir).unwrap();
    let labels: Vec<&str> = report.processes.iter().map(|p| p.0.as_str()).collect();
    assert_eq!(labels, ["world-server", "robot 0", "robot 1", "robot 2"]);
    let count = |stage: &str| report.stage(stage).map_or(0, |s| s.count);
    // Lockstep: every robot takes every tick's sensation once and answers it once.
    assert_eq!(count("sensation"), ticks * 3);
    assert_eq!(count("command"), ticks * 3);
    assert_eq!(count("decide"), ticks * 3);
    // The first tick's reaction is the robots' start-up, and is left out.
    assert_eq!(count("tick"), ticks - 1);
    assert_eq!(count("step"), ticks);
    assert_eq!(count("physics"), ticks);
    assert!(count("plan") >= 3, "every brain planned at least once");
    assert!(count("np") >= 3 && count("dp") >= 3);
    assert_percentiles_in_order(&report);

    // The trace: a named track per process, and spans on each.
    let events = trace_events(&dir);
    for (label, pid, spans) in &report.processes {
        assert!(*spans > 0, "{label}");
        let named = events.iter().any(|e| {
            e["name"] == "process_name" && e["pid"] == *pid && e["args"]["name"] == *label
        });
        assert!(named, "{label} has its track");
        let spans_in_trace = events
            .iter()
            .filter(|e| e["pid"] == *pid && e["ph"] == "X")
            .count();
        assert!(spans_in_trace > 0, "{label} has spans in the trace");
    }
    assert_stamps_lie_in_the_world_s_publish_spans(&dir);
    let csv = std::fs::read_to_string(dir.join("latency.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("stage,count,p50_us,p90_us,p99_us,p999_us,max_us")
    );
    for stage in ["sensation", "command", "tick", "plan", "decide"] {
        assert!(
            lines.clone().any(|l| l.starts_with(&format!("{stage},"))),
            "{stage} in {csv}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `forage-lab latency` with a team of 2 robots, one repeat, `args` and `--out dir`,
/// and returns the JSON line it prints.
fn latency_line(dir: &Path, args: &[&str]) -> Value {
    let forage_lab = binaries().world_server.with_file_name("forage-lab");
    let output = std::process::Command::new(&forage_lab)
        .args(["latency", "--robots", "2", "--repeats", "1"])
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn forage_lab_latency_measures_the_raw_floor_and_the_team_in_one_run() {
    let dir = scratch("latency");
    let line = latency_line(&dir, &["--ticks", "200"]);
    for key in [
        "sensation_p99_us",
        "raw_p99_us",
        "ratio_p99",
        "ticks_per_s",
        "raw_round_trip_p50_us",
        "ticks_per_s_unprofiled",
        "crossing_us_per_tick",
        "raw_team_p99_us",
        "ratio_p99_team",
        "profiling_overhead_pct_by_turns",
        "profiling_us_per_message_by_turns",
    ] {
        assert!(
            line[key].as_f64().is_some_and(f64::is_finite),
            "{key}: {line}"
        );
    }
    for file in ["trace.json", "latency.csv", "latency.md", "latency.json"] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let report = profile::merge(&dir.join("repeat-1")).unwrap();
    let count = |stage: &str| report.stage(stage).map_or(0, |s| s.count);
    assert_eq!(count("raw"), 200, "one flight per exchange");
    assert_eq!(count("raw_round_trip"), 200);
    assert_eq!(count("raw_event"), 200);
    assert_eq!(
        count("raw_team"),
        2 * 200,
        "the team's floor: one flight per echo"
    );
    assert_eq!(
        count("raw_team_round_trip"),
        200,
        "one per round, the last answer"
    );
    let ticks = line["ticks"].as_u64().unwrap();
    assert_eq!(count("sensation"), ticks * 2);
    assert_percentiles_in_order(&report);
    let probes = report
        .processes
        .iter()
        .filter(|p| p.0.starts_with("raw "))
        .count();
    assert_eq!(
        probes, 7,
        "two probe pairs (the team's wake-up, and events alone), and the team's floor: a \
         ping and an echo per robot"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--spin-us 0`: the team is woken by events alone, and so are its raw floor (the pair)
/// and its team floor; the pair that looks before it sleeps is not run.
#[test]
fn forage_lab_latency_woken_by_events_alone_divides_by_the_event_pair() {
    let dir = scratch("latency-events");
    let line = latency_line(
        &dir,
        &["--ticks", "100", "--policy", "greedy", "--spin-us", "0"],
    );
    assert_eq!(line["spin_us"], 0, "{line}");
    let raw = line["raw_p99_us"].as_f64().unwrap();
    assert!(raw.is_finite() && raw > 0.0, "{line}");
    assert_eq!(line["raw_event_p99_us"].as_f64(), Some(raw), "{line}");
    assert!(
        line["raw_team_p99_us"].as_f64().is_some_and(f64::is_finite),
        "{line}"
    );
    let report = profile::merge(&dir.join("repeat-1")).unwrap();
    let count = |stage: &str| report.stage(stage).map_or(0, |s| s.count);
    assert_eq!(count("raw_event"), 100);
    assert_eq!(count("raw"), 0, "no pair that looks before it sleeps");
    assert_eq!(
        count("raw_team"),
        2 * 100,
        "the team's floor: one flight per echo"
    );
    assert_eq!(count("sensation"), line["ticks"].as_u64().unwrap() * 2);
    let _ = std::fs::remove_dir_all(&dir);
}
