//! `forage-lab chaos`: fault injection over many episodes, counting what was lost.
//!
//! Each episode runs as real processes under the supervisor (`supervisor/`), in its own
//! namespace, on a layout of its own; one fault is injected at a seeded random tick,
//! watched through a read-only sensation watcher (`protocol::ipc::watch`):
//!
//! | fault | what happens |
//! |---|---|
//! | `kill-robot` | SIGKILL to a random robot; the supervisor respawns it per `--respawn` |
//! | `stop-robot` | SIGSTOP to a random robot for `--stop-ms`, then SIGCONT |
//! | `kill-world` | SIGKILL to the world-server; the supervisor restarts it from its snapshot |
//! | `drop`, `delay`, `duplicate` | lossy links from the start, at `--rate` (`--link-faults`) |
//! | `mixed` | one of the above, drawn per episode |
//!
//! Per episode it records whether the episode completed, the objects lost (neither
//! deposited nor on the field) and duplicated (deposited more often than there are
//! deposited objects), deaths, restarts, the time to detect the fault (the team's
//! sensation shows the robot dead, or the world-server's exit) and to recover from it
//! (the robot alive again, or the restarted world's first sensation), and the episode's
//! simulated completion time.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use protocol::clock::monotonic_ns;
use protocol::ipc::watch::Watcher;
use protocol::{EpisodeStatus, Namespace, Sensation};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use world_server::scenario::ScenarioSpec;
use world_server::summary::Summary;

use crate::launcher;
use crate::output::{self, markdown_table, Csv};

/// The faults `--fault` takes.
pub const FAULTS: &[&str] = &[
    "kill-robot",
    "stop-robot",
    "kill-world",
    "drop",
    "delay",
    "duplicate",
    "mixed",
];

/// How long one episode may take before it is abandoned (and counted as not completed).
const EPISODE_TIMEOUT: Duration = Duration::from_secs(180);
/// How often the watcher looks at the sensation.
const LOOK: Duration = Duration::from_micros(500);

/// A campaign.
#[derive(Debug, Clone)]
pub struct Chaos {
    pub episodes: usize,
    pub fault: String,
    /// Link-fault rate for drop, delay and duplicate.
    pub rate: f64,
    pub seed: u64,
    /// The field, with its team.
    pub field: ScenarioSpec,
    pub policy: String,
    /// Realtime at this speedup, or lockstep.
    pub speedup: Option<f64>,
    /// The supervisor's --respawn for robots.
    pub respawn: String,
    /// How long a stopped robot stays stopped, ms.
    pub stop_ms: u64,
    /// The world's lockstep timeout, s: how long a silent robot lives.
    pub lockstep_timeout_s: f32,
    /// The tick range the fault lands in.
    pub ticks: (u64, u64),
}

/// One episode's row of chaos.csv.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub seed: u64,
    pub fault: String,
    pub tick: u64,
    pub completed: bool,
    pub objects_total: usize,
    pub objects_deposited: usize,
    pub objects_lost: usize,
    pub objects_duplicated: usize,
    pub deaths: usize,
    pub rejoins: usize,
    pub restarts: usize,
    pub detect_ms: Option<f64>,
    pub recover_ms: Option<f64>,
    pub completion_s: f64,
    /// Whether the robot that was killed or stopped deposited an object after it rejoined.
    pub rejoined_and_worked: Option<bool>,
}

/// The JSON line: the campaign's counts, and detection and recovery percentiles.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub fault: String,
    pub episodes: usize,
    pub completed: usize,
    pub objects_lost: usize,
    pub objects_duplicated: usize,
    pub deaths: usize,
    pub restarts: usize,
    pub rejoined_and_worked: usize,
    pub detect_ms_p50: Option<f64>,
    pub detect_ms_p99: Option<f64>,
    pub recover_ms_p50: Option<f64>,
    pub recover_ms_p99: Option<f64>,
    pub completion_s_mean: f64,
}

