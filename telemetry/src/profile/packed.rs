//! A thread's records as its process keeps them until the part is taken: packed, each a
//! stage number and kind, then its two times as varints (zigzag LEB128) of their
//! distance from the track's last time on the same clock: 5–7 bytes where the record
//! itself takes 40.
//!
//! Why packed: a profile is written on every tick's path, and a store that grows by 40
//! bytes a record makes the kernel fault in a fresh page every hundred records. That,
//! not the record, was most of what the profile cost a team (docs/PERFORMANCE.md, "A
//! profile that touches less memory"). The encoding is LEB128 from `integer-encoding`;
//! what is written by hand is only which time is measured from which.

use integer_encoding::VarInt;

/// One span or flight as a thread records it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Raw {
    pub name: &'static str,
    pub start: u64,
    pub end: u64,
    pub kind: Kind,
}

/// What a record's times are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A span: both on the span clock.
    Span,
    /// A flight: its stamp and its receipt, both `CLOCK_MONOTONIC` ns.
    Flight,
    /// A flight: its stamp in `CLOCK_MONOTONIC` ns, its receipt on the span clock.
    Received,
}

/// The two clocks a record's times are on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Clock {
    Span = 0,
    Monotonic = 1,
}

impl Kind {
    const BITS: u32 = 2;

    /// The clocks of its start and of its end.
    fn clocks(self) -> (Clock, Clock) {
        match self {
            Kind::Span => (Clock::Span, Clock::Span),
            Kind::Flight => (Clock::Monotonic, Clock::Monotonic),
            Kind::Received => (Clock::Monotonic, Clock::Span),
        }
    }

    fn from_code(code: u64) -> Option<Kind> {
        [Kind::Span, Kind::Flight, Kind::Received]
            .get(usize::try_from(code).ok()?)
            .copied()
    }
}

/// One track's records, packed, in the order they were pushed.
#[derive(Debug, Default)]
pub(crate) struct Packed {
    bytes: Vec<u8>,
    /// The last time written on each clock: what the next is measured from.
    last: [u64; 2],
}

/// The longest packed record: three varints of at most 10 bytes.
const MAX_RECORD_BYTES: usize = 30;

impl Packed {
    /// Appends a record of stage number `stage`.
    pub fn push(&mut self, stage: u32, raw: &Raw) {
        let (start_clock, end_clock) = raw.kind.clocks();
        let tag = (u64::from(stage) << Kind::BITS) | raw.kind as u64;
        let mut last = self.last;
        let start = distance(last[start_clock as usize], raw.start);
        // A span's or a flight's end is measured from its start, on the same clock.
        last[start_clock as usize] = raw.start;
        let end = distance(last[end_clock as usize], raw.end);
        last[end_clock as usize] = raw.end;
        let mut scratch = [0u8; MAX_RECORD_BYTES];
        let mut written = tag.encode_var(&mut scratch);
        written += start.encode_var(&mut scratch[written..]);
        written += end.encode_var(&mut scratch[written..]);
        self.bytes.extend_from_slice(&scratch[..written]);
        // Only once written: the next record is measured from this one.
        self.last = last;
    }

    /// Bytes they take.
    #[cfg(test)]
    pub fn bytes(&self) -> usize {
        self.bytes.len()
    }

    /// The records, as pushed: (stage number, kind, start, end).
    pub fn iter(&self) -> impl Iterator<Item = (u32, Kind, u64, u64)> + '_ {
        let mut rest = self.bytes.as_slice();
        let mut last = [0u64; 2];
        std::iter::from_fn(move || {
            let tag = take::<u64>(&mut rest)?;
            let kind = Kind::from_code(tag & ((1 << Kind::BITS) - 1))?;
            let stage = u32::try_from(tag >> Kind::BITS).ok()?;
            let (start_clock, end_clock) = kind.clocks();
            let start = last[start_clock as usize].wrapping_add_signed(take::<i64>(&mut rest)?);
            last[start_clock as usize] = start;
            let end = last[end_clock as usize].wrapping_add_signed(take::<i64>(&mut rest)?);
            last[end_clock as usize] = end;
            Some((stage, kind, start, end))
        })
        .fuse()
    }
}

/// `to − from`, wrapping: any two times are a distance apart, a stamp of another host's
/// clock (or none) included, and it is short between neighbouring records.
fn distance(from: u64, to: u64) -> i64 {
    to.wrapping_sub(from) as i64
}

/// Reads one varint off the front of `rest`.
fn take<T: VarInt>(rest: &mut &[u8]) -> Option<T> {
    let (value, read) = T::decode_var(rest)?;
    *rest = &rest[read..];
    Some(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(kind: Kind, start: u64, end: u64) -> Raw {
        Raw {
            name: "x",
            start,
            end,
            kind,
        }
    }

    #[test]
    fn records_come_back_as_pushed_whatever_their_times() {
        let records = [
            (0, raw(Kind::Span, 1_000_000_000, 1_000_004_000)),
            // Nested: ends after the first, started before it.
            (1, raw(Kind::Span, 999_999_000, 1_000_005_000)),
            (2, raw(Kind::Received, 7_000_000_000_000, 1_000_090_000)),
            (3, raw(Kind::Flight, 7_000_000_050_000, 7_000_000_080_000)),
            // Foreign stamps: none, one ahead of its receipt, the clocks' extremes.
            (2, raw(Kind::Received, 0, 1_000_100_000)),
            (3, raw(Kind::Flight, u64::MAX, 5)),
            (1, raw(Kind::Span, 0, u64::MAX)),
            (u32::MAX, raw(Kind::Flight, 5, 0)),
        ];
        let mut packed = Packed::default();
        for (stage, record) in &records {
            packed.push(*stage, record);
        }
        let back: Vec<_> = packed.iter().collect();
        let expected: Vec<_> = records
            .iter()
            .map(|(stage, r)| (*stage, r.kind, r.start, r.end))
            .collect();
        assert_eq!(back, expected);
    }

    #[test]
    fn a_tick_s_records_take_a_few_bytes_each() {
        // What a world-server of 3 robots records a tick, in the order it records them
        // (ticks 100 µs apart, the span clock a 2 GHz counter): the wait; rules and
        // physics inside the step; publish; each robot's command and the tick's reaction.
        let mut packed = Packed::default();
        let ticks = 1_000u64;
        for tick in 0..ticks {
            let at = 1_000_000_000 + tick * 200_000;
            let ns = 5_000_000_000 + tick * 100_000;
            packed.push(0, &raw(Kind::Span, at, at + 50_000));
            packed.push(1, &raw(Kind::Span, at + 50_500, at + 51_000));
            packed.push(2, &raw(Kind::Span, at + 51_000, at + 60_000));
            packed.push(3, &raw(Kind::Span, at + 50_400, at + 62_000));
            packed.push(4, &raw(Kind::Span, at + 62_100, at + 75_000));
            for robot in 0..3 {
                let sent = ns + 20_000 + robot * 3_000;
                packed.push(5, &raw(Kind::Received, sent, at + 90_000 + robot * 6_000));
            }
            packed.push(6, &raw(Kind::Received, ns + 37_000, at + 102_000));
        }
        let per_record = packed.bytes() as f64 / (9 * ticks) as f64;
        assert!(per_record <= 7.0, "{per_record} bytes a record");
    }
}
