//! Merges the parts of a profile directory into the team's files: `trace.json` (Chrome
//! trace events, one track per process, on the shared clock), `latency.csv` and
//! `latency.md` (every stage's percentiles, the run's parameters, and in realtime the
//! robots' deadlines).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::Path;

use hdrhistogram::Histogram;
use serde_json::json;

use super::part::{Deadline, Part};
use super::process::PARTS_DIR;

/// The stages a team's profile has, in the order they are reported: (name, process,
/// what it measures). Any other span name is reported after them, by name.
pub const STAGES: &[(&str, &str, &str)] = &[
    ("sensation", "robot", "flight: the world's stamp of tick t → the robot takes the sensation of t"),
    ("command", "world", "flight: the robot's stamp → the world takes its command"),
    ("tick", "world", "reaction: the world publishes tick t → the last live robot's command for t is in (not the first tick: start-up)"),
    ("decide", "robot", "the policy's decision for one tick (perceive included)"),
    ("perceive", "robot", "ES: the sensation as the robot perceives it (noise, memory)"),
    ("plan", "robot", "one plan on the planner's worker: NP, DP and rescheduling"),
    ("np", "robot", "NP: competitive learning of the entities"),
    ("dp", "robot", "DP: Q-learning over the hybrid state, then Least Workload"),
    ("send", "robot", "publishing the command and waking the world"),
    ("step", "world", "the referee's step: rules and physics"),
    ("rules", "world", "applying the commands' actions (pick, drop, switch)"),
    ("physics", "world", "the rapier2d step"),
    ("publish", "world", "publishing the sensation and waking the robots"),
    ("wait", "world", "lockstep: from the tick's publication to its last command (looking, then sleeping); realtime: until the clock's next tick"),
    ("raw", "probe", "raw iceoryx2 floor, the team's wake-up (look, then sleep): a Sensation's one-way flight"),
    ("raw_round_trip", "probe", "raw iceoryx2 floor, the team's wake-up: a Sensation there, a Command back"),
    ("raw_event", "probe", "raw iceoryx2 floor, woken by events alone: a Sensation's one-way flight"),
    ("raw_event_round_trip", "probe", "raw iceoryx2 floor, woken by events alone: a Sensation there, a Command back"),
    ("raw_team", "probe", "the team's floor: a ping and one echo per robot (as many processes as the team, no work), the team's wake-up: a Sensation's one-way flight"),
    ("raw_team_round_trip", "probe", "the team's floor: a Sensation to every echo, until the last one's Command is back"),
];

/// One stage's figures, µs.
#[derive(Debug, Clone, PartialEq)]
pub struct StageStats {
    pub stage: String,
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
    pub mean_us: f64,
}

impl StageStats {
    fn of(stage: &str, histogram: &Histogram<u64>) -> Self {
        let us = |ns: u64| ns as f64 / 1_000.0;
        Self {
            stage: stage.to_owned(),
            count: histogram.len(),
            p50_us: us(histogram.value_at_quantile(0.50)),
            p90_us: us(histogram.value_at_quantile(0.90)),
            p99_us: us(histogram.value_at_quantile(0.99)),
            p999_us: us(histogram.value_at_quantile(0.999)),
            max_us: us(histogram.max()),
            mean_us: histogram.mean() / 1_000.0,
        }
    }
}

/// What a merged profile holds.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// In [`STAGES`] order, then the others by name.
    pub stages: Vec<StageStats>,
    /// Every part's parameters, in track order.
    pub parameters: Vec<(String, String)>,
    pub deadlines: Vec<Deadline>,
    /// Each part's track name, pid and spans in the trace.
    pub processes: Vec<(String, u32, usize)>,
    /// Spans left out of the trace (beyond a process's capacity), still in the figures.
    pub dropped_spans: u64,
}

impl Report {
    pub fn stage(&self, name: &str) -> Option<&StageStats> {
        self.stages.iter().find(|s| s.stage == name)
    }
}

/// Reads `dir/parts/*.json`, writes `dir/trace.json`, `dir/latency.csv` and
/// `dir/latency.md`, and returns the figures. The error names the file and the problem.
pub fn merge(dir: &Path) -> Result<Report, String> {
    merge_into(&[dir.join(PARTS_DIR)], dir, "")
}