/// Runs the campaign into `out` (chaos.csv, chaos.md, chaos.json).
pub fn run(chaos: &Chaos, out: &Path) -> Result<Outcome, String> {
    let binaries = launcher::Binaries::find()?;
    binaries.check_fresh()?;
    let supervisor = binaries.world_server.with_file_name("supervisor");
    if !supervisor.is_file() {
        return Err(format!(
            "{} is not built (run `cargo build --release`)",
            supervisor.display()
        ));
    }
    let out = output::prepare(out)?;
    let mut rng = ChaCha8Rng::seed_from_u64(chaos.seed);
    let mut rows = Vec::new();
    for episode in 0..chaos.episodes {
        let seed = rng.gen::<u64>() >> 1;
        let fault = match chaos.fault.as_str() {
            "mixed" => FAULTS[rng.gen_range(0..FAULTS.len() - 1)].to_owned(),
            fault => fault.to_owned(),
        };
        let tick = rng.gen_range(chaos.ticks.0..=chaos.ticks.1);
        let robot = rng.gen_range(0..chaos.field.robots.len());
        let plan = EpisodePlan {
            seed,
            fault,
            tick,
            robot,
            tag: format!("ch{}-{episode}", std::process::id()),
        };
        rows.push(run_episode(chaos, &plan, &supervisor)?);
    }
    let outcome = summarize(chaos, &rows);
    write_reports(chaos, &rows, &outcome, &out)?;
    Ok(outcome)
}

struct EpisodePlan {
    seed: u64,
    fault: String,
    tick: u64,
    robot: usize,
    tag: String,
}

/// The supervisor's command for one episode.
fn supervisor_command(chaos: &Chaos, plan: &EpisodePlan, files: &Files, bin: &Path) -> Command {
    let mut world: Vec<String> = vec![
        "--scenario".into(),
        files.scenario.display().to_string(),
        "--seed".into(),
        plan.seed.to_string(),
        "--lockstep-timeout-s".into(),
        chaos.lockstep_timeout_s.to_string(),
    ];
    let mut robot: Vec<String> = vec!["--policy".into(), chaos.policy.clone()];
    if let Some(speedup) = chaos.speedup {
        world.extend(["--realtime".into(), "--speedup".into(), speedup.to_string()]);
    }
    let links = match plan.fault.as_str() {
        "drop" => Some(format!("drop={}", chaos.rate)),
        "delay" => Some(format!("delay={},delay-ticks=1-3", chaos.rate)),
        "duplicate" => Some(format!("duplicate={}", chaos.rate)),
        _ => None,
    };
    if let Some(links) = links {
        let spec = format!("{links},seed={}", plan.seed);
        world.extend(["--link-faults".into(), spec.clone()]);
        robot.extend(["--link-faults".into(), spec]);
    }
    let mut command = launcher::command(bin);
    command
        .arg("--robots")
        .arg(chaos.field.robots.len().to_string())
        .arg("--namespace")
        .arg(&plan.tag)
        .arg("--respawn")
        .arg(&chaos.respawn)
        .arg("--events")
        .arg(&files.events)
        .arg("--summary-file")
        .arg(&files.summary);
    if plan.fault == "kill-world" {
        command
            .arg("--restart-world")
            .args(["--snapshot-every", "50"]);
    }
    command
        .arg("--world")
        .args(&world)
        .arg(";")
        .arg("--robot")
        .args(&robot)
        .arg(";")
        .env(telemetry::ENV_VAR, "error")
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    command
}

/// The scratch files of one episode, removed when dropped.
struct Files {
    scenario: PathBuf,
    summary: PathBuf,
    events: PathBuf,
}

impl Drop for Files {
    fn drop(&mut self) {
        for file in [&self.scenario, &self.summary, &self.events] {
            let _ = std::fs::remove_file(file);
        }
    }
}

/// The supervisor of one episode: killed and reaped if the episode is abandoned.
struct Supervised(Child);

impl Drop for Supervised {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            // SIGTERM first: it ends its children and cleans up after them.
            // SAFETY: plain kill(2) on our own, unreaped child.
            unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
            let _ = launcher::wait_until(&mut self.0, Instant::now() + Duration::from_secs(8));
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

fn run_episode(chaos: &Chaos, plan: &EpisodePlan, bin: &Path) -> Result<Row, String> {
    let scratch = std::env::temp_dir();
    let files = Files {
        scenario: scratch.join(format!("{}.toml", plan.tag)),
        summary: scratch.join(format!("{}.json", plan.tag)),
        events: scratch.join(format!("{}.events", plan.tag)),
    };
    let text =
        toml::to_string(&chaos.field).map_err(|e| format!("cannot write the scenario: {e}"))?;
    output::write(&files.scenario, &text)?;
    let namespace = Namespace::new(&plan.tag).map_err(|e| e.to_string())?;
    let child = supervisor_command(chaos, plan, &files, bin)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    let mut supervised = Supervised(child);
    let started = Instant::now();
    let watch = watch_until_up(&namespace, &mut supervised, started)?;
    let injected = inject(
        chaos,
        plan,
        &files,
        watch.as_ref(),
        &mut supervised,
        started,
    )?;
    // Gone before the supervisor removes the namespace's files at its end.
    drop(watch);
    let ended = launcher::wait_until(&mut supervised.0, started + EPISODE_TIMEOUT)
        .map_err(|e| format!("waiting for the supervisor: {e}"))?;
    drop(supervised);
    let summary: Option<Summary> = std::fs::read_to_string(&files.summary)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok());
    let restarts = std::fs::read_to_string(&files.events)
        .map(|text| text.lines().filter(|l| l.contains("\"restarted\"")).count())
        .unwrap_or(0);
    let _ = protocol::ipc::remove_namespace_files(&namespace);
    Ok(row(plan, summary, ended.is_some(), restarts, &injected))
}

