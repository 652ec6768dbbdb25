//! The fault specification of lossy links (`--link-faults`: rates, delay range, seed)
//! and its draws: one fault at most per `(direction, robot, tick)`, a pure function of the
//! seed and those words.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::bounds::{within, OutOfRange};

/// The flag the spec is given with, named in every parse error.
const FLAG: &str = "--link-faults";
/// The keys of a spec, in the order [`LinkFaults`]'s `Display` writes them.
const KEYS: [&str; 6] = [
    "drop",
    "delay",
    "delay-ticks",
    "duplicate",
    "reorder",
    "seed",
];
/// The shortest delay, ticks: a delay of 0 would be no fault.
pub const MIN_DELAY_TICKS: u64 = 1;
/// The longest delay, ticks; it bounds the memory of both sides.
pub const MAX_DELAY_TICKS: u64 = 16;
/// How many ticks either side remembers per robot: a delay's whole reach, now included.
pub const HISTORY_TICKS: usize = MAX_DELAY_TICKS as usize + 1;
/// Slack on the sum of the rates, for decimal spellings such as 0.2 + 0.1 + 0.7.
const RATE_SUM_SLACK: f64 = 1e-9;

/// The faults of a link: how often each message is dropped, delayed, duplicated or
/// reordered, how long a delay is, and the seed of the draws. The default injects none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkFaults {
    /// Rates in `[0, 1]`; their sum is at most 1, since a message suffers one fault at most.
    pub drop: f64,
    pub delay: f64,
    pub duplicate: f64,
    pub reorder: f64,
    /// The range a delay's length is drawn from, ticks, within
    /// `[MIN_DELAY_TICKS, MAX_DELAY_TICKS]`, minimum first.
    pub delay_ticks: (u64, u64),
    pub seed: u64,
}

impl Default for LinkFaults {
    fn default() -> Self {
        Self {
            drop: 0.0,
            delay: 0.0,
            duplicate: 0.0,
            reorder: 0.0,
            delay_ticks: (1, 3),
            seed: 0,
        }
    }
}

/// Which way a message travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// World → robot.
    Sensation,
    /// Robot → world.
    Command,
}

impl Direction {
    /// The word this direction adds to a draw. Part of the contract between processes:
    /// changing it changes every fault drawn.
    fn word(self) -> u64 {
        match self {
            Direction::Sensation => 1,
            Direction::Command => 2,
        }
    }
}

/// What happens to one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    None,
    Drop,
    /// It arrives this many ticks late.
    Delay(u64),
    Duplicate,
    /// It arrives after the next message.
    Reorder,
}

/// How many faults were injected, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FaultCounts {
    pub dropped: u64,
    pub delayed: u64,
    pub duplicated: u64,
    pub reordered: u64,
}

impl FaultCounts {
    pub(super) fn record(&mut self, fault: Fault) {
        match fault {
            Fault::None => {}
            Fault::Drop => self.dropped += 1,
            Fault::Delay(_) => self.delayed += 1,
            Fault::Duplicate => self.duplicated += 1,
            Fault::Reorder => self.reordered += 1,
        }
    }

    /// Every fault injected.
    pub fn total(&self) -> u64 {
        self.dropped + self.delayed + self.duplicated + self.reordered
    }
}

