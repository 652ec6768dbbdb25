//! The team's latency profile: spans at every stage of a tick, and the flights of its
//! messages, in every process, on the one clock they share.
//!
//! Every process of a host reads the same `CLOCK_MONOTONIC` (`protocol::clock`), so a
//! world-server's span and a robot's line up without any offset, and a message's flight
//! is its receipt time minus the stamp its sender wrote.
//!
//! - **Spans** are tracing spans of target [`TARGET`] at TRACE level:
//!   `let _span = tracing::trace_span!(target: "profile", "plan").entered();`. A process
//!   that is not profiled has them as disabled callsites: nothing is recorded and the
//!   cost is one relaxed load. A profiled one ([`crate::init_profiled`]) records each
//!   span's start and duration on its thread's track; the stages' histograms are built
//!   from them when the part is taken. A tracing span costs several hundred ns when
//!   recorded here (most of it the span registry's bookkeeping and the per-layer
//!   filters: `cargo run --release -p telemetry --example span_cost on`), so the stages
//!   of every tick (physics, publish, decide, …) use [`span`] instead, which records the
//!   same into the same place for the price of two reads of the span clock (the CPU's
//!   time-stamp counter where the kernel keeps `CLOCK_MONOTONIC` on it, converted when
//!   the part is taken: `span_clock`) and a push onto the thread's own batch (the
//!   process's lock is taken once per 1 024 records, and the process keeps them packed,
//!   a few bytes each: `packed`); the brain's
//!   (a plan, NP, DP: once per plan, in a library that knows only tracing) are tracing
//!   spans.
//! - **Flights** ([`flight_to`], with the receipt read by [`receipt`] on the span clock;
//!   [`flight`] where both ends are `CLOCK_MONOTONIC`) are a message's time from its stamp
//!   to its receipt (or a tick's, from its publication to its last command): a histogram
//!   of the stage, and a bar on the receiver's track.
//! - **By turns** ([`turn_is_profiled`], `--profile-by-turns N`): every process records
//!   for N ticks, then not for N, from the tick alone, so that one episode holds
//!   profiled and unprofiled ticks side by side: what the profile costs, measured
//!   without the drift between two runs.
//! - Each profiled process writes one **part**, `DIR/parts/<process>.json`, when its
//!   [`ProfileGuard`] is finished (or dropped); [`merge`] then makes the team's files of
//!   `DIR`: `trace.json` (Chrome trace events, one track per process, for Perfetto),
//!   `latency.csv` and `latency.md`.
//!
//! Histograms are HdrHistograms with 3 significant digits (values within 0.1 % of the
//! truth), from 1 ns to an hour: percentiles without sorting the samples.

mod packed;
mod part;
mod process;
mod recorder;
mod report;
mod span_clock;

use std::path::{Path, PathBuf};

pub use part::{Deadline, Part, RunMeta};
pub use process::{Process, PARTS_DIR, TARGET};
pub use recorder::{
    flight, flight_to, follow_turn, is_on, reads_counter, receipt, set_recording, span,
    turn_is_profiled, Receipt, SpanGuard, StageLayer, TURN_TICKS,
};
pub use report::{merge, merge_into, Report, StageStats, STAGES};

/// Where a process writes its part, checked before it starts.
#[derive(Debug, Clone)]
pub struct Profile {
    part: PathBuf,
    process: Process,
}

impl Profile {
    /// The profile of `process` into directory `dir`, checked but not created: the part
    /// is written (and `dir/parts/` created) only when the process ends, so a run that
    /// only checks its flags leaves nothing. The file is named after the process and its
    /// pid: a restarted process adds its part beside its predecessor's. The error names
    /// the directory and why it cannot be used.
    pub fn new(dir: &Path, process: Process) -> Result<Self, String> {
        let unusable =
            |why: String| format!("--profile {}: cannot create it: {why}", dir.display());
        // The nearest part of the path that exists must be a directory.
        let existing = dir
            .ancestors()
            .find(|a| a.as_os_str().is_empty() || a.exists());
        if let Some(existing) = existing.filter(|a| !a.as_os_str().is_empty()) {
            if !existing.is_dir() {
                return Err(unusable(format!(
                    "{} is not a directory",
                    existing.display()
                )));
            }
        }
        let name = format!("{}.{}.json", process.file_stem(), std::process::id());
        let part = dir.join(PARTS_DIR).join(name);
        Ok(Self { part, process })
    }

    /// Starts recording: the layer to install, and the guard that writes the part.
    pub fn start(self) -> (StageLayer, ProfileGuard) {
        let (layer, recorder) = StageLayer::new_global();
        let guard = ProfileGuard {
            part: self.part,
            process: self.process,
            recorder,
            written: false,
        };
        (layer, guard)
    }
}

/// The filter of the profile layer: profile spans only, at every level.
pub fn filter() -> tracing_subscriber::filter::Targets {
    tracing_subscriber::filter::Targets::new().with_target(TARGET, tracing::Level::TRACE)
}

/// Writes the process's part when finished, or else when dropped (then without the run's
/// parameters): a process that ends on an error still leaves what it measured.
pub struct ProfileGuard {
    part: PathBuf,
    process: Process,
    recorder: recorder::Shared,
    written: bool,
}

impl ProfileGuard {
    /// Stops recording and writes the part, with the run's parameters and deadlines.
    pub fn finish(mut self, meta: RunMeta) -> Result<PathBuf, String> {
        self.write(meta)
    }

    fn write(&mut self, meta: RunMeta) -> Result<PathBuf, String> {
        self.written = true;
        let part = recorder::take(&self.recorder, &self.process, meta);
        part.write(&self.part)?;
        Ok(self.part.clone())
    }
}

impl Drop for ProfileGuard {
    fn drop(&mut self) {
        // A process that recorded nothing (it only checked its flags, or refused them)
        // leaves no part.
        if !self.written && recorder::has_records(&self.recorder) {
            // Nobody to tell but the log: the part is what was asked for.
            if let Err(e) = self.write(RunMeta::default()) {
                tracing::warn!("writing the profile: {e}");
            }
        }
    }
}