/// As [`merge`], over the parts of several directories (runs one after the other share
/// the clock, so their tracks line up in time), into `out`; `more_markdown` is added to
/// `latency.md` after the stages.
pub fn merge_into(
    part_dirs: &[std::path::PathBuf],
    out: &Path,
    more_markdown: &str,
) -> Result<Report, String> {
    let mut parts = Vec::new();
    for dir in part_dirs {
        parts.extend(read_parts(dir)?);
    }
    parts.sort_by_key(|p| (p.order, p.pid));
    let stages = merged_stages(&parts)?;
    let report = Report {
        stages: ordered(&stages),
        parameters: parts
            .iter()
            .flat_map(|p| p.meta.parameters.clone())
            .collect(),
        deadlines: parts
            .iter()
            .flat_map(|p| p.meta.deadlines.clone())
            .collect(),
        processes: parts
            .iter()
            .map(|p| (p.label.clone(), p.pid, p.spans.len()))
            .collect(),
        dropped_spans: parts
            .iter()
            .fold(0u64, |sum, p| sum.saturating_add(p.dropped_spans)),
    };
    write_trace(&out.join("trace.json"), &parts)?;
    write_file(&out.join("latency.csv"), &csv(&report))?;
    write_file(&out.join("latency.md"), &markdown(&report, more_markdown))?;
    Ok(report)
}

fn read_parts(dir: &Path) -> Result<Vec<Part>, String> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut parts = Vec::new();
    for entry in entries {
        let path = entry
            .map_err(|e| format!("cannot read {}: {e}", dir.display()))?
            .path();
        if path.extension().is_some_and(|x| x == "json") {
            parts.push(Part::read(&path)?);
        }
    }
    if parts.is_empty() {
        return Err(format!(
            "{}: no profile parts (was the team run with --profile?)",
            dir.display()
        ));
    }
    parts.sort_by_key(|p| (p.order, p.pid));
    Ok(parts)
}

fn merged_stages(parts: &[Part]) -> Result<BTreeMap<String, Histogram<u64>>, String> {
    let mut stages: BTreeMap<String, Histogram<u64>> = BTreeMap::new();
    for part in parts {
        for (stage, buckets) in &part.stages {
            let histogram = stages.entry(stage.clone()).or_insert_with(|| {
                Histogram::new_with_bounds(1, 3_600_000_000_000, 3).expect("valid bounds")
            });
            for &(value, count) in buckets {
                if histogram.len().checked_add(count).is_none() {
                    return Err(format!(
                        "stage {stage}: the parts' counts add up to more than {}",
                        u64::MAX
                    ));
                }
                histogram.record_n(value, count).map_err(|e| {
                    format!("{}'s stage {stage}: value {value} ns: {e}", part.label)
                })?;
            }
        }
    }
    Ok(stages)
}