impl LinkFaults {
    /// Reads a flag value such as `drop=0.2,delay=0.1,delay-ticks=1-3,duplicate=0.05,
    /// reorder=0.05,seed=7`: any subset of the keys, in any order, each at most once;
    /// `delay-ticks` is `MIN-MAX` or a single length. An empty spec or `none` injects no
    /// faults. Errors name the key, the value and what is allowed.
    pub fn parse(spec: &str) -> Result<LinkFaults, String> {
        let spec = spec.trim();
        let mut faults = LinkFaults::default();
        if spec.is_empty() || spec == "none" {
            return Ok(faults);
        }
        let mut seen = Vec::new();
        for entry in spec.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let (key, value) = split_entry(entry)?;
            if seen.contains(&key) {
                return Err(format!("{FLAG}: `{key}` is given twice"));
            }
            seen.push(key);
            faults.set(key, value)?;
        }
        faults.validated()
    }

    /// Sets one key from its written value.
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "drop" => self.drop = parse_rate(key, value)?,
            "delay" => self.delay = parse_rate(key, value)?,
            "duplicate" => self.duplicate = parse_rate(key, value)?,
            "reorder" => self.reorder = parse_rate(key, value)?,
            "delay-ticks" => self.delay_ticks = parse_delay_ticks(value)?,
            "seed" => self.seed = parse_seed(value)?,
            _ => {
                return Err(format!(
                    "{FLAG}: unknown key `{key}`; expected one of: {}",
                    KEYS.join(", ")
                ))
            }
        }
        Ok(())
    }

    /// These faults, if every field is within its bounds (what [`parse`](Self::parse)
    /// checks; for faults built field by field, e.g. from a scenario file).
    pub fn validated(self) -> Result<LinkFaults, String> {
        for (key, rate) in self.rates() {
            within(key, rate, 0.0..=1.0).map_err(|e| out_of_range(&e, &e.value))?;
        }
        check_delay_ticks(self.delay_ticks, &self.written_delay_ticks())?;
        let sum: f64 = self.rates().iter().map(|(_, rate)| rate).sum();
        if sum > 1.0 + RATE_SUM_SLACK {
            return Err(format!(
                "{FLAG}: the rates drop + delay + duplicate + reorder sum to {sum}, more \
                 than 1 (a message suffers at most one fault)"
            ));
        }
        Ok(self)
    }

    /// Whether these faults never inject one.
    pub fn is_none(&self) -> bool {
        self.rates().iter().all(|&(_, rate)| rate <= 0.0)
    }

    fn rates(&self) -> [(&'static str, f64); 4] {
        [
            ("drop", self.drop),
            ("delay", self.delay),
            ("duplicate", self.duplicate),
            ("reorder", self.reorder),
        ]
    }

    fn writes_delay_ticks(&self) -> bool {
        self.delay != 0.0 || self.delay_ticks != LinkFaults::default().delay_ticks
    }

    fn written_delay_ticks(&self) -> String {
        format!("{}-{}", self.delay_ticks.0, self.delay_ticks.1)
    }

    /// The fault of the message of `tick` to or from `robot`: a pure function of the
    /// seed and the three words, so every process draws the same.
    pub fn draw(&self, direction: Direction, robot: usize, tick: u64) -> Fault {
        if self.is_none() {
            return Fault::None;
        }
        let hash = hash_words([self.seed, direction.word(), robot as u64, tick]);
        let u = unit_interval(hash);
        // Each rate takes its slice of [0, 1), in a fixed order; the rest is no fault.
        let mut threshold = 0.0;
        for (kind, rate) in [
            (Fault::Drop, self.drop),
            (Fault::Delay(0), self.delay), // its length is drawn once it is chosen
            (Fault::Duplicate, self.duplicate),
            (Fault::Reorder, self.reorder),
        ] {
            threshold += rate.max(0.0);
            if u < threshold {
                return match kind {
                    Fault::Delay(_) => Fault::Delay(self.delay_length(hash)),
                    other => other,
                };
            }
        }
        Fault::None
    }

    /// A delay's length, from bits of the draw independent of the fault's kind. Clamped
    /// to the bounds even for unvalidated faults: both sides' memory depends on it.
    fn delay_length(&self, hash: u64) -> u64 {
        let min = self.delay_ticks.0.clamp(MIN_DELAY_TICKS, MAX_DELAY_TICKS);
        let max = self.delay_ticks.1.clamp(min, MAX_DELAY_TICKS);
        min + splitmix64(hash ^ DELAY_LENGTH_TAG) % (max - min + 1)
    }
}

/// Writes a spec [`LinkFaults::parse`] reads back as these faults: `none` for the
/// default, else every rate that is not 0, the delay range when there are delays or it
/// is not the default, and the seed.
impl fmt::Display for LinkFaults {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == LinkFaults::default() {
            return f.write_str("none");
        }
        let mut entries = Vec::new();
        for (key, rate) in self.rates() {
            if rate != 0.0 {
                entries.push(format!("{key}={rate}"));
            }
            // In the order of `KEYS`: the delay's range follows its rate.
            if key == "delay" && self.writes_delay_ticks() {
                entries.push(format!("delay-ticks={}", self.written_delay_ticks()));
            }
        }
        entries.push(format!("seed={}", self.seed));
        f.write_str(&entries.join(","))
    }
}

fn split_entry(entry: &str) -> Result<(&str, &str), String> {
    match entry.split_once('=') {
        Some((key, value)) => Ok((key.trim(), value.trim())),
        None => Err(format!(
            "{FLAG}: `{entry}` has no value; expected key=value, e.g. drop=0.2"
        )),
    }
}

/// The error of a value outside its range, as `--link-faults: key=value is outside …`.
fn out_of_range(error: &OutOfRange, written: &str) -> String {
    format!(
        "{FLAG}: {}={written} is outside the allowed range {}",
        error.field, error.allowed
    )
}

