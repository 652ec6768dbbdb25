//! Watching one chaos episode through a read-only sensation watcher: waiting for the
//! fault's tick, injecting it, timing its detection and recovery, and keeping a ledger of
//! every object's deposits across world epochs (a world restarted from a snapshot that
//! undid a deposit would let the team deposit that object twice).

use std::path::Path;
use std::time::{Duration, Instant};

use protocol::clock::monotonic_ns;
use protocol::ipc::watch::Watcher;
use protocol::supervision::{EventKind, SupervisorEvent};
use protocol::{EpisodeStatus, ObjectState, Sensation};

use super::plan::{Chaos, EpisodePlan, Supervised, EPISODE_TIMEOUT};

/// How often the watcher looks at the sensation.
const LOOK: Duration = Duration::from_micros(500);

/// What the watcher saw.
#[derive(Debug, Default)]
pub(super) struct Observed {
    /// The tick the fault landed at.
    pub tick: u64,
    pub detect_ms: Option<f64>,
    pub recover_ms: Option<f64>,
    /// When the fault was injected (`monotonic_ns`), if it was.
    pub fault_ns: Option<u64>,
    /// Objects deposited more than once, over every epoch.
    pub deposited_twice: usize,
    /// The last sensation seen (the episode's end, if it was seen).
    pub last: Option<Sensation>,
}

/// Each object's deposits seen, over every epoch.
#[derive(Debug, Default)]
struct Ledger {
    state: Vec<u8>,
    deposits: Vec<u32>,
}

impl Ledger {
    fn see(&mut self, sensation: &Sensation) {
        let objects = sensation.objects();
        self.state.resize(objects.len(), ObjectState::Free as u8);
        self.deposits.resize(objects.len(), 0);
        for (id, object) in objects.iter().enumerate() {
            let deposited = ObjectState::Deposited as u8;
            if object.state == deposited && self.state[id] != deposited {
                self.deposits[id] += 1;
            }
            self.state[id] = object.state;
        }
    }

    fn deposited_twice(&self) -> usize {
        self.deposits.iter().filter(|&&n| n > 1).count()
    }
}

