//! `--profile-by-turns`: the profile on for one turn of ticks, off for the next, and what
//! that costs, measured within one episode (see `telemetry::profile::turn_is_profiled`).
//!
//! Each turn's ticks and wall time are kept, and each profiled turn is compared with the
//! unprofiled turn after it: the median over those pairs is the profile's cost. A median
//! over pairs, not a ratio of totals, because a tick's work is lumpy: a plan of the whole
//! team, a few hundred ms, lands in whichever turn its tick is in.

use std::time::{Duration, Instant};

use telemetry::profile;

/// The wall time between steps, by the turn the stepped tick was in.
#[derive(Debug, Clone)]
pub struct Turns {
    every: u64,
    last_step: Option<Instant>,
    /// Per turn (turn k holds ticks k·every to (k+1)·every − 1): ticks timed, their time.
    timed: Vec<(u64, Duration)>,
}

impl Turns {
    pub fn new(every: u64) -> Self {
        Self {
            every: every.max(1),
            last_step: None,
            timed: Vec::new(),
        }
    }

    /// Tick `tick` is about to be published: records it, or not, as its turn says.
    pub fn begin(&self, tick: u64) {
        profile::set_recording(profile::turn_is_profiled(tick, self.every));
    }

    /// Tick `tick` was stepped at `now`: the time since the last step is its.
    pub fn stepped(&mut self, tick: u64, now: Instant) {
        let Some(last) = self.last_step.replace(now) else {
            return;
        };
        let turn = usize::try_from(tick / self.every).unwrap_or(usize::MAX);
        if turn >= self.timed.len() {
            // A resumed episode starts at a later turn; a turn without ticks is skipped.
            self.timed
                .resize(turn.saturating_add(1), (0, Duration::ZERO));
        }
        let (ticks, time) = &mut self.timed[turn];
        *ticks += 1;
        *time += now.saturating_duration_since(last);
    }

    /// Ticks per second over the profiled turns and over the unprofiled ones (`None`
    /// before a tick of that kind was timed).
    pub fn rates(&self) -> (Option<f64>, Option<f64>) {
        let mut kinds = [(0u64, Duration::ZERO); 2];
        for (turn, &(ticks, time)) in self.timed.iter().enumerate() {
            let kind = &mut kinds[turn % 2];
            kind.0 += ticks;
            kind.1 += time;
        }
        (rate(kinds[0]), rate(kinds[1]))
    }

    /// The profile's cost, %: the median over (profiled turn, the unprofiled turn after
    /// it) of 100 · (1 − its ticks/s over the other's). `None` without a whole pair.
    pub fn median_cost_pct(&self) -> Option<f64> {
        let mut costs: Vec<f64> = self
            .timed
            .chunks_exact(2)
            .filter_map(|pair| Some(100.0 * (1.0 - rate(pair[0])? / rate(pair[1])?)))
            .collect();
        if costs.is_empty() {
            return None;
        }
        costs.sort_by(f64::total_cmp);
        let middle = costs.len() / 2;
        Some(if costs.len() % 2 == 1 {
            costs[middle]
        } else {
            (costs[middle - 1] + costs[middle]) / 2.0
        })
    }
}

fn rate((ticks, time): (u64, Duration)) -> Option<f64> {
    (ticks > 0 && !time.is_zero()).then(|| ticks as f64 / time.as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stepped_at(every: u64, steps: &[(u64, u64)]) -> Turns {
        let mut turns = Turns::new(every);
        let start = Instant::now();
        for &(tick, ms) in steps {
            turns.stepped(tick, start + Duration::from_millis(ms));
        }
        turns
    }

    #[test]
    fn each_interval_between_steps_counts_for_the_turn_of_the_tick_stepped() {
        // Ticks 0-1 are profiled, 2-3 not, 4-5 again; the first step only starts the clock.
        let turns = stepped_at(2, &[(0, 0), (1, 10), (2, 30), (3, 50), (4, 55), (5, 60)]);
        let (profiled, unprofiled) = turns.rates();
        // Profiled: ticks 1, 4 and 5 in 10 + 5 + 5 ms; unprofiled: 2 and 3 in 40 ms.
        assert!(
            (profiled.unwrap() - 3.0 / 0.020).abs() < 1e-6,
            "{profiled:?}"
        );
        assert!(
            (unprofiled.unwrap() - 2.0 / 0.040).abs() < 1e-6,
            "{unprofiled:?}"
        );
        assert_eq!(Turns::new(2).rates(), (None, None));
    }

    #[test]
    fn the_cost_is_the_median_over_pairs_so_one_lumpy_turn_does_not_make_it() {
        // Pairs of 2-tick turns: 10 ms vs 10 ms (0 %), 11 vs 10 (a tenth slower: 9.1 %),
        // and one with a 500 ms plan in the profiled turn.
        let turns = stepped_at(
            2,
            &[
                (0, 0),
                (1, 10),
                (2, 20),
                (3, 30),
                (4, 41),
                (5, 52),
                (6, 62),
                (7, 72),
                (8, 572),
                (9, 582),
                (10, 592),
                (11, 602),
            ],
        );
        // Pairs: (ticks 1 | 2-3): 1 tick in 10 ms vs 2 in 20 ms: 0 %; (4-5 | 6-7): 2 in
        // 22 vs 2 in 20: 9.1 %; (8-9 | 10-11): 2 in 510 vs 2 in 20: 96 %.
        let cost = turns.median_cost_pct().unwrap();
        assert!((cost - 100.0 * (1.0 - 20.0 / 22.0)).abs() < 1e-6, "{cost}");
        assert_eq!(stepped_at(2, &[(0, 0), (1, 10)]).median_cost_pct(), None);
    }
}