fn parse_rate(key: &str, value: &str) -> Result<f64, String> {
    let rate: f64 = value
        .parse()
        .map_err(|_| format!("{FLAG}: {key}={value} is not a number; expected a rate in [0, 1]"))?;
    within(key, rate, 0.0..=1.0).map_err(|e| out_of_range(&e, &e.value))
}

fn parse_delay_ticks(value: &str) -> Result<(u64, u64), String> {
    let not_a_range = || {
        format!(
            "{FLAG}: delay-ticks={value} is not a tick range; expected MIN-MAX within \
             [{MIN_DELAY_TICKS}, {MAX_DELAY_TICKS}], e.g. 1-3"
        )
    };
    let (min, max) = value.split_once('-').unwrap_or((value, value));
    let min = min.trim().parse().map_err(|_| not_a_range())?;
    let max = max.trim().parse().map_err(|_| not_a_range())?;
    check_delay_ticks((min, max), value)
}

fn check_delay_ticks((min, max): (u64, u64), written: &str) -> Result<(u64, u64), String> {
    for end in [min, max] {
        within("delay-ticks", end, MIN_DELAY_TICKS..=MAX_DELAY_TICKS)
            .map_err(|e| out_of_range(&e, written))?;
    }
    if min > max {
        return Err(format!(
            "{FLAG}: delay-ticks={written} is not a tick range: its minimum {min} exceeds \
             its maximum {max}"
        ));
    }
    Ok((min, max))
}

fn parse_seed(value: &str) -> Result<u64, String> {
    value.parse().map_err(|_| {
        format!(
            "{FLAG}: seed={value} is not a number; expected an integer in [0, {}]",
            u64::MAX
        )
    })
}

/// splitmix64's increment, the golden ratio in 64 bits.
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;
/// Starts every draw's hash, so that a draw differs from a plain splitmix64 stream.
const DRAW_TAG: u64 = 0x7468_696e_6b61_6c6b; // "thinkalk"
/// Separates a delay's length from the draw of its kind.
const DELAY_LENGTH_TAG: u64 = 0x6465_6c61_7974_6963; // "delaytic"