/// A watcher once the team is up (the first sensation seen), or none if the episode
/// ended first.
pub(super) fn watch_until_up(
    watcher: Watcher,
    supervised: &mut Supervised,
    started: Instant,
) -> Result<Option<Watcher>, String> {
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

/// The supervisor's events so far (its `--events` file).
pub(super) fn events_of(events: &Path) -> Vec<SupervisorEvent> {
    SupervisorEvent::parse_all(&std::fs::read_to_string(events).unwrap_or_default())
}

/// The pid the supervisor last started `process` with.
fn pid_of(events: &Path, process: &str) -> Option<i32> {
    events_of(events)
        .into_iter()
        .rev()
        .find(|e| e.process == process && e.event == EventKind::Started)
        .map(|e| e.pid as i32)
}

/// When the supervisor saw `process` exit at or after `since_ns`.
pub(super) fn exited_after(events: &Path, process: &str, since_ns: u64) -> Option<u64> {
    events_of(events)
        .into_iter()
        .find(|e| e.process == process && e.event == EventKind::Exited && e.t_ns >= since_ns)
        .map(|e| e.t_ns)
}

fn signal(pid: i32, signal: i32) {
    // Never 0, 1 or a negative number: those are process groups, or init.
    if pid <= 1 {
        return;
    }
    // SAFETY: plain kill(2) on a process of this campaign's supervisor.
    unsafe { libc::kill(pid, signal) };
}

/// Where the episode stands for the fault.
enum Stage {
    /// Before the fault's tick.
    Waiting,
    /// The fault is in: detection and recovery are watched.
    Injected {
        before: Box<Sensation>,
        /// A stopped robot and when it is to be resumed, ns.
        stopped: Option<(i32, u64)>,
    },
    /// Nothing more to inject or to time.
    Done,
}

/// Watches the episode to its end (or the supervisor's), injecting the plan's fault.
pub(super) fn observe(
    chaos: &Chaos,
    plan: &EpisodePlan,
    events: &Path,
    watcher: &Watcher,
    supervised: &mut Supervised,
    deadline: Instant,
) -> Observed {
    let process_fault = matches!(
        plan.fault.as_str(),
        "kill-robot" | "stop-robot" | "kill-world"
    );
    let mut stage = if process_fault {
        Stage::Waiting
    } else {
        Stage::Done
    };
    let mut observed = Observed::default();
    let mut ledger = Ledger::default();
    while Instant::now() < deadline {
        resume_if_due(&mut stage, &observed);
        let seen = watcher.newest().ok().flatten();
        let Some(sensation) = seen else {
            if matches!(supervised.0.try_wait(), Ok(Some(_))) {
                break;
            }
            std::thread::sleep(LOOK);
            continue;
        };
        ledger.see(&sensation);
        observed.last = Some(sensation);
        if sensation.status() != EpisodeStatus::Running {
            break;
        }
        stage = match stage {
            Stage::Waiting if sensation.stamp.tick >= plan.tick => {
                inject(chaos, plan, events, sensation, &mut observed)
            }
            Stage::Injected { before, stopped } => {
                if recovered(plan, &before, &sensation, &mut observed) && stopped.is_none() {
                    Stage::Done
                } else {
                    Stage::Injected { before, stopped }
                }
            }
            other => other,
        };
    }
    if let Stage::Injected {
        stopped: Some((pid, _)),
        ..
    } = stage
    {
        signal(pid, libc::SIGCONT);
    }
    observed.deposited_twice = ledger.deposited_twice();
    observed
}

/// Resumes a stopped robot at its time, or as soon as it shows dead if sooner (in
/// lockstep the rest of the team may finish the episode within the stop).
fn resume_if_due(stage: &mut Stage, observed: &Observed) {
    if let Stage::Injected { stopped, .. } = stage {
        if let Some((pid, at_ns)) = *stopped {
            if monotonic_ns() >= at_ns || observed.detect_ms.is_some() {
                signal(pid, libc::SIGCONT);
                *stopped = None;
            }
        }
    }
}

fn inject(
    chaos: &Chaos,
    plan: &EpisodePlan,
    events: &Path,
    before: Sensation,
    observed: &mut Observed,
) -> Stage {
    observed.tick = before.stamp.tick;
    let robot = format!("robot {}", plan.robot);
    let target = if plan.fault == "kill-world" {
        "world-server"
    } else {
        robot.as_str()
    };
    let Some(pid) = pid_of(events, target) else {
        return Stage::Done;
    };
    let now = monotonic_ns();
    observed.fault_ns = Some(now);
    let stopped = if plan.fault == "stop-robot" {
        signal(pid, libc::SIGSTOP);
        Some((pid, now + chaos.stop_ms * 1_000_000))
    } else {
        signal(pid, libc::SIGKILL);
        None
    };
    Stage::Injected {
        before: Box::new(before),
        stopped,
    }
}

/// Notes detection and recovery in `sensation`; whether recovery is seen.
fn recovered(
    plan: &EpisodePlan,
    before: &Sensation,
    sensation: &Sensation,
    observed: &mut Observed,
) -> bool {
    let fault_ns = observed.fault_ns.unwrap_or(0);
    let ms = |ns: u64| ns.saturating_sub(fault_ns) as f64 / 1e6;
    let now = monotonic_ns();
    if plan.fault == "kill-world" {
        if sensation.epoch != before.epoch {
            observed.recover_ms = Some(ms(now));
            return true;
        }
        return false;
    }
    let me = sensation.robots[plan.robot];
    let back = me.alive == 1 && me.incarnation != before.robots[plan.robot].incarnation;
    // A robot respawned sooner than its dead node was seen is declared dead and rejoins
    // within one tick: the team never sees it dead, only one incarnation on.
    if (me.alive == 0 || back) && observed.detect_ms.is_none() {
        observed.detect_ms = Some(ms(now));
    }
    if back && observed.recover_ms.is_none() {
        observed.recover_ms = Some(ms(now));
    }
    observed.recover_ms.is_some()
}
