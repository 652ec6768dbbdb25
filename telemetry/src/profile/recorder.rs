//! What a profiled process records: the spans' starts and durations per thread, batched
//! per thread (the process's lock is taken once per batch), and a histogram per stage
//! (span name or flight), built from them when the part is taken.

use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use hdrhistogram::Histogram;
use protocol::clock::monotonic_ns;
use tracing::span::Id;
use tracing::Subscriber;
use tracing_subscriber::layer::Context;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::Layer;

use super::part::{Part, RunMeta, SpanRecord};
use super::process::Process;

/// Spans kept for the trace, per process; beyond it they still count in the histograms.
/// At about 10 spans a tick per process it holds the longest episodes (100 k ticks).
const MAX_SPANS: usize = 1 << 20;

/// The largest value a histogram holds, ns: an hour. Longer ones count as an hour.
const MAX_NS: u64 = 3_600_000_000_000;

pub(crate) type Shared = Arc<Mutex<State>>;

/// What one process has recorded. Recording is on every tick's path, often with caches
/// that another process has just cooled, so it touches little: the stage's name in a
/// short list, then the end of the span list. The histograms are built from the spans
/// when the part is taken; only spans beyond the list's capacity go straight into one.
pub(crate) struct State {
    /// Every stage seen, in the order first seen: a handful, looked up by address first
    /// (one name is one literal), then by text.
    names: Vec<&'static str>,
    spans: Vec<SpanRecord>,
    /// Per stage, the spans beyond `MAX_SPANS` (created when the list is full).
    overflow: Vec<Option<Histogram<u64>>>,
    dropped_spans: u64,
    threads: Vec<(u32, String)>,
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid histogram bounds")
}

impl State {
    fn new() -> Self {
        Self {
            names: Vec::new(),
            spans: Vec::with_capacity(1 << 16),
            overflow: Vec::new(),
            dropped_spans: 0,
            threads: Vec::new(),
        }
    }

    /// The index of stage `name`, added if new.
    fn stage(&mut self, name: &'static str) -> usize {
        let same =
            |n: &&'static str| std::ptr::eq(n.as_ptr(), name.as_ptr()) && n.len() == name.len();
        if let Some(index) = self.names.iter().position(same) {
            return index;
        }
        if let Some(index) = self.names.iter().position(|n| *n == name) {
            return index;
        }
        self.names.push(name);
        self.names.len() - 1
    }

    /// Records a span (or a flight) on track `thread`.
    fn record(
        &mut self,
        thread: u32,
        name: &'static str,
        start_ns: u64,
        end_ns: u64,
        flight: bool,
    ) {
        let duration = end_ns.saturating_sub(start_ns);
        let name_index = self.stage(name);
        if self.spans.len() >= MAX_SPANS {
            self.dropped_spans += 1;
            if self.overflow.len() <= name_index {
                self.overflow.resize_with(name_index + 1, || None);
            }
            self.overflow[name_index]
                .get_or_insert_with(histogram)
                .saturating_record(duration.max(1));
            return;
        }
        self.spans.push(SpanRecord {
            name: name_index as u32,
            thread,
            start_ns,
            duration_ns: duration,
            flight,
        });
    }

    /// Every stage with its histogram, in the order first seen: the spans' durations and
    /// the overflow's.
    fn histograms(&mut self) -> Vec<(&'static str, Histogram<u64>)> {
        let mut stages: Vec<_> = self.names.iter().map(|&name| (name, histogram())).collect();
        for span in &self.spans {
            stages[span.name as usize]
                .1
                .saturating_record(span.duration_ns.max(1));
        }
        for (index, overflow) in self.overflow.iter_mut().enumerate() {
            if let Some(overflow) = overflow.take() {
                let _ = stages[index].1.add(overflow);
            }
        }
        stages
    }

    /// This thread's track id, named after the thread the first time it records. Threads
    /// of one name share a track (the planner's thread, started anew for every plan, one
    /// at a time).
    fn thread(&mut self) -> u32 {
        THREAD.with(|id| {
            if let Some(id) = id.get() {
                return id;
            }
            let current = std::thread::current();
            let named = current.name().map(str::to_owned);
            let track = named
                .as_ref()
                .and_then(|name| self.threads.iter().find(|(_, n)| n == name))
                .map(|&(track, _)| track);
            let track = track.unwrap_or_else(|| {
                let new = NEXT_THREAD.fetch_add(1, Ordering::Relaxed);
                let name = named.unwrap_or_else(|| format!("thread {new}"));
                self.threads.push((new, name));
                new
            });
            id.set(Some(track));
            track
        })
    }
}