/// What the watcher saw of the fault.
#[derive(Debug, Default)]
struct Injected {
    tick: u64,
    detect_ms: Option<f64>,
    recover_ms: Option<f64>,
}

/// A watcher once the team is up (the first sensation seen), or none if the episode
/// ended first.
fn watch_until_up(
    namespace: &Namespace,
    supervised: &mut Supervised,
    started: Instant,
) -> Result<Option<Watcher>, String> {
    let watcher = Watcher::new(namespace, "chaos").map_err(|e| e.to_string())?;
    while started.elapsed() < EPISODE_TIMEOUT {
        if matches!(supervised.0.try_wait(), Ok(Some(_))) {
            return Ok(None);
        }
        if watcher.newest().map_err(|e| e.to_string())?.is_some() {
            return Ok(Some(watcher));
        }
        std::thread::sleep(LOOK);
    }
    Ok(None)
}

/// The pid the supervisor last started `process` with.
fn pid_of(events: &Path, process: &str) -> Option<i32> {
    let text = std::fs::read_to_string(events).ok()?;
    text.lines()
        .rev()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|e| e["process"] == process && e["event"] == "started")
        .find_map(|e| e["pid"].as_i64())
        .map(|pid| pid as i32)
}

fn signal(pid: i32, signal: i32) {
    // SAFETY: plain kill(2) on a process of this campaign's supervisor.
    unsafe { libc::kill(pid, signal) };
}

fn inject(
    chaos: &Chaos,
    plan: &EpisodePlan,
    files: &Files,
    watch: Option<&Watcher>,
    supervised: &mut Supervised,
    started: Instant,
) -> Result<Injected, String> {
    let Some(watch) = watch else {
        return Ok(Injected::default());
    };
    let process_fault = matches!(
        plan.fault.as_str(),
        "kill-robot" | "stop-robot" | "kill-world"
    );
    // Wait for the tick.
    let mut last: Option<Sensation> = None;
    loop {
        if let Some(s) = watch.newest().map_err(|e| e.to_string())? {
            last = Some(s);
        }
        let tick = last.map_or(0, |s| s.stamp.tick);
        let over = last.is_some_and(|s| s.status() != EpisodeStatus::Running);
        if over || !process_fault || tick >= plan.tick || started.elapsed() > EPISODE_TIMEOUT {
            break;
        }
        if matches!(supervised.0.try_wait(), Ok(Some(_))) {
            break;
        }
        std::thread::sleep(LOOK);
    }
    let Some(at) = last else {
        return Ok(Injected::default());
    };
    let mut injected = Injected {
        tick: at.stamp.tick,
        ..Injected::default()
    };
    if !process_fault || at.status() != EpisodeStatus::Running {
        return Ok(injected);
    }
    let robot = format!("robot {}", plan.robot);
    let target = if plan.fault == "kill-world" {
        "world-server"
    } else {
        robot.as_str()
    };
    let Some(pid) = pid_of(&files.events, target) else {
        return Ok(injected);
    };
    let fault_ns = monotonic_ns();
    match plan.fault.as_str() {
        "stop-robot" => {
            signal(pid, libc::SIGSTOP);
            let stop = Some((pid, chaos.stop_ms));
            watch_recovery(plan, &at, watch, &mut injected, fault_ns, stop);
        }
        fault => {
            signal(pid, libc::SIGKILL);
            let world = fault == "kill-world";
            if world {
                injected.detect_ms = Some(0.0);
            }
            watch_recovery(plan, &at, watch, &mut injected, fault_ns, None);
        }
    }
    Ok(injected)
}