fn ordered(stages: &BTreeMap<String, Histogram<u64>>) -> Vec<StageStats> {
    let known = STAGES
        .iter()
        .filter_map(|(name, _, _)| stages.get(*name).map(|h| StageStats::of(name, h)));
    let others = stages
        .iter()
        .filter(|(name, _)| !STAGES.iter().any(|(known, _, _)| known == name))
        .map(|(name, h)| StageStats::of(name, h));
    known.chain(others).collect()
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn csv(report: &Report) -> String {
    let mut text = String::from("stage,count,p50_us,p90_us,p99_us,p999_us,max_us\n");
    for s in &report.stages {
        let _ = writeln!(
            text,
            "{},{},{:.2},{:.2},{:.2},{:.2},{:.2}",
            s.stage, s.count, s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us
        );
    }
    text
}

fn markdown(report: &Report, more: &str) -> String {
    let mut text = String::from("# Latency profile\n\n");
    if !report.parameters.is_empty() {
        text.push_str("| parameter | value |\n|---|---|\n");
        for (name, value) in &report.parameters {
            let _ = writeln!(text, "| {name} | {value} |");
        }
        text.push('\n');
    }
    text.push_str(
        "Percentiles in µs (HdrHistogram, 3 significant digits), every process of the team \
         on the host's CLOCK_MONOTONIC.\n\n\
         | stage | where | count | p50 | p90 | p99 | p99.9 | max | what |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for s in &report.stages {
        let (place, what) = STAGES
            .iter()
            .find(|(name, _, _)| *name == s.stage)
            .map_or(("", "a profile span"), |&(_, place, what)| (place, what));
        let _ = writeln!(
            text,
            "| {} | {place} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {what} |",
            s.stage, s.count, s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us
        );
    }
    text.push_str(more);
    if !report.deadlines.is_empty() {
        text.push_str(
            "\nDeadlines (realtime): a tick is missed when the world steps it without the \
             robot's command for it; a late command arrived after its tick was stepped.\n\n\
             | robot | missed ticks | late commands |\n|---:|---:|---:|\n",
        );
        for d in &report.deadlines {
            let _ = writeln!(text, "| {} | {} | {} |", d.robot, d.missed, d.late);
        }
    }
    text.push_str("\n| process | pid | spans in the trace |\n|---|---:|---:|\n");
    for (label, pid, spans) in &report.processes {
        let _ = writeln!(text, "| {label} | {pid} | {spans} |");
    }
    if report.dropped_spans > 0 {
        let _ = writeln!(
            text,
            "\n{} spans were left out of the trace (a process's capacity); the figures \
             count them.",
            report.dropped_spans
        );
    }
    text.push_str(
        "\nThe trace: open `trace.json` in <https://ui.perfetto.dev> (Open trace file), or \
         in chrome://tracing.\n",
    );
    text
}

/// The Chrome trace-event file: per process a `process_name` and sort index, per thread
/// its name; spans as complete events (`X`), flights as async slices (`b`/`e`: they
/// overlap, the commands of several robots in flight at once), µs from the first record.
fn write_trace(path: &Path, parts: &[Part]) -> Result<(), String> {
    let failed = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(failed)?;
    let origin = parts
        .iter()
        .flat_map(|p| p.spans.iter().map(|s| s.start_ns))
        .min()
        .unwrap_or(0);
    let mut trace = TraceWriter {
        out: BufWriter::new(file),
        first: true,
        origin,
        flights: 0,
    };
    trace.write_parts(parts).map_err(failed)
}

/// Streams trace events: a JSON array of them, in the object Perfetto reads.
struct TraceWriter {
    out: BufWriter<std::fs::File>,
    first: bool,
    origin: u64,
    flights: u64,
}

impl TraceWriter {
    fn write_parts(&mut self, parts: &[Part]) -> std::io::Result<()> {
        self.out
            .write_all(b"{\"displayTimeUnit\":\"ns\",\"traceEvents\":[\n")?;
        for part in parts {
            self.write_part(part)?;
        }
        self.out.write_all(b"\n]}\n")?;
        self.out.flush()
    }

    fn write_part(&mut self, part: &Part) -> std::io::Result<()> {
        let pid = part.pid;
        self.event(json!({"ph": "M", "name": "process_name", "pid": pid,
            "args": {"name": part.label}}))?;
        self.event(json!({"ph": "M", "name": "process_sort_index", "pid": pid,
            "args": {"sort_index": part.order}}))?;
        for (tid, name) in &part.threads {
            self.event(
                json!({"ph": "M", "name": "thread_name", "pid": pid, "tid": tid,
                "args": {"name": name}}),
            )?;
        }
        for span in &part.spans {
            let name = part
                .names
                .get(span.name as usize)
                .map_or("?", String::as_str);
            let (tid, ts) = (span.thread, self.us(span.start_ns));
            if span.flight {
                self.flights += 1;
                let id = self.flights;
                let end = self.us(span.start_ns + span.duration_ns);
                self.event(json!({"ph": "b", "cat": "flight", "name": name, "id": id,
                    "pid": pid, "tid": tid, "ts": ts}))?;
                self.event(json!({"ph": "e", "cat": "flight", "name": name, "id": id,
                    "pid": pid, "tid": tid, "ts": end}))?;
            } else {
                let dur = span.duration_ns as f64 / 1_000.0;
                self.event(json!({"ph": "X", "cat": "span", "name": name, "pid": pid,
                    "tid": tid, "ts": ts, "dur": dur}))?;
            }
        }
        Ok(())
    }

    fn us(&self, ns: u64) -> f64 {
        ns.saturating_sub(self.origin) as f64 / 1_000.0
    }

    fn event(&mut self, event: serde_json::Value) -> std::io::Result<()> {
        if !self.first {
            self.out.write_all(b",\n")?;
        }
        self.first = false;
        serde_json::to_writer(&mut self.out, &event).map_err(std::io::Error::other)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Process, RunMeta};
    use super::*;

    fn part(process: Process, pid: u32, stage: &'static str, values_ns: &[u64]) -> Part {
        let mut histogram = Histogram::new_with_bounds(1, 3_600_000_000_000, 3).unwrap();
        let spans = values_ns
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                histogram.record(v).unwrap();
                super::super::part::SpanRecord {
                    name: 0,
                    thread: 0,
                    start_ns: 1_000_000 + i as u64 * 10_000,
                    duration_ns: v,
                    flight: stage == "sensation",
                }
            })
            .collect();
        let mut part = Part::new(
            &process,
            vec![(stage, histogram)],
            spans,
            0,
            vec![(0, "main".into())],
            RunMeta::default().with("robots", 2),
        );
        part.pid = pid;
        part
    }

    #[test]
    fn parts_merge_into_one_trace_and_ordered_percentiles() {
        let dir = tempfile::tempdir().unwrap();
        let parts = dir.path().join(PARTS_DIR);
        std::fs::create_dir_all(&parts).unwrap();
        let values: Vec<u64> = (1..=1000).map(|v| v * 1_000).collect();
        part(Process::Robot(1), 12, "sensation", &values[..500])
            .write(&parts.join("robot-1.json"))
            .unwrap();
        part(Process::Robot(0), 11, "sensation", &values[500..])
            .write(&parts.join("robot-0.json"))
            .unwrap();
        part(Process::World, 10, "physics", &[5_000, 7_000])
            .write(&parts.join("world-server.json"))
            .unwrap();
        let report = merge(dir.path()).unwrap();
        let sensation = report.stage("sensation").unwrap();
        assert_eq!(sensation.count, 1000, "both robots' samples");
        assert!((sensation.p50_us - 500.0).abs() < 1.0, "{sensation:?}");
        assert!(sensation.p50_us <= sensation.p90_us);
        assert!(sensation.p90_us <= sensation.p99_us);
        assert!(sensation.p99_us <= sensation.p999_us);
        assert!(sensation.p999_us <= sensation.max_us);
        assert_eq!(report.stages[0].stage, "sensation", "in STAGES order");
        let labels: Vec<_> = report.processes.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(labels, ["world-server", "robot 0", "robot 1"]);

        let trace: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("trace.json")).unwrap()).unwrap();
        let events = trace["traceEvents"].as_array().unwrap();
        let names: Vec<_> = events
            .iter()
            .filter(|e| e["name"] == "process_name")
            .map(|e| e["args"]["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["world-server", "robot 0", "robot 1"]);
        let flights = events.iter().filter(|e| e["ph"] == "b").count();
        assert_eq!(flights, 1000);
        assert_eq!(events.iter().filter(|e| e["ph"] == "X").count(), 2);
        let csv = std::fs::read_to_string(dir.path().join("latency.csv")).unwrap();
        assert!(csv.starts_with("stage,count,p50_us,p90_us,p99_us,p999_us,max_us\nsensation,1000,"));
        let md = std::fs::read_to_string(dir.path().join("latency.md")).unwrap();
        assert!(md.contains("| robots | 2 |"), "{md}");
    }

    #[test]
    fn a_directory_without_parts_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let error = merge(dir.path()).unwrap_err();
        assert!(
            error.contains("cannot read") && error.contains(PARTS_DIR),
            "{error}"
        );
        std::fs::create_dir_all(dir.path().join(PARTS_DIR)).unwrap();
        let error = merge(dir.path()).unwrap_err();
        assert!(error.contains("no profile parts"), "{error}");
    }
}