static NEXT_THREAD: AtomicU32 = AtomicU32::new(0);
static ON: AtomicBool = AtomicBool::new(false);
/// Set once the part is taken: recording never starts again.
static TAKEN: AtomicBool = AtomicBool::new(false);
static GLOBAL: OnceLock<Shared> = OnceLock::new();

/// The records a thread keeps before it takes the process's lock, once for all of them.
const BATCH: usize = 256;

/// One span or flight, as [`span`] and [`flight`] hand it over.
struct Pending {
    name: &'static str,
    start_ns: u64,
    end_ns: u64,
    flight: bool,
}

/// A thread's records not yet in the process's [`State`], and its track: what keeps the
/// lock (and the state's memory) off every tick's path. Flushed when full, when the part
/// is taken (the taking thread's), and when its thread ends.
struct Batch {
    track: Option<u32>,
    records: Vec<Pending>,
}

impl Batch {
    fn push(&mut self, shared: &Shared, record: Pending) {
        if self.track.is_none() {
            // Once per thread, while it can still be named.
            self.track = Some(lock(shared).thread());
            self.records.reserve(BATCH);
        }
        self.records.push(record);
        if self.records.len() >= BATCH {
            self.flush(shared);
        }
    }

    fn flush(&mut self, shared: &Shared) {
        let Some(track) = self.track else {
            return;
        };
        if self.records.is_empty() {
            return;
        }
        let mut state = lock(shared);
        for r in self.records.drain(..) {
            state.record(track, r.name, r.start_ns, r.end_ns, r.flight);
        }
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        if let Some(shared) = GLOBAL.get() {
            self.flush(shared);
        }
    }
}

/// Hands a record to this thread's batch (dropped if the thread is being torn down).
fn hand_over(record: Pending) {
    if let Some(shared) = GLOBAL.get() {
        let _ = BATCHED.try_with(|batch| batch.borrow_mut().push(shared, record));
    }
}

/// Moves this thread's batch into the process's state.
fn flush_this_thread(shared: &Shared) {
    let _ = BATCHED.try_with(|batch| batch.borrow_mut().flush(shared));
}

thread_local! {
    static THREAD: Cell<Option<u32>> = const { Cell::new(None) };
    static BATCHED: RefCell<Batch> = const {
        RefCell::new(Batch {
            track: None,
            records: Vec::new(),
        })
    };
    /// The spans this thread has entered and not left: (span id, start).
    static ENTERED: RefCell<Vec<(u64, u64)>> = const { RefCell::new(Vec::new()) };
}

/// Whether this process is being profiled.
pub fn is_on() -> bool {
    ON.load(Ordering::Relaxed)
}

/// `--profile-by-turns`: the ticks of a turn.
pub const TURN_TICKS: std::ops::RangeInclusive<u64> = 1..=1_000_000;

/// Whether tick `tick` is profiled in a run profiled by turns of `every` ticks
/// (`--profile-by-turns`): the first turn is, the next is not, and so on. Every process
/// of a team computes the same from the tick alone, so that a team's profiled and
/// unprofiled ticks interleave within one episode: the fairest measure of what the
/// profile costs on a machine whose speed drifts from one run to the next.
pub fn turn_is_profiled(tick: u64, every: u64) -> bool {
    every == 0 || (tick / every).is_multiple_of(2)
}

/// Records from now on, or not, in a process whose profile has started (elsewhere it
/// does nothing): what `--profile-by-turns` calls at every tick. A span that started
/// while recording is still recorded when it ends.
pub fn set_recording(on: bool) {
    if GLOBAL.get().is_some() && !TAKEN.load(Ordering::Relaxed) {
        ON.store(on, Ordering::Relaxed);
    }
}

/// Records, or not, as the turn of tick `tick` says (`--profile-by-turns`, turns of
/// `every` ticks): what every process of a team calls as a tick begins.
pub fn follow_turn(tick: u64, every: u64) {
    set_recording(turn_is_profiled(tick, every));
}

