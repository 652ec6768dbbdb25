//! The supervisor's shell: starts the team's processes, watches each one on its own task,
//! restarts them as the [`RestartPolicy`](crate::policy::RestartPolicy) says, and ends them
//! all: SIGINT, then SIGTERM, then SIGKILL, each after a deadline. Every child is ended
//! by pid through the task that owns it (so that a pid is never signalled after it was
//! reaped), and gets `PR_SET_PDEATHSIG` so that even a killed supervisor leaves no orphan.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::time::Duration;

use protocol::messages::RobotSecret;
use protocol::supervision::{EventKind, SupervisorEvent};
use tokio::process::Command;
use tokio::signal::unix::{signal, SignalKind};
use tokio::sync::mpsc;
use tokio::time::{sleep_until, Instant};
use tracing::{info, warn};

use crate::cli::Plan;
use crate::policy::{Ending, Verdict};

/// How long the robots have to leave by themselves once the episode is over, and each
/// further stage of a shutdown before the next signal.
const DEADLINE: Duration = Duration::from_secs(2);

/// One of the team's processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Who {
    World,
    Robot(usize),
}

impl std::fmt::Display for Who {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Who::World => write!(f, "world-server"),
            Who::Robot(id) => write!(f, "robot {id}"),
        }
    }
}

/// A running child: its pid, and the way to signal it through its watcher.
struct Running {
    pid: u32,
    signals: mpsc::UnboundedSender<i32>,
}

struct Exited {
    who: Who,
    pid: u32,
    status: std::io::Result<ExitStatus>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Running,
    /// The world is done: the robots leave by themselves until the instant, then SIGTERM.
    Ending(Instant),
    /// Stopping everyone: `stage` 0 sent SIGINT/SIGTERM, 1 SIGTERM, 2 SIGKILL.
    Stopping {
        stage: u8,
        next: Instant,
    },
}

/// How the supervised episode ended.
pub struct Outcome {
    /// The world-server's last exit code, or 130 if the supervisor was told to stop.
    pub exit_code: u8,
    /// The world's JSON summary, if it wrote one.
    pub summary: Option<String>,
}

pub struct Team {
    plan: Plan,
    secrets: Vec<RobotSecret>,
    running: BTreeMap<Who, Running>,
    restarts: BTreeMap<Who, u32>,
    /// Restarts waiting for their backoff.
    pending: Vec<(Instant, Who)>,
    phase: Phase,
    exits_tx: mpsc::UnboundedSender<Exited>,
    exits: mpsc::UnboundedReceiver<Exited>,
    events: Option<std::fs::File>,
    summary_file: PathBuf,
    snapshot_file: PathBuf,
    world_code: Option<i32>,
    interrupted: bool,
    /// A process could not be started.
    failed: bool,
}

impl Team {
    pub fn new(plan: Plan) -> Result<Self, String> {
        let scratch = std::env::temp_dir();
        let tag = format!("supervisor-{}-{}", std::process::id(), plan.namespace);
        let events = match &plan.events {
            Some(path) => Some(
                std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(path)
                    .map_err(|e| format!("--events {}: {e}", path.display()))?,
            ),
            None => None,
        };
        let (exits_tx, exits) = mpsc::unbounded_channel();
        Ok(Self {
            secrets: RobotSecret::fresh(plan.robots),
            summary_file: plan
                .summary_file
                .clone()
                .unwrap_or_else(|| scratch.join(format!("{tag}-summary.json"))),
            snapshot_file: scratch.join(format!("{tag}.snapshot")),
            plan,
            running: BTreeMap::new(),
            restarts: BTreeMap::new(),
            pending: Vec::new(),
            phase: Phase::Running,
            exits_tx,
            exits,
            events,
            world_code: None,
            interrupted: false,
            failed: false,
        })
    }

    /// Runs the episode to its end, and cleans up after it.
    pub async fn run(mut self) -> Result<Outcome, String> {
        let mut interrupt = signal(SignalKind::interrupt()).map_err(|e| e.to_string())?;
        let mut terminate = signal(SignalKind::terminate()).map_err(|e| e.to_string())?;
        let _ = std::fs::remove_file(&self.snapshot_file);
        // An earlier run's summary must not pass for this one's.
        let _ = std::fs::remove_file(&self.summary_file);
        let everyone: Vec<Who> = std::iter::once(Who::World)
            .chain((0..self.plan.robots).map(Who::Robot))
            .collect();
        for who in everyone {
            if let Err(e) = self.start(who) {
                // Whoever started is ended in order, and cleaned up after.
                warn!("{e}");
                self.failed = true;
                self.stop("a process could not start");
                break;
            }
        }
        while !self.finished() {
            let wake = self.next_wake();
            tokio::select! {
                Some(exited) = self.exits.recv() => self.on_exit(exited),
                _ = interrupt.recv() => self.stop("SIGINT"),
                _ = terminate.recv() => self.stop("SIGTERM"),
                _ = sleep_until(wake) => self.on_timer(),
            }
        }
        Ok(self.finish())
    }

