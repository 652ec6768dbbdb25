//! What a profiled process records: the spans' starts and durations per thread, and a
//! histogram per stage (span name or flight), behind one lock taken once per span.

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

/// What one process has recorded.
pub(crate) struct State {
    /// Every stage seen, with its histogram: a handful, looked up by address first (one
    /// name is one literal), then by text.
    stages: Vec<(&'static str, Histogram<u64>)>,
    spans: Vec<SpanRecord>,
    dropped_spans: u64,
    threads: Vec<(u32, String)>,
}

impl State {
    fn new() -> Self {
        Self {
            stages: Vec::new(),
            spans: Vec::with_capacity(1 << 16),
            dropped_spans: 0,
            threads: Vec::new(),
        }
    }

    /// The index of stage `name`, added if new.
    fn stage(&mut self, name: &'static str) -> usize {
        let same =
            |n: &&'static str| std::ptr::eq(n.as_ptr(), name.as_ptr()) && n.len() == name.len();
        if let Some(index) = self.stages.iter().position(|(n, _)| same(n)) {
            return index;
        }
        if let Some(index) = self.stages.iter().position(|(n, _)| *n == name) {
            return index;
        }
        let histogram = Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid histogram bounds");
        self.stages.push((name, histogram));
        self.stages.len() - 1
    }

    fn record(&mut self, name: &'static str, start_ns: u64, end_ns: u64, flight: bool) {
        let duration = end_ns.saturating_sub(start_ns);
        let name_index = self.stage(name);
        self.stages[name_index].1.saturating_record(duration.max(1));
        if self.spans.len() >= MAX_SPANS {
            self.dropped_spans += 1;
            return;
        }
        let thread = self.thread();
        self.spans.push(SpanRecord {
            name: name_index as u32,
            thread,
            start_ns,
            duration_ns: duration,
            flight,
        });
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
static GLOBAL: OnceLock<Shared> = OnceLock::new();

thread_local! {
    static THREAD: Cell<Option<u32>> = const { Cell::new(None) };
    /// The spans this thread has entered and not left: (span id, start).
    static ENTERED: RefCell<Vec<(u64, u64)>> = const { RefCell::new(Vec::new()) };
}

/// Whether this process is being profiled.
pub fn is_on() -> bool {
    ON.load(Ordering::Relaxed)
}

/// Records a flight of `stage`: something sent (stamped) at `sent_ns` and received at
/// `received_ns`, both `protocol::clock::monotonic_ns`. Does nothing when the process is
/// not profiled, nor for a stamp that is not from this host's clock (zero, or later than
/// its receipt).
pub fn flight(stage: &'static str, sent_ns: u64, received_ns: u64) {
    if !is_on() || sent_ns == 0 || sent_ns > received_ns {
        return;
    }
    if let Some(shared) = GLOBAL.get() {
        lock(shared).record(stage, sent_ns, received_ns, true);
    }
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
        let end = monotonic_ns();
        if let Some(shared) = GLOBAL.get() {
            lock(shared).record(self.name, self.start_ns, end, false);
        }
    }
}

fn lock(shared: &Shared) -> std::sync::MutexGuard<'_, State> {
    // A thread that panicked while recording leaves whole records: go on with them.
    shared
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Whether anything was recorded.
pub(crate) fn has_records(shared: &Shared) -> bool {
    !lock(shared).stages.is_empty()
}

/// Stops recording, and hands what was recorded over as the part of `process`.
pub(crate) fn take(shared: &Shared, process: &Process, meta: RunMeta) -> Part {
    ON.store(false, Ordering::Relaxed);
    let state = std::mem::replace(&mut *lock(shared), State::new());
    Part::new(
        process,
        state.stages,
        state.spans,
        state.dropped_spans,
        state.threads,
        meta,
    )
}

/// The tracing layer that records profile spans (install it with [`super::filter`]).
pub struct StageLayer {
    shared: Shared,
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
        lock(&self.shared).record(metadata.name(), start, end, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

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
        let state = lock(&shared);
        assert_eq!(state.spans.len(), 6);
        let stage = |name: &str| &state.stages.iter().find(|(n, _)| *n == name).unwrap().1;
        assert_eq!(stage("outer").len(), 3);
        assert_eq!(stage("inner").len(), 3);
        assert_eq!(state.stages.len(), 2, "not the other target's span");
        assert!(stage("inner").min() >= 1_000_000, "slept 1 ms");
        for pair in state.spans.chunks(2) {
            // The inner span closes first and lies inside the outer one.
            let (inner, outer) = (&pair[0], &pair[1]);
            assert_eq!(state.stages[inner.name as usize].0, "inner");
            assert!(outer.start_ns <= inner.start_ns);
            assert!(inner.start_ns + inner.duration_ns <= outer.start_ns + outer.duration_ns);
        }
    }
}