/// The receipt time of a message, for its [`flight`]: the clock, read only while
/// recording (0 otherwise, which `flight` ignores).
pub fn receipt_ns() -> u64 {
    if is_on() {
        monotonic_ns()
    } else {
        0
    }
}

/// Records a flight of `stage`: something sent (stamped) at `sent_ns` and received at
/// `received_ns`, both `protocol::clock::monotonic_ns`. Does nothing when the process is
/// not profiled, nor for a stamp that is not from this host's clock (zero, or later than
/// its receipt).
pub fn flight(stage: &'static str, sent_ns: u64, received_ns: u64) {
    if !is_on() || sent_ns == 0 || sent_ns > received_ns {
        return;
    }
    hand_over(Pending {
        name: stage,
        start_ns: sent_ns,
        end_ns: received_ns,
        flight: true,
    });
}

/// Starts a span of `name` on this thread's track, recorded when the guard drops: what a
/// profile tracing span records, at a fraction of its cost (no span registry), for the
/// stages of every tick. Off, it is one relaxed load.
pub fn span(name: &'static str) -> SpanGuard {
    let start_ns = if is_on() { monotonic_ns() } else { 0 };
    SpanGuard { name, start_ns }
}

/// A running [`span`].
#[must_use = "the span ends when the guard drops"]
pub struct SpanGuard {
    name: &'static str,
    /// Zero when the process is not profiled.
    start_ns: u64,
}

impl Drop for SpanGuard {
    fn drop(&mut self) {
        if self.start_ns == 0 {
            return;
        }
        hand_over(Pending {
            name: self.name,
            start_ns: self.start_ns,
            end_ns: monotonic_ns(),
            flight: false,
        });
    }
}

