//! What a profiled process records: each thread's spans and flights, handed over to the
//! process in batches (its lock is taken once per batch) and kept packed (`packed`), and
//! turned into the part's spans and stage histograms only when the part is taken.

use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use hdrhistogram::Histogram;
use tracing::span::Id;
use tracing::Subscriber;
use tracing_subscriber::layer::Context;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::Layer;

use super::packed::{Kind, Packed, Raw};
use super::part::{Part, RunMeta, SpanRecord};
use super::process::Process;
use protocol::clock::monotonic_ns;

use super::span_clock::{Anchor, Conversion, Source, ANCHOR_EVERY_NS};

/// Spans kept for the trace, per process; beyond it they still count in the histograms.
/// At about 10 spans a tick per process it holds the longest episodes (100 k ticks).
const MAX_SPANS: usize = 1 << 20;

/// The largest value a histogram holds, ns: an hour. Longer ones count as an hour.
const MAX_NS: u64 = 3_600_000_000_000;

pub(crate) type Shared = Arc<Mutex<State>>;

/// What one process has recorded. Recording is on every tick's path, often with caches
/// that another process has just cooled, so it does as little as it can: a thread's
/// batch is packed onto its track as it is handed over, and the clock's conversion and
/// the histograms are worked out when the part is taken. Only records beyond the trace's
/// capacity go straight into a histogram.
pub(crate) struct State {
    /// Each thread's records, packed, by track.
    tracks: Vec<(u32, Packed)>,
    /// Records in `tracks`: at most `MAX_SPANS`.
    kept: usize,
    /// The stages' names, in the order first handed in: what a packed record's stage
    /// number indexes.
    names: Vec<&'static str>,
    /// Per stage number, the records beyond `MAX_SPANS` (durations, ns).
    overflow: Vec<(u32, Histogram<u64>)>,
    dropped_spans: u64,
    threads: Vec<(u32, String)>,
    /// The span clock as recording started, and then at most every `ANCHOR_EVERY_NS` as
    /// batches come in: what its counts are converted through.
    anchors: Vec<Anchor>,
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid histogram bounds")
}

/// The number of stage `name` in `names`, added if new. One name is one literal, so
/// stages are looked up by address first, then by text.
fn stage_index(names: &mut Vec<&'static str>, name: &'static str) -> u32 {
    let same = |n: &&'static str| std::ptr::eq(n.as_ptr(), name.as_ptr()) && n.len() == name.len();
    let index = match names.iter().position(same) {
        Some(index) => index,
        None => position_or_push(names, |n| *n == name, || name),
    };
    index as u32
}

/// The index of the first of `items` that `matches`, pushed from `make` if there is none.
fn position_or_push<T>(
    items: &mut Vec<T>,
    matches: impl Fn(&T) -> bool,
    make: impl FnOnce() -> T,
) -> usize {
    items.iter().position(matches).unwrap_or_else(|| {
        items.push(make());
        items.len() - 1
    })
}

/// A record's start and duration in `CLOCK_MONOTONIC` ns; `None` for a flight whose
/// stamp is not from this host's clock (zero, or later than its receipt).
fn in_ns(kind: Kind, start: u64, end: u64, conversion: &Conversion) -> Option<(u64, u64)> {
    let (start, end) = match kind {
        // Both ends converted, so that a span inside another stays inside it.
        Kind::Span => (conversion.ns(start), conversion.ns(end)),
        Kind::Flight => (start, end),
        Kind::Received => (start, conversion.ns(end)),
    };
    let foreign = kind != Kind::Span && (start == 0 || start > end);
    (!foreign).then(|| (start, end.saturating_sub(start)))
}

/// The part's stage numbers, given in the order first seen among the records that count
/// (a stage of foreign flights alone has none), with their histograms.
struct Stages<'a> {
    names: &'a [&'static str],
    /// Per stage number handed in, its number in the part.
    numbers: Vec<Option<u32>>,
    stages: Vec<(&'static str, Histogram<u64>)>,
}

impl<'a> Stages<'a> {
    fn new(names: &'a [&'static str]) -> Self {
        Self {
            names,
            numbers: vec![None; names.len()],
            stages: Vec::new(),
        }
    }

    /// The histogram of stage number `stage` (as handed in), and its number in the part.
    fn of(&mut self, stage: u32) -> (u32, &mut Histogram<u64>) {
        let stages = &mut self.stages;
        let name = self.names[stage as usize];
        let number = *self.numbers[stage as usize].get_or_insert_with(|| {
            stages.push((name, histogram()));
            (stages.len() - 1) as u32
        });
        (number, &mut stages[number as usize].1)
    }
}

