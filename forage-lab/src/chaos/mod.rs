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
use std::process::{Command, Stdio};
use std::time::Instant;

use protocol::ipc::watch::Watcher;
use protocol::{EpisodeStatus, Namespace, ObjectState, Sensation};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world_server::summary::Summary;

use crate::launcher;
use crate::output;

mod observe;
mod plan;
mod report;

pub use plan::{Chaos, Outcome, Row, FAULTS};
use plan::{EpisodePlan, Supervised, EPISODE_TIMEOUT};
use report::{summarize, write_reports};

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
    let watcher = Watcher::new(&namespace, "chaos").map_err(|e| e.to_string())?;
    let child = supervisor_command(chaos, plan, &files, bin)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    let mut supervised = Supervised(child);
    let started = Instant::now();
    let observed = match observe::watch_until_up(watcher, &mut supervised, started)? {
        Some(watcher) => observe::observe(
            chaos,
            plan,
            &files.events,
            &watcher,
            &mut supervised,
            started + EPISODE_TIMEOUT,
        ),
        // Gone before the supervisor removes the namespace's files at its end.
        None => observe::Observed::default(),
    };
    let ended = launcher::wait_until(&mut supervised.0, started + EPISODE_TIMEOUT)
        .map_err(|e| format!("waiting for the supervisor: {e}"))?;
    drop(supervised);
    let summary: Option<Summary> = std::fs::read_to_string(&files.summary)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok());
    let restarts = observe::events_of(&files.events)
        .iter()
        .filter(|e| e.event == protocol::supervision::EventKind::Restarted)
        .count();
    let world_exit = observed
        .fault_ns
        .filter(|_| plan.fault == "kill-world")
        .and_then(|at| observe::exited_after(&files.events, "world-server", at).map(|t| (at, t)));
    // Whatever the supervisor left of the namespace (it removes everything at its end).
    let leftovers = protocol::ipc::namespace_files(&namespace).len();
    let _ = protocol::ipc::remove_namespace_files(&namespace);
    let mut row = row(plan, summary, ended.is_some(), restarts, &observed);
    row.leftover_files = leftovers;
    if let Some((fault, exit)) = world_exit {
        row.detect_ms = Some(exit.saturating_sub(fault) as f64 / 1e6);
    }
    Ok(row)
}

/// Objects lost in the team's last sensation: carried by a robot that is dead, or free
/// outside the arena.
fn lost_in(last: &Sensation) -> usize {
    let [width, height] = last.info.arena;
    last.objects()
        .iter()
        .filter(|o| {
            let carried_by_the_dead = o.state == ObjectState::Carried as u8
                && last
                    .robots()
                    .get(o.carrier as usize)
                    .is_none_or(|r| r.alive == 0);
            let [x, y] = o.position;
            let inside = (0.0..=width).contains(&x) && (0.0..=height).contains(&y);
            let outside = o.state == ObjectState::Free as u8 && !inside;
            carried_by_the_dead || outside
        })
        .count()
}

fn row(
    plan: &EpisodePlan,
    summary: Option<Summary>,
    ended: bool,
    restarts: usize,
    observed: &observe::Observed,
) -> Row {
    let mut row = Row {
        seed: plan.seed,
        fault: plan.fault.clone(),
        tick: observed.tick,
        completed: false,
        objects_total: 0,
        objects_deposited: 0,
        objects_lost: 0,
        objects_duplicated: observed.deposited_twice,
        deaths: 0,
        rejoins: 0,
        restarts,
        detect_ms: observed.detect_ms,
        recover_ms: observed.recover_ms,
        completion_s: f64::NAN,
        rejoined_and_worked: None,
        leftover_files: 0,
    };
    let Some(s) = summary else {
        return row;
    };
    let census = s.object_census;
    // Every object is in one state at the end; one in none was lost.
    let unaccounted = s
        .objects_total
        .saturating_sub(census.free + census.carried + census.deposited);
    let lost_seen = observed
        .last
        .filter(|l| l.status() != EpisodeStatus::Running)
        .map_or(0, |l| lost_in(&l));
    let rejoined = s.rejoins.iter().any(|r| r.robot == plan.robot);
    row.completed = ended && s.completed;
    row.objects_total = s.objects_total;
    row.objects_deposited = s.objects_deposited;
    row.objects_lost = unaccounted + lost_seen;
    // Deposits the world counted beyond its deposited objects, or an object the team saw
    // deposited twice (across a world restart).
    row.objects_duplicated = s
        .objects_deposited
        .saturating_sub(census.deposited)
        .max(observed.deposited_twice);
    row.deaths = s.deaths.len();
    row.rejoins = s.rejoins.len();
    row.completion_s = s.sim_time_s;
    row.rejoined_and_worked =
        rejoined.then(|| s.robots[plan.robot].deposits_since_rejoin.unwrap_or(0) > 0);
    row
}