fn lock(shared: &Shared) -> std::sync::MutexGuard<'_, State> {
    // A thread that panicked while recording leaves whole records: go on with them.
    shared
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Whether anything was recorded (this thread's batch included).
pub(crate) fn has_records(shared: &Shared) -> bool {
    flush_this_thread(shared);
    !lock(shared).names.is_empty()
}

/// Stops recording, and hands what was recorded over as the part of `process`: this
/// thread's batch, and the others' that were full or whose threads ended (a thread still
/// running keeps its last, unflushed records).
pub(crate) fn take(shared: &Shared, process: &Process, meta: RunMeta) -> Part {
    TAKEN.store(true, Ordering::Relaxed);
    ON.store(false, Ordering::Relaxed);
    flush_this_thread(shared);
    let mut state = std::mem::replace(&mut *lock(shared), State::new());
    let stages = state.histograms();
    Part::new(
        process,
        stages,
        state.spans,
        state.dropped_spans,
        state.threads,
        meta,
    )
}

/// The tracing layer that records profile spans (install it with [`super::filter`]).
pub struct StageLayer {
    shared: Shared,
    /// The process's layer records only while recording is on ([`set_recording`]).
    gated: bool,
}

impl StageLayer {
    /// The process's layer, which [`flight`] records into too. A process has one.
    pub(crate) fn new_global() -> (Self, Shared) {
        let shared = GLOBAL
            .get_or_init(|| Arc::new(Mutex::new(State::new())))
            .clone();
        ON.store(true, Ordering::Relaxed);
        (
            Self {
                shared: shared.clone(),
                gated: true,
            },
            shared,
        )
    }

    /// A layer of its own, not the process's (for tests under a scoped subscriber).
    #[cfg(test)]
    pub(crate) fn new_local() -> (Self, Shared) {
        let shared = Arc::new(Mutex::new(State::new()));
        (
            Self {
                shared: shared.clone(),
                gated: false,
            },
            shared,
        )
    }
}

impl<S> Layer<S> for StageLayer
where
    S: Subscriber + for<'a> LookupSpan<'a>,
{
    fn on_enter(&self, id: &Id, _ctx: Context<'_, S>) {
        // Not entered, not recorded: `on_exit` finds no start.
        if self.gated && !is_on() {
            return;
        }
        let start = monotonic_ns();
        ENTERED.with(|entered| entered.borrow_mut().push((id.into_u64(), start)));
    }

    fn on_exit(&self, id: &Id, ctx: Context<'_, S>) {
        let end = monotonic_ns();
        let key = id.into_u64();
        let start = ENTERED.with(|entered| {
            let mut entered = entered.borrow_mut();
            let at = entered.iter().rposition(|&(span, _)| span == key)?;
            Some(entered.remove(at).1)
        });
        let (Some(start), Some(metadata)) = (start, ctx.metadata(id)) else {
            return;
        };
        let mut state = lock(&self.shared);
        let track = state.thread();
        state.record(track, metadata.name(), start, end, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn spans_beyond_the_list_s_capacity_still_count_in_their_histogram() {
        let mut state = State::new();
        for at in 0..MAX_SPANS as u64 + 5 {
            state.record(0, "tick", at, at + 7, false);
        }
        state.record(0, "other", 0, 3, true);
        assert_eq!(state.spans.len(), MAX_SPANS);
        assert_eq!(state.dropped_spans, 6);
        let stages = state.histograms();
        assert_eq!(stages[0].0, "tick");
        assert_eq!(
            stages[0].1.len(),
            MAX_SPANS as u64 + 5,
            "every span counted"
        );
        assert_eq!(stages[0].1.max(), 7);
        assert_eq!((stages[1].0, stages[1].1.len()), ("other", 1));
    }

    #[test]
    fn every_batch_reaches_the_part_from_a_thread_that_ended_and_from_the_taking_one() {
        // The only test here on the process's own recorder (it turns profiling on).
        let (_layer, shared) = StageLayer::new_global();
        std::thread::Builder::new()
            .name("worker".into())
            .spawn(|| {
                for _ in 0..3 {
                    let _span = span("worked");
                }
            })
            .unwrap()
            .join()
            .unwrap();
        for at in 1..=(BATCH as u64 + 2) {
            flight("heard", at, at + 1);
        }
        assert!(has_records(&shared));
        let part = take(&shared, &Process::World, RunMeta::default());
        let count = |stage: &str| -> u64 { part.stages[stage].iter().map(|&(_, n)| n).sum() };
        assert_eq!(count("worked"), 3, "flushed when its thread ended");
        assert_eq!(
            count("heard"),
            BATCH as u64 + 2,
            "a full batch, then the rest"
        );
        assert_eq!(part.spans.len(), BATCH + 5);
        assert!(!is_on(), "taking the part stops recording");
        set_recording(true);
        assert!(!is_on(), "for good");
    }

    #[test]
    fn turns_alternate_from_a_profiled_first_turn_and_zero_profiles_every_tick() {
        let turns: Vec<bool> = (0..8).map(|tick| turn_is_profiled(tick, 2)).collect();
        assert_eq!(turns, [true, true, false, false, true, true, false, false]);
        assert!((0..100).all(|tick| turn_is_profiled(tick, 0)));
        assert!(turn_is_profiled(u64::MAX - 1, 1) != turn_is_profiled(u64::MAX, 1));
    }

    #[test]
    fn spans_are_recorded_with_their_durations_and_nothing_else_is() {
        let (layer, shared) = StageLayer::new_local();
        let subscriber =
            tracing_subscriber::registry().with(layer.with_filter(super::super::filter()));
        tracing::subscriber::with_default(subscriber, || {
            for _ in 0..3 {
                let _outer = tracing::trace_span!(target: "profile", "outer").entered();
                let _inner = tracing::trace_span!(target: "profile", "inner").entered();
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            // Another target is not a profile span.
            let _other = tracing::info_span!("not-profiled").entered();
        });
        let mut state = lock(&shared);
        assert_eq!(state.spans.len(), 6);
        let stages = state.histograms();
        let stage = |name: &str| &stages.iter().find(|(n, _)| *n == name).unwrap().1;
        assert_eq!(stage("outer").len(), 3);
        assert_eq!(stage("inner").len(), 3);
        assert_eq!(stages.len(), 2, "not the other target's span");
        assert!(stage("inner").min() >= 1_000_000, "slept 1 ms");
        for pair in state.spans.chunks(2) {
            // The inner span closes first and lies inside the outer one.
            let (inner, outer) = (&pair[0], &pair[1]);
            assert_eq!(stages[inner.name as usize].0, "inner");
            assert!(outer.start_ns <= inner.start_ns);
            assert!(inner.start_ns + inner.duration_ns <= outer.start_ns + outer.duration_ns);
        }
    }
}