impl State {
    fn new() -> Self {
        Self {
            tracks: Vec::new(),
            kept: 0,
            names: Vec::new(),
            overflow: Vec::new(),
            dropped_spans: 0,
            threads: Vec::new(),
            anchors: vec![Anchor::now(source())],
        }
    }

    /// Takes in a thread's batch, recorded on track `track`: packed onto the track while
    /// the trace has room, and beyond it into the stages' histograms.
    fn hand_in(&mut self, track: u32, records: &[Raw]) {
        self.anchor_if_due();
        let room = MAX_SPANS - self.kept;
        let (kept, beyond) = records.split_at(records.len().min(room));
        if !kept.is_empty() {
            let at = position_or_push(
                &mut self.tracks,
                |(t, _)| *t == track,
                || (track, Packed::default()),
            );
            let packed = &mut self.tracks[at].1;
            for raw in kept {
                packed.push(stage_index(&mut self.names, raw.name), raw);
            }
            self.kept += kept.len();
        }
        if !beyond.is_empty() {
            self.count_beyond_capacity(beyond);
        }
    }

    /// Records beyond the trace's capacity: in their stages' histograms only.
    fn count_beyond_capacity(&mut self, records: &[Raw]) {
        let conversion = Conversion::since(source(), &self.anchors);
        for raw in records {
            let Some((_, duration)) = in_ns(raw.kind, raw.start, raw.end, &conversion) else {
                continue;
            };
            self.dropped_spans += 1;
            let stage = stage_index(&mut self.names, raw.name);
            let at = position_or_push(
                &mut self.overflow,
                |(s, _)| *s == stage,
                || (stage, histogram()),
            );
            self.overflow[at].1.saturating_record(duration.max(1));
        }
    }

    /// Anchors the span clock again if the last anchor is `ANCHOR_EVERY_NS` old (the
    /// counter only: `CLOCK_MONOTONIC` needs no conversion).
    fn anchor_if_due(&mut self) {
        let last_ns = self.anchors.last().map_or(0, |anchor| anchor.ns);
        if source() == Source::Counter && monotonic_ns().saturating_sub(last_ns) >= ANCHOR_EVERY_NS
        {
            self.anchors.push(Anchor::now(source()));
        }
    }

    fn has_records(&self) -> bool {
        self.kept > 0 || self.dropped_spans > 0
    }