/// splitmix64's output function: a bijective mix with full avalanche.
fn splitmix64(word: u64) -> u64 {
    let mut z = word;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A hash of a sequence of words: each word is mixed on its own before it is combined,
/// so that neighbouring ticks or robots draw unrelated values.
pub(super) fn hash_words(words: impl IntoIterator<Item = u64>) -> u64 {
    words.into_iter().fold(DRAW_TAG, |hash, word| {
        splitmix64(hash ^ splitmix64(word.wrapping_add(GOLDEN)))
    })
}

/// The top 53 bits of a hash as a number in `[0, 1)`.
fn unit_interval(hash: u64) -> f64 {
    (hash >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) const FULL: &str =
        "drop=0.2,delay=0.1,delay-ticks=1-3,duplicate=0.05,reorder=0.05,seed=7";

    fn parse_error(spec: &str) -> String {
        LinkFaults::parse(spec).unwrap_err()
    }

    #[test]
    fn a_full_spec_parses_and_displays_back() {
        let faults = LinkFaults::parse(FULL).unwrap();
        let expected = LinkFaults {
            drop: 0.2,
            delay: 0.1,
            duplicate: 0.05,
            reorder: 0.05,
            delay_ticks: (1, 3),
            seed: 7,
        };
        assert_eq!(faults, expected);
        assert_eq!(faults.to_string(), FULL);
        assert!(!faults.is_none());
    }

    #[test]
    fn any_subset_in_any_order_parses_and_round_trips() {
        let subset = LinkFaults::parse(" seed = 3 , reorder=0.5, delay-ticks=4 ").unwrap();
        assert_eq!(subset.reorder, 0.5);
        assert_eq!(subset.delay_ticks, (4, 4));
        assert_eq!((subset.seed, subset.drop, subset.delay), (3, 0.0, 0.0));
        for spec in [
            FULL,
            "reorder=0.05,drop=0.25",
            "delay=1,delay-ticks=16-16",
            "delay-ticks=2-9",
            "seed=18446744073709551615",
            "duplicate=0.000001,seed=1",
            "drop=0.2,delay=0.1,duplicate=0.7",
        ] {
            let faults = LinkFaults::parse(spec).unwrap();
            let written = faults.to_string();
            assert_eq!(
                LinkFaults::parse(&written),
                Ok(faults),
                "{spec} → {written}"
            );
        }
    }

    #[test]
    fn empty_and_none_inject_no_faults_and_display_as_none() {
        for spec in ["", "  ", "none", " none "] {
            let faults = LinkFaults::parse(spec).unwrap();
            assert_eq!(faults, LinkFaults::default(), "{spec:?}");
            assert!(faults.is_none());
        }
        assert_eq!(LinkFaults::default().to_string(), "none");
        assert_eq!(LinkFaults::default().delay_ticks, (1, 3));
        let seeded = LinkFaults::parse("seed=7").unwrap();
        assert!(seeded.is_none(), "a seed alone injects nothing");
        assert_eq!(seeded.to_string(), "seed=7");
        assert_eq!(LinkFaults::parse("seed=7"), Ok(seeded));
    }

    #[test]
    fn rates_outside_zero_one_name_key_value_and_range() {
        assert_eq!(
            parse_error("drop=1.5"),
            "--link-faults: drop=1.5 is outside the allowed range [0, 1]"
        );
        assert_eq!(
            parse_error("reorder=-0.1"),
            "--link-faults: reorder=-0.1 is outside the allowed range [0, 1]"
        );
        assert_eq!(
            parse_error("delay=NaN"),
            "--link-faults: delay=NaN is outside the allowed range [0, 1]"
        );
        assert_eq!(
            parse_error("duplicate=lots"),
            "--link-faults: duplicate=lots is not a number; expected a rate in [0, 1]"
        );
    }

    #[test]
    fn unknown_keys_missing_values_and_repeats_are_refused() {
        assert_eq!(
            parse_error("drop=0.1,x=1"),
            "--link-faults: unknown key `x`; expected one of: drop, delay, delay-ticks, \
             duplicate, reorder, seed"
        );
        assert_eq!(
            parse_error("drop"),
            "--link-faults: `drop` has no value; expected key=value, e.g. drop=0.2"
        );
        assert_eq!(
            parse_error("drop=0.1,drop=0.2"),
            "--link-faults: `drop` is given twice"
        );
    }

    #[test]
    fn delay_ticks_outside_one_sixteen_or_reversed_are_refused() {
        for spec in ["0-3", "2-17", "17"] {
            assert_eq!(
                parse_error(&format!("delay-ticks={spec}")),
                format!("--link-faults: delay-ticks={spec} is outside the allowed range [1, 16]")
            );
        }
        assert_eq!(
            parse_error("delay-ticks=3-1"),
            "--link-faults: delay-ticks=3-1 is not a tick range: its minimum 3 exceeds its \
             maximum 1"
        );
        for bad in ["a-b", "1-2-3", "", "-2", "1.5-2"] {
            let error = parse_error(&format!("delay-ticks={bad}"));
            assert_eq!(
                error,
                format!(
                    "--link-faults: delay-ticks={bad} is not a tick range; expected MIN-MAX \
                     within [1, 16], e.g. 1-3"
                )
            );
        }
    }

    #[test]
    fn bad_seeds_and_rates_summing_past_one_are_refused() {
        assert_eq!(
            parse_error("seed=-1"),
            "--link-faults: seed=-1 is not a number; expected an integer in [0, \
             18446744073709551615]"
        );
        assert_eq!(
            parse_error("drop=0.6,delay=0.5"),
            "--link-faults: the rates drop + delay + duplicate + reorder sum to 1.1, more \
             than 1 (a message suffers at most one fault)"
        );
        // 0.2 + 0.1 + 0.7 is 1.0000000000000002 in binary: still one.
        assert!(LinkFaults::parse("drop=0.2,delay=0.1,duplicate=0.7").is_ok());
    }

    #[test]
    fn faults_built_field_by_field_are_checked_too() {
        let reversed = LinkFaults {
            delay_ticks: (3, 2),
            ..LinkFaults::default()
        };
        assert!(reversed
            .validated()
            .unwrap_err()
            .contains("minimum 3 exceeds"));
        let zero = LinkFaults {
            delay_ticks: (0, 2),
            ..LinkFaults::default()
        };
        assert_eq!(
            zero.validated().unwrap_err(),
            "--link-faults: delay-ticks=0-2 is outside the allowed range [1, 16]"
        );
        let rate = LinkFaults {
            drop: 2.0,
            ..LinkFaults::default()
        };
        assert_eq!(
            rate.validated().unwrap_err(),
            "--link-faults: drop=2 is outside the allowed range [0, 1]"
        );
    }

    // ---- draws

    fn full() -> LinkFaults {
        LinkFaults::parse(FULL).unwrap()
    }

    /// The fraction of each kind over `draws`: drop, delay, duplicate, reorder.
    fn fractions(draws: impl Iterator<Item = Fault>) -> [f64; 4] {
        let mut counts = FaultCounts::default();
        let mut n = 0;
        for fault in draws {
            counts.record(fault);
            n += 1;
        }
        let n = n as f64;
        [
            counts.dropped as f64 / n,
            counts.delayed as f64 / n,
            counts.duplicated as f64 / n,
            counts.reordered as f64 / n,
        ]
    }

    fn assert_rates(measured: [f64; 4], faults: &LinkFaults, what: &str) {
        let expected = [faults.drop, faults.delay, faults.duplicate, faults.reorder];
        for (m, e) in measured.iter().zip(expected) {
            assert!(
                (m - e).abs() < 0.005,
                "{what}: {measured:?} vs {expected:?}"
            );
        }
    }

    #[test]
    fn draws_are_a_pure_function_of_their_inputs() {
        let (a, b) = (full(), full());
        for tick in 0..1000 {
            for direction in [Direction::Sensation, Direction::Command] {
                assert_eq!(a.draw(direction, 3, tick), b.draw(direction, 3, tick));
                assert_eq!(a.draw(direction, 3, tick), a.draw(direction, 3, tick));
            }
        }
    }

    #[test]
    fn draws_reproduce_the_rates_over_ticks_robots_and_directions() {
        let faults = full();
        for direction in [Direction::Sensation, Direction::Command] {
            let over_ticks = (0..100_000).map(|t| faults.draw(direction, 3, t));
            assert_rates(fractions(over_ticks), &faults, "over ticks");
            let over_robots = (0..100_000).map(|r| faults.draw(direction, r, 12));
            assert_rates(fractions(over_robots), &faults, "over robots");
        }
        let other = LinkFaults::parse("drop=0.01,reorder=0.6,seed=99").unwrap();
        let draws = (0..100_000).map(|t| other.draw(Direction::Command, 0, t));
        assert_rates(fractions(draws), &other, "other rates");
    }

    #[test]
    fn delay_lengths_are_uniform_within_their_range() {
        let faults = LinkFaults::parse("delay=1,delay-ticks=2-5").unwrap();
        let mut lengths = [0u32; 17];
        for tick in 0..100_000 {
            match faults.draw(Direction::Sensation, 1, tick) {
                Fault::Delay(ticks) => lengths[ticks as usize] += 1,
                other => panic!("{other:?}"),
            }
        }
        for (ticks, &count) in lengths.iter().enumerate() {
            let fraction = count as f64 / 100_000.0;
            let expected = if (2..=5).contains(&ticks) { 0.25 } else { 0.0 };
            assert!((fraction - expected).abs() < 0.01, "{ticks}: {fraction}");
        }
        let fixed = LinkFaults::parse("delay=1,delay-ticks=16").unwrap();
        assert_eq!(fixed.draw(Direction::Command, 0, 5), Fault::Delay(16));
    }

    /// How often both `a` and `b` hold over 100 000 ticks.
    fn joint(a: impl Fn(u64) -> bool, b: impl Fn(u64) -> bool) -> f64 {
        (0..100_000).filter(|&t| a(t) && b(t)).count() as f64 / 100_000.0
    }

    #[test]
    fn draws_of_other_seeds_directions_robots_and_ticks_are_independent() {
        use Direction::{Command as C, Sensation as S};
        let half = LinkFaults::parse("drop=0.5,seed=1").unwrap();
        let reseeded = LinkFaults {
            seed: 2,
            ..half.clone()
        };
        let dropped = |f: &LinkFaults, d, r, t| f.draw(d, r, t) == Fault::Drop;
        let base = |t| dropped(&half, C, 0, t);
        let fractions = [
            ("seeds", joint(base, |t| dropped(&reseeded, C, 0, t))),
            ("directions", joint(base, |t| dropped(&half, S, 0, t))),
            ("robots", joint(base, |t| dropped(&half, C, 1, t))),
            ("ticks", joint(base, |t| dropped(&half, C, 0, t + 1))),
        ];
        for (what, fraction) in fractions {
            assert!((fraction - 0.25).abs() < 0.01, "{what}: {fraction}");
        }
    }

    #[test]
    fn no_faults_draw_none_and_a_rate_of_one_always_draws_its_fault() {
        let none = LinkFaults::default();
        assert!((0..10_000).all(|t| none.draw(Direction::Command, 2, t) == Fault::None));
        for (spec, fault) in [
            ("drop=1", Fault::Drop),
            ("delay=1,delay-ticks=2", Fault::Delay(2)),
            ("duplicate=1", Fault::Duplicate),
            ("reorder=1", Fault::Reorder),
        ] {
            let faults = LinkFaults::parse(spec).unwrap();
            assert!((0..10_000).all(|t| faults.draw(Direction::Sensation, 0, t) == fault));
        }
    }
}
