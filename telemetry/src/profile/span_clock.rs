//! The spans' clock: the CPU's time-stamp counter where the kernel itself keeps
//! `CLOCK_MONOTONIC` on it, otherwise `CLOCK_MONOTONIC`; counts become `CLOCK_MONOTONIC`
//! nanoseconds when the part is taken, so that every process's spans still line up on the
//! clock the messages are stamped with (`protocol::clock`).
//!
//! Why: a span reads the clock twice, on every stage of every tick. Here (a KVM guest
//! whose clocksource is `tsc`) a `clock_gettime` through the vDSO costs about 37 ns and a
//! `rdtsc` about 15. The counter's rate is found from [`Anchor`]s, each a counter read
//! between two `CLOCK_MONOTONIC` reads: one when recording starts, one when the part is
//! taken, and one at most every [`ANCHOR_EVERY_NS`] in between (as a batch is handed in).
//! Each segment between anchors has its own rate (exact to under a part per million for a
//! segment of at least [`ANCHOR_EVERY_NS`]), so a converted time lies within its anchors'
//! uncertainty of `CLOCK_MONOTONIC`, plus what NTP may slew the monotonic clock's rate
//! within one segment.
//!
//! Written here rather than taken from a crate: quanta calibrates by spinning for up to
//! 200 ms in every process as it starts (on a 2-core machine starting 33 processes, that
//! is seconds of a team's start-up) and does not expose the `CLOCK_MONOTONIC` value the
//! merged trace needs; minstant's anchor is the Unix time.
//!
//! The counter is used only where the kernel's clocksource is `tsc`: the kernel has then
//! checked that every CPU's counter runs at one constant rate and in step, which is what
//! a span that starts on one CPU and ends on another needs.

use protocol::clock::monotonic_ns;

/// Where the kernel names its current clocksource.
const CLOCKSOURCE: &str = "/sys/devices/system/clocksource/clocksource0/current_clocksource";

/// Counter reads tried for an anchor: the one with the narrowest `CLOCK_MONOTONIC`
/// bracket is kept (a read that was preempted has a wide one).
const ANCHOR_TRIES: usize = 16;

/// What the span clock reads, decided once per process before its first span (a span's
/// start and end must come from the same clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    /// The CPU's time-stamp counter.
    Counter,
    /// `CLOCK_MONOTONIC` itself.
    Monotonic,
}

impl Source {
    /// The counter where the kernel's clocksource is `tsc`, else `CLOCK_MONOTONIC`.
    pub(crate) fn detect() -> Self {
        let tsc = cfg!(target_arch = "x86_64")
            && std::fs::read_to_string(CLOCKSOURCE).is_ok_and(|source| source.trim() == "tsc");
        if tsc {
            Source::Counter
        } else {
            Source::Monotonic
        }
    }