    /// The stages in the order first met (track by track), each with its histogram, and
    /// the spans on `CLOCK_MONOTONIC` (a span's `name` indexes the stages).
    fn stages_and_spans(self) -> (Vec<(&'static str, Histogram<u64>)>, Vec<SpanRecord>) {
        let conversion = Conversion::since(source(), &self.anchors);
        let mut stages = Stages::new(&self.names);
        let mut spans = Vec::with_capacity(self.kept);
        for (track, packed) in &self.tracks {
            for (stage, kind, start, end) in packed.iter() {
                let Some((start_ns, duration_ns)) = in_ns(kind, start, end, &conversion) else {
                    continue;
                };
                let (name, histogram) = stages.of(stage);
                histogram.saturating_record(duration_ns.max(1));
                spans.push(SpanRecord {
                    name,
                    thread: *track,
                    start_ns,
                    duration_ns,
                    flight: kind != Kind::Span,
                });
            }
        }
        for (stage, overflow) in &self.overflow {
            let _ = stages.of(*stage).1.add(overflow);
        }
        (stages.stages, spans)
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

/// What every record reads, on one cache line: a record on a tick's path often finds the
/// caches cooled by another process, and every line it touches can be a miss.
#[repr(align(64))]
struct Recorder {
    on: AtomicBool,
    /// Set once the part is taken: recording never starts again.
    taken: AtomicBool,
    clock: OnceLock<Source>,
    shared: OnceLock<Shared>,
}

static RECORDER: Recorder = Recorder {
    on: AtomicBool::new(false),
    taken: AtomicBool::new(false),
    clock: OnceLock::new(),
    shared: OnceLock::new(),
};

/// The span clock's source, decided the first time it is asked for.
#[inline]
fn source() -> Source {
    *RECORDER.clock.get_or_init(Source::detect)
}

/// Whether this process's spans read the CPU's time-stamp counter (where the kernel's
/// clocksource is `tsc`) rather than `CLOCK_MONOTONIC`; either way they are written on
/// `CLOCK_MONOTONIC`.
pub fn reads_counter() -> bool {
    source() == Source::Counter
}

/// The records a thread keeps before it takes the process's lock, once for all of them.
const BATCH: usize = 1024;

/// A thread's records not yet in the process's [`State`], and its track: what keeps the
/// lock (and the state's memory) off every tick's path. Handed over when full, when the
/// part is taken (the taking thread's), and when its thread ends; the same memory is
/// written again after, so that what a record touches stays in cache.
struct Batch {
    track: Option<u32>,
    records: Vec<Raw>,
}

impl Batch {
    #[inline]
    fn push(&mut self, shared: &Shared, record: Raw) {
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
        // Taken out while handed in: a panic there loses this batch, as it always did,
        // rather than leaving it to be handed in twice.
        let mut records = std::mem::take(&mut self.records);
        lock(shared).hand_in(track, &records);
        records.clear();
        self.records = records;
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        if let Some(shared) = RECORDER.shared.get() {
            self.flush(shared);
        }
    }
}

/// Hands a record to this thread's batch (dropped if the thread is being torn down).
#[inline]
fn hand_over(record: Raw) {
    if let Some(shared) = RECORDER.shared.get() {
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
#[inline]
pub fn is_on() -> bool {
    RECORDER.on.load(Ordering::Relaxed)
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
    if RECORDER.shared.get().is_some() && !RECORDER.taken.load(Ordering::Relaxed) {
        RECORDER.on.store(on, Ordering::Relaxed);
    }
}

/// Records, or not, as the turn of tick `tick` says (`--profile-by-turns`, turns of
/// `every` ticks): what every process of a team calls as a tick begins.
pub fn follow_turn(tick: u64, every: u64) {
    set_recording(turn_is_profiled(tick, every));
}

/// When a message was received, for its [`flight_to`]: the span clock, read only while
/// recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Receipt(u64);

/// Now, as the receipt of a message (nothing while not recording, which [`flight_to`]
/// then ignores).
#[inline]
pub fn receipt() -> Receipt {
    Receipt(if is_on() { source().now() } else { 0 })
}

/// Records a flight of `stage`: something sent (stamped) at `sent_ns`
/// (`protocol::clock::monotonic_ns`) and received at `received`. Does nothing when the
/// process is not profiled, nor (when the part is taken) for a stamp that is not from
/// this host's clock (zero, or later than its receipt).
#[inline]
pub fn flight_to(stage: &'static str, sent_ns: u64, received: Receipt) {
    if !is_on() || received.0 == 0 {
        return;
    }
    hand_over(Raw {
        name: stage,
        start: sent_ns,
        end: received.0,
        kind: Kind::Received,
    });
}

/// Records a flight of `stage` whose two ends were read from
/// `protocol::clock::monotonic_ns`: sent (stamped) at `sent_ns`, received at
/// `received_ns`. Does nothing when the process is not profiled, nor for a stamp that is
/// not from this host's clock (zero, or later than its receipt).
pub fn flight(stage: &'static str, sent_ns: u64, received_ns: u64) {
    if !is_on() || sent_ns == 0 || sent_ns > received_ns {
        return;
    }
    hand_over(Raw {
        name: stage,
        start: sent_ns,
        end: received_ns,
        kind: Kind::Flight,
    });
}

/// Starts a span of `name` on this thread's track, recorded when the guard drops: what a
/// profile tracing span records, at a fraction of its cost (no span registry), for the
/// stages of every tick: two reads of the span clock and a push onto the thread's batch.
/// Off, it is one relaxed load.
#[inline]
pub fn span(name: &'static str) -> SpanGuard {
    let start = if is_on() { source().now() } else { 0 };
    SpanGuard { name, start }
}

/// A running [`span`].
#[must_use = "the span ends when the guard drops"]
pub struct SpanGuard {
    name: &'static str,
    /// On the span clock; zero when the process is not profiled.
    start: u64,
}

impl Drop for SpanGuard {
    #[inline]
    fn drop(&mut self) {
        if self.start == 0 {
            return;
        }
        hand_over(Raw {
            name: self.name,
            start: self.start,
            end: source().now(),
            kind: Kind::Span,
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
    lock(shared).has_records()
}

/// Stops recording, and hands what was recorded over as the part of `process`: this
/// thread's batch, and the others' that were full or whose threads ended (a thread still
/// running keeps its last, unflushed records).
pub(crate) fn take(shared: &Shared, process: &Process, meta: RunMeta) -> Part {
    RECORDER.taken.store(true, Ordering::Relaxed);
    RECORDER.on.store(false, Ordering::Relaxed);
    flush_this_thread(shared);
    let state = std::mem::replace(&mut *lock(shared), State::new());
    let (dropped_spans, threads) = (state.dropped_spans, state.threads.clone());
    let (stages, spans) = state.stages_and_spans();
    Part::new(process, stages, spans, dropped_spans, threads, meta)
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
        let shared = RECORDER
            .shared
            .get_or_init(|| Arc::new(Mutex::new(State::new())))
            .clone();
        RECORDER.on.store(true, Ordering::Relaxed);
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
        let start = source().now();
        ENTERED.with(|entered| entered.borrow_mut().push((id.into_u64(), start)));
    }

    fn on_exit(&self, id: &Id, ctx: Context<'_, S>) {
        let end = source().now();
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
        let record = Raw {
            name: metadata.name(),
            start,
            end,
            kind: Kind::Span,
        };
        state.hand_in(track, &[record]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn spans_beyond_the_list_s_capacity_still_count_in_their_histogram() {
        let mut state = State::new();
        let flight = |name, at| Raw {
            name,
            start: at + 1,
            end: at + 8,
            kind: Kind::Flight,
        };
        let ticks: Vec<Raw> = (0..MAX_SPANS as u64 + 5)
            .map(|at| flight("tick", at))
            .collect();
        for batch in ticks.chunks(BATCH) {
            state.hand_in(0, batch);
        }
        state.hand_in(
            0,
            &[Raw {
                end: 4,
                ..flight("other", 0)
            }],
        );
        // Beyond the capacity too, but with no stamp: not a flight of this host, and not
        // a dropped span.
        let foreign = Raw {
            start: 0,
            ..flight("foreign", 0)
        };
        state.hand_in(0, &[foreign]);
        assert_eq!(state.kept, MAX_SPANS);
        assert_eq!(state.dropped_spans, 6);
        let (stages, spans) = state.stages_and_spans();
        assert_eq!(spans.len(), MAX_SPANS);
        assert_eq!(stages[0].0, "tick");
        assert_eq!(
            stages[0].1.len(),
            MAX_SPANS as u64 + 5,
            "every span counted"
        );
        assert_eq!(stages[0].1.max(), 7);
        assert_eq!((stages[1].0, stages[1].1.len()), ("other", 1));
        assert_eq!(stages.len(), 2, "no stage for the foreign flight");
    }

    #[test]
    fn a_flight_received_on_the_span_clock_lands_on_the_monotonic_clock_and_a_foreign_stamp_does_not(
    ) {
        let mut state = State::new();
        let source = source();
        let sent_ns = protocol::clock::monotonic_ns();
        std::thread::sleep(std::time::Duration::from_millis(2));
        let received = source.now();
        let flight = |start| Raw {
            name: "heard",
            start,
            end: received,
            kind: Kind::Received,
        };
        // Its own stamp; none; one from a clock ahead of this host's.
        state.hand_in(0, &[flight(sent_ns), flight(0), flight(u64::MAX / 2)]);
        let (stages, spans) = state.stages_and_spans();
        assert_eq!(spans.len(), 1, "{spans:?}");
        assert!(spans[0].flight && spans[0].start_ns == sent_ns);
        // 2 ms of sleep, and at most a few µs more (the conversion is exact to its
        // anchors' brackets; the slack is the time between the reads).
        assert!(spans[0].duration_ns >= 1_999_000, "{:?}", spans[0]);
        assert_eq!(stages.len(), 1);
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
        let state = std::mem::replace(&mut *lock(&shared), State::new());
        let (stages, spans) = state.stages_and_spans();
        assert_eq!(spans.len(), 6);
        let stage = |name: &str| &stages.iter().find(|(n, _)| *n == name).unwrap().1;
        assert_eq!(stage("outer").len(), 3);
        assert_eq!(stage("inner").len(), 3);
        assert_eq!(stages.len(), 2, "not the other target's span");
        assert!(stage("inner").min() >= 1_000_000, "slept 1 ms");
        for pair in spans.chunks(2) {
            // The inner span closes first and lies inside the outer one.
            let (inner, outer) = (&pair[0], &pair[1]);
            assert_eq!(stages[inner.name as usize].0, "inner");
            assert!(outer.start_ns <= inner.start_ns);
            assert!(inner.start_ns + inner.duration_ns <= outer.start_ns + outer.duration_ns);
        }
    }
}