    /// Done once nobody runs and nobody will be started again.
    fn finished(&self) -> bool {
        self.running.is_empty() && (self.phase != Phase::Running || self.pending.is_empty())
    }

    fn next_wake(&self) -> Instant {
        let far = Instant::now() + Duration::from_secs(3600);
        let phase = match self.phase {
            Phase::Running => far,
            Phase::Ending(at) => at,
            Phase::Stopping { next, .. } => next,
        };
        self.pending
            .iter()
            .map(|&(at, _)| at)
            .fold(phase, Instant::min)
    }

    /// Starts `who`; a world that restarts resumes from its snapshot, if it wrote one.
    fn start(&mut self, who: Who) -> Result<(), String> {
        let mut command = self.command(who);
        // SAFETY: getpid cannot fail.
        let supervisor = unsafe { libc::getpid() };
        // SAFETY: prctl and getppid are async-signal-safe and touch only the child being
        // spawned.
        unsafe {
            command.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The supervisor died before prctl took effect: nobody would end us.
                if libc::getppid() != supervisor {
                    return Err(std::io::Error::other("the supervisor is gone"));
                }
                Ok(())
            });
        }
        let mut child = command
            .spawn()
            .map_err(|e| format!("cannot start {who}: {e}"))?;
        let pid = child.id().unwrap_or(0);
        let (signals, mut to_send) = mpsc::unbounded_channel::<i32>();
        let exits = self.exits_tx.clone();
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    status = child.wait() => {
                        let _ = exits.send(Exited { who, pid, status });
                        return;
                    }
                    Some(signal) = to_send.recv() => {
                        // `id()` is gone once the child is reaped: its pid is never reused here.
                        if let Some(pid) = child.id() {
                            // SAFETY: plain kill(2) on our own, unreaped child.
                            unsafe { libc::kill(pid as i32, signal) };
                        }
                    }
                }
            }
        });
        self.running.insert(who, Running { pid, signals });
        self.event(who, EventKind::Started, pid, None);
        Ok(())
    }

    fn command(&self, who: Who) -> Command {
        let plan = &self.plan;
        let mut command = match who {
            Who::World => {
                let mut command = Command::new(&plan.world_server);
                command
                    .arg("--namespace")
                    .arg(plan.namespace.as_str())
                    .args(&plan.world_args)
                    .arg("--summary-file")
                    .arg(&self.summary_file);
                if plan.policy.restart_world {
                    command
                        .arg("--snapshot")
                        .arg(&self.snapshot_file)
                        .arg("--snapshot-every")
                        .arg(plan.snapshot_every.to_string());
                    if self.snapshot_file.is_file() {
                        command.arg("--resume").arg(&self.snapshot_file);
                    }
                }
                let records = plan
                    .world_args
                    .iter()
                    .any(|a| a == "--record" || a.starts_with("--record="));
                let has_robot_args = plan
                    .world_args
                    .iter()
                    .any(|a| a.starts_with("--record-robot-args"));
                if records && !has_robot_args {
                    // The recording's header names the robots' flags: only the supervisor
                    // knows both halves of the team.
                    command
                        .arg("--record-robot-args")
                        .args(&plan.robot_args)
                        .arg(";");
                }
                let secrets: Vec<String> = self.secrets.iter().map(RobotSecret::to_hex).collect();
                command
                    .env(RobotSecret::WORLD_ENV, secrets.join(","))
                    .env_remove(RobotSecret::ROBOT_ENV)
                    .stdout(Stdio::null());
                command
            }
            Who::Robot(id) => {
                let mut command = Command::new(&plan.robot_agent);
                command
                    .arg("--id")
                    .arg(id.to_string())
                    .arg("--namespace")
                    .arg(plan.namespace.as_str())
                    .args(&plan.robot_args)
                    .env(RobotSecret::ROBOT_ENV, self.secrets[id].to_hex())
                    .env_remove(RobotSecret::WORLD_ENV);
                command
            }
        };
        command.stdin(Stdio::null());
        command
    }

    fn on_exit(&mut self, exited: Exited) {
        let Exited { who, pid, status } = exited;
        self.running.remove(&who);
        let ending = match status {
            Ok(status) => Ending::of(status),
            Err(e) => {
                warn!(%who, "waiting for it failed: {e}");
                Ending::Code(-1)
            }
        };
        self.event(who, EventKind::Exited, pid, Some(ending));
        if self.phase != Phase::Running {
            if who == Who::World {
                self.record_world_code(ending);
            }
            return;
        }
        let restarts = self.restarts.get(&who).copied().unwrap_or(0);
        let verdict = match who {
            Who::World => self.plan.policy.world(ending, restarts),
            Who::Robot(_) => self.plan.policy.robot(ending, restarts),
        };
        match (who, verdict) {
            (_, Verdict::Restart(after)) => {
                warn!(%who, %ending, restarts, "restarting in {after:?}");
                self.pending.push((Instant::now() + after, who));
            }
            (Who::World, _) => {
                if verdict == Verdict::GiveUp {
                    warn!(%ending, "the world-server failed and is not restarted");
                }
                self.record_world_code(ending);
                self.phase = Phase::Ending(Instant::now() + DEADLINE);
            }
            (Who::Robot(_), Verdict::GiveUp) => {
                warn!(%who, %ending, "not restarted");
            }
            (Who::Robot(_), _) => {}
        }
    }

    fn record_world_code(&mut self, ending: Ending) {
        self.world_code = Some(match ending {
            Ending::Code(code) => code,
            Ending::Signal(_) => 2,
        });
    }

    fn on_timer(&mut self) {
        let now = Instant::now();
        let (due, later): (Vec<_>, Vec<_>) = self.pending.drain(..).partition(|&(at, _)| at <= now);
        self.pending = later;
        for (_, who) in due {
            if self.phase != Phase::Running {
                continue;
            }
            *self.restarts.entry(who).or_insert(0) += 1;
            if let Err(e) = self.start(who) {
                warn!("{e}");
                if who == Who::World {
                    // No world, no episode: end it.
                    self.failed = true;
                    self.phase = Phase::Ending(Instant::now());
                }
            } else {
                let pid = self.running.get(&who).map_or(0, |r| r.pid);
                self.event(who, EventKind::Restarted, pid, None);
            }
        }
        match self.phase {
            Phase::Ending(at) if at <= now => self.escalate(1),
            Phase::Stopping { stage, next } if next <= now => self.escalate(stage + 1),
            _ => {}
        }
    }

    /// A SIGINT or SIGTERM for the supervisor (or a process that could not start): every
    /// child gets SIGINT (the world ends its episode and writes its summary), and after
    /// each deadline the next signal goes out.
    fn stop(&mut self, why: &str) {
        if matches!(self.phase, Phase::Stopping { .. }) {
            return;
        }
        info!("{why}: stopping the team");
        // An episode the world already ended keeps its outcome.
        self.interrupted = self.world_code.is_none();
        self.pending.clear();
        for running in self.running.values() {
            // The world ends its episode and writes its summary; robots shut down.
            let _ = running.signals.send(libc::SIGCONT);
            let _ = running.signals.send(libc::SIGINT);
        }
        self.phase = Phase::Stopping {
            stage: 0,
            next: Instant::now() + DEADLINE,
        };
    }

    /// Stage 1: SIGTERM to whoever is left; stage 2 and on: SIGKILL.
    fn escalate(&mut self, stage: u8) {
        let signal = if stage <= 1 {
            libc::SIGTERM
        } else {
            libc::SIGKILL
        };
        for (who, running) in &self.running {
            warn!(%who, pid = running.pid, "still running: signal {signal}");
            let _ = running.signals.send(libc::SIGCONT);
            let _ = running.signals.send(signal);
        }
        self.phase = Phase::Stopping {
            stage,
            next: Instant::now() + DEADLINE,
        };
    }

    fn event(&mut self, who: Who, event: EventKind, pid: u32, ending: Option<Ending>) {
        let Some(file) = &mut self.events else {
            return;
        };
        let line = SupervisorEvent {
            t_ns: protocol::clock::monotonic_ns(),
            process: who.to_string(),
            event,
            pid,
            ending: ending.map(|e| e.to_string()),
        }
        .to_line();
        if let Err(e) = writeln!(file, "{line}") {
            warn!("--events: {e}");
        }
    }

    fn finish(self) -> Outcome {
        let summary = std::fs::read_to_string(&self.summary_file).ok();
        if self.plan.summary_file.is_none() {
            let _ = std::fs::remove_file(&self.summary_file);
        }
        remove_quietly(&self.snapshot_file);
        // Every process of the team is gone: its iceoryx2 files can go too, unless a
        // process beside the team (team.sh's viewer) still watches; its launcher removes
        // them after it.
        match protocol::ipc::remove_namespace_files_unless_alive(&self.plan.namespace) {
            Ok(Some(_)) => {}
            Ok(None) => {
                info!("a process beside the team still runs in the namespace: its files stay")
            }
            Err(e) => warn!("removing the namespace's files: {e}"),
        }
        let exit_code = if self.failed {
            2
        } else if self.interrupted {
            130
        } else {
            match self.world_code {
                Some(code @ 0..=255) => code as u8,
                _ => 2,
            }
        };
        Outcome { exit_code, summary }
    }
}

fn remove_quietly(path: &Path) {
    let _ = std::fs::remove_file(path);
}