    /// The span clock now: counter ticks, or `CLOCK_MONOTONIC` ns.
    #[inline]
    pub(crate) fn now(self) -> u64 {
        match self {
            Source::Counter => counter(),
            Source::Monotonic => monotonic_ns(),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[inline]
fn counter() -> u64 {
    // SAFETY: rdtsc reads a register and touches no memory; every x86_64 CPU has it (a
    // process that asked the kernel to forbid it, PR_SET_TSC, gets a SIGSEGV, not
    // undefined behaviour).
    unsafe { std::arch::x86_64::_rdtsc() }
}

#[cfg(not(target_arch = "x86_64"))]
#[inline]
fn counter() -> u64 {
    monotonic_ns()
}

/// A span-clock reading and the `CLOCK_MONOTONIC` time it was taken at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Anchor {
    pub(crate) count: u64,
    /// The middle of the bracket.
    pub(crate) ns: u64,
    /// Half the bracket: how far `ns` may be from the truth.
    pub(crate) uncertainty_ns: u64,
}

impl Anchor {
    /// The span clock (`source`) and `CLOCK_MONOTONIC` now.
    pub(crate) fn now(source: Source) -> Self {
        let read = || {
            let before = monotonic_ns();
            let count = source.now();
            let after = monotonic_ns();
            Anchor {
                count,
                ns: before + (after - before) / 2,
                uncertainty_ns: (after - before).div_ceil(2),
            }
        };
        (0..ANCHOR_TRIES)
            .map(|_| read())
            .min_by_key(|anchor| anchor.uncertainty_ns)
            .expect("at least one try")
    }
}

/// How often, at most, a process anchors its span clock again while it records, ns: a
/// segment this long gives its rate to better than a part per million (two anchors'
/// uncertainties, tens of ns, over 100 ms).
pub(crate) const ANCHOR_EVERY_NS: u64 = 100_000_000;

/// Span-clock counts to `CLOCK_MONOTONIC` ns: piecewise along the straight lines between
/// successive anchors (NTP may slew `CLOCK_MONOTONIC`'s rate during a long run, so one
/// line for the whole run would drift by up to a quarter of the rate change times the
/// run), or the identity when the span clock is `CLOCK_MONOTONIC`.
#[derive(Debug, Clone)]
pub(crate) struct Conversion {
    /// In the order taken (so by count); fewer than two: the identity.
    anchors: Vec<Anchor>,
}

impl Conversion {
    pub(crate) const IDENTITY: Self = Self {
        anchors: Vec::new(),
    };

    /// The conversion through `anchors`, taken in that order.
    pub(crate) fn through(anchors: Vec<Anchor>) -> Self {
        Self { anchors }
    }

    /// The conversion of `source`'s readings through `anchors` and one taken now.
    pub(crate) fn since(source: Source, anchors: &[Anchor]) -> Self {
        match source {
            Source::Counter => {
                let mut anchors = anchors.to_vec();
                anchors.push(Anchor::now(source));
                Self::through(anchors)
            }
            Source::Monotonic => Self::IDENTITY,
        }
    }

    /// `CLOCK_MONOTONIC` ns of span-clock reading `count`: on the line of the segment it
    /// falls in, or of the first or last segment beyond them.
    pub(crate) fn ns(&self, count: u64) -> u64 {
        let anchors = &self.anchors;
        if anchors.len() < 2 {
            return count;
        }
        let after = anchors
            .partition_point(|anchor| anchor.count <= count)
            .clamp(1, anchors.len() - 1);
        on_line(anchors[after - 1], anchors[after], count)
    }
}

/// `count` on the line through `from` and `to`; anchors too close to tell a rate (the
/// same count or the same time) give one ns per count from `from`.
fn on_line(from: Anchor, to: Anchor, count: u64) -> u64 {
    let counts = to.count.saturating_sub(from.count);
    let ns = to.ns.saturating_sub(from.ns);
    let ns_per_count = if counts == 0 || ns == 0 {
        1.0
    } else {
        ns as f64 / counts as f64
    };
    let offset = count as i128 - from.count as i128;
    let converted = from.ns as i128 + (offset as f64 * ns_per_count).round() as i128;
    converted.clamp(0, u64::MAX as i128) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn anchor(count: u64, ns: u64) -> Anchor {
        Anchor {
            count,
            ns,
            uncertainty_ns: 0,
        }
    }

    #[test]
    fn counts_convert_along_the_line_through_the_anchors() {
        // A 2.5 GHz counter: 5 counts per 2 ns.
        let conversion =
            Conversion::through(vec![anchor(1_000, 7_000), anchor(2_501_000, 1_007_000)]);
        assert_eq!(conversion.ns(1_000), 7_000);
        assert_eq!(conversion.ns(2_501_000), 1_007_000);
        assert_eq!(conversion.ns(1_251_000), 507_000, "half way");
        assert_eq!(conversion.ns(0), 6_600, "before the first anchor");
    }

    #[test]
    fn anchors_that_cannot_tell_a_rate_convert_one_to_one() {
        let conversion = Conversion::through(vec![anchor(5, 100), anchor(5, 100)]);
        assert_eq!(conversion.ns(15), 110);
        assert_eq!(Conversion::IDENTITY.ns(123_456), 123_456);
    }

    #[test]
    fn each_segment_between_anchors_has_its_own_rate() {
        // 1 ns a count, then 2 ns a count (a clock slewed between the anchors).
        let conversion = Conversion::through(vec![
            anchor(0, 1_000),
            anchor(1_000, 2_000),
            anchor(2_000, 4_000),
        ]);
        assert_eq!(conversion.ns(500), 1_500);
        assert_eq!(conversion.ns(1_000), 2_000);
        assert_eq!(conversion.ns(1_500), 3_000);
        assert_eq!(
            conversion.ns(3_000),
            6_000,
            "beyond the last: its segment's line"
        );
        let nested = [conversion.ns(900), conversion.ns(1_100)];
        assert!(nested[0] < nested[1], "monotone across a segment's end");
    }

    #[test]
    fn the_span_clock_converts_to_the_monotonic_clock_within_its_anchors_uncertainty() {
        let source = Source::detect();
        let from = Anchor::now(source);
        std::thread::sleep(std::time::Duration::from_millis(20));
        let before = monotonic_ns();
        let count = source.now();
        let after = monotonic_ns();
        std::thread::sleep(std::time::Duration::from_millis(20));
        let to = Anchor::now(source);
        let conversion = match source {
            Source::Counter => Conversion::through(vec![from, to]),
            Source::Monotonic => Conversion::IDENTITY,
        };
        // The converted time is off by at most the anchors' errors (a point between them
        // takes a weighted mean of the two), plus what NTP may have slewed the monotonic
        // clock's rate between them (parts per million: 2 µs is 50 ppm of 40 ms). A
        // wrong rate or offset is off by milliseconds.
        let slack = from.uncertainty_ns + to.uncertainty_ns + 2_000;
        let converted = conversion.ns(count);
        assert!(
            converted + slack >= before && converted <= after + slack,
            "{converted} outside [{before}, {after}] ± {slack} ns ({source:?})"
        );
    }
}