/// Watches the team after the fault: when the robot shows dead (detection) and alive
/// again one incarnation on (recovery), or for a world kill the first sensation of the
/// next epoch; `before` is the last sensation before the fault. A stopped robot is
/// resumed after its stop, or as soon as it shows dead if that is sooner (in lockstep the
/// rest of the team may finish the episode within the stop).
fn watch_recovery(
    plan: &EpisodePlan,
    before: &Sensation,
    watch: &Watcher,
    injected: &mut Injected,
    fault_ns: u64,
    mut stop: Option<(i32, u64)>,
) {
    let ms = |ns: u64| (ns.saturating_sub(fault_ns)) as f64 / 1e6;
    let deadline = Instant::now() + EPISODE_TIMEOUT;
    let epoch = before.epoch;
    let was = before.robots[plan.robot].incarnation;
    while Instant::now() < deadline {
        if let Some((pid, stop_ms)) = stop {
            if ms(monotonic_ns()) >= stop_ms as f64 || injected.detect_ms.is_some() {
                signal(pid, libc::SIGCONT);
                stop = None;
            }
        }
        let Ok(Some(s)) = watch.newest() else {
            if injected.recover_ms.is_some() && stop.is_none() {
                return;
            }
            std::thread::sleep(LOOK);
            continue;
        };
        let now = monotonic_ns();
        if s.status() != EpisodeStatus::Running {
            return;
        }
        if plan.fault == "kill-world" {
            if s.epoch != epoch {
                injected.recover_ms = Some(ms(now));
                return;
            }
            continue;
        }
        let me = s.robots[plan.robot];
        if me.alive == 0 && injected.detect_ms.is_none() {
            injected.detect_ms = Some(ms(now));
        }
        if me.alive == 1 && injected.detect_ms.is_some() && me.incarnation != was {
            injected.recover_ms = Some(ms(now));
            if stop.is_none() {
                return;
            }
        }
    }
    if let Some((pid, _)) = stop {
        signal(pid, libc::SIGCONT);
    }
}

fn row(
    plan: &EpisodePlan,
    summary: Option<Summary>,
    ended: bool,
    restarts: usize,
    injected: &Injected,
) -> Row {
    let Some(s) = summary else {
        return Row {
            seed: plan.seed,
            fault: plan.fault.clone(),
            tick: injected.tick,
            completed: false,
            objects_total: 0,
            objects_deposited: 0,
            objects_lost: 0,
            objects_duplicated: 0,
            deaths: 0,
            rejoins: 0,
            restarts,
            detect_ms: injected.detect_ms,
            recover_ms: injected.recover_ms,
            completion_s: f64::NAN,
            rejoined_and_worked: None,
        };
    };
    let census = s.object_census;
    let on_field = census.free + census.carried;
    let rejoined = s.rejoins.iter().any(|r| r.robot == plan.robot);
    let worked = rejoined.then(|| s.robots[plan.robot].deposits_since_rejoin.unwrap_or(0) > 0);
    Row {
        seed: plan.seed,
        fault: plan.fault.clone(),
        tick: injected.tick,
        completed: ended && s.completed,
        objects_total: s.objects_total,
        objects_deposited: s.objects_deposited,
        objects_lost: s.objects_total.saturating_sub(census.deposited + on_field),
        objects_duplicated: s.objects_deposited.saturating_sub(census.deposited),
        deaths: s.deaths.len(),
        rejoins: s.rejoins.len(),
        restarts,
        detect_ms: injected.detect_ms,
        recover_ms: injected.recover_ms,
        completion_s: s.sim_time_s,
        rejoined_and_worked: worked,
    }
}

fn percentile(values: &[f64], p: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    Some(crate::stats::quantile(&sorted, p))
}

fn summarize(chaos: &Chaos, rows: &[Row]) -> Outcome {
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
        restarts: rows.iter().map(|r| r.restarts).sum(),
        rejoined_and_worked: rows
            .iter()
            .filter(|r| r.rejoined_and_worked == Some(true))
            .count(),
        detect_ms_p50: percentile(&detect, 0.5),
        detect_ms_p99: percentile(&detect, 0.99),
        recover_ms_p50: percentile(&recover, 0.5),
        recover_ms_p99: percentile(&recover, 0.99),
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

fn write_reports(chaos: &Chaos, rows: &[Row], outcome: &Outcome, out: &Path) -> Result<(), String> {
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
