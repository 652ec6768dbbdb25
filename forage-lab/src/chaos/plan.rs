//! What a chaos campaign is and what it reports: the campaign's settings, one episode's
//! plan and row, the campaign's outcome, and the supervisor process of an episode.

use std::process::Child;
use std::time::{Duration, Instant};

use serde::Serialize;
use world_server::scenario::ScenarioSpec;

use crate::launcher;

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
pub(super) const EPISODE_TIMEOUT: Duration = Duration::from_secs(180);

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
    /// iceoryx2 files of the episode's namespace left once the supervisor ended.
    pub leftover_files: usize,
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
    pub rejoins: usize,
    pub restarts: usize,
    pub rejoined_and_worked: usize,
    pub leftover_files: usize,
    pub detect_ms_p50: Option<f64>,
    pub detect_ms_p99: Option<f64>,
    pub recover_ms_p50: Option<f64>,
    pub recover_ms_p99: Option<f64>,
    pub completion_s_mean: f64,
}

/// One episode of a campaign: its layout seed, fault, fault tick and target robot.
pub(super) struct EpisodePlan {
    pub seed: u64,
    pub fault: String,
    pub tick: u64,
    pub robot: usize,
    pub tag: String,
}

/// The supervisor of one episode: killed and reaped if the episode is abandoned.
pub(super) struct Supervised(pub Child);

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
