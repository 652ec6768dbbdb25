//! `--profile-by-turns`: the profile on for one turn of ticks, off for the next, and what
//! that costs, measured within one episode (see `telemetry::profile::turn_is_profiled`).
//!
//! Each turn's ticks and wall time are kept, and each unprofiled turn is compared with
//! the two profiled turns around it, taken together: the median over those is the
//! profile's cost. Around it, because an episode speeds up as its objects are deposited
//! (a profiled turn only before would make the profile look dearer); a median, not a
//! ratio of totals, because a tick's work is lumpy: a plan of the whole team, a few
//! hundred ms, lands in whichever turn its tick is in.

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
        profile::follow_turn(tick, self.every);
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

    /// The profile's cost, %: the median over the unprofiled turns of 100 · (1 − the
    /// ticks/s of the profiled turns before and after it, together, over its own).
    /// `None` without an unprofiled turn between two profiled ones.
    pub fn median_cost_pct(&self) -> Option<f64> {
        let mut costs: Vec<f64> = (1..self.timed.len().saturating_sub(1))
            .step_by(2)
            .filter_map(|off| {
                let (before, after) = (self.timed[off - 1], self.timed[off + 1]);
                // Both sides, or the trend is not cancelled (a resumed episode's first
                // turns hold no tick).
                if before.0 == 0 || after.0 == 0 {
                    return None;
                }
                let around = (before.0 + after.0, before.1 + after.1);
                Some(100.0 * (1.0 - rate(around)? / rate(self.timed[off])?))
            })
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

    /// Steps `ticks` ticks per turn, turn k's ticks each taking `tick_ms(k)` ms.
    fn turns_of(every: u64, count: u64, tick_ms: impl Fn(u64) -> f64) -> Turns {
        let mut turns = Turns::new(every);
        let start = Instant::now();
        let mut at = 0.0;
        turns.stepped(0, start);
        for tick in 1..every * count {
            at += tick_ms(tick / every);
            turns.stepped(tick, start + Duration::from_secs_f64(at / 1000.0));
        }
        turns
    }

    #[test]
    fn a_profile_that_costs_a_tenth_is_measured_as_a_tenth() {
        // Profiled turns (even) 10 % slower: 1.1 ms a tick against 1.0.
        let turns = turns_of(4, 9, |turn| if turn % 2 == 0 { 1.1 } else { 1.0 });
        let cost = turns.median_cost_pct().unwrap();
        assert!((cost - 100.0 * (1.0 - 1.0 / 1.1)).abs() < 1e-6, "{cost}");
    }

    #[test]
    fn an_episode_that_speeds_up_shows_no_cost_where_there_is_none() {
        // Every turn a little faster than the one before, profiled or not.
        let turns = turns_of(4, 11, |turn| 2.0 - 0.1 * turn as f64);
        let cost = turns.median_cost_pct().unwrap();
        assert!(cost.abs() < 0.2, "{cost}");
        // A profiled turn against the unprofiled one after it would say 4-10 %.
        let after =
            |on: usize| 1.0 - rate(turns.timed[on]).unwrap() / rate(turns.timed[on + 1]).unwrap();
        assert!((0..10).step_by(2).all(|on| after(on) > 0.04), "{turns:?}");
    }

    #[test]
    fn one_lumpy_turn_does_not_make_the_cost() {
        // No cost, but turn 4 (profiled) holds a 500 ms plan.
        let turns = turns_of(4, 11, |turn| if turn == 4 { 125.0 } else { 1.0 });
        let cost = turns.median_cost_pct().unwrap();
        assert!(cost.abs() < 1e-6, "{cost}");
        assert_eq!(
            stepped_at(2, &[(0, 0), (1, 10), (2, 20)]).median_cost_pct(),
            None
        );
    }
}
