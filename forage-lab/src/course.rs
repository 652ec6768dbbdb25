//! An in-process episode's course over time (`forage-lab episode --timeline FILE`): for
//! every interval of simulated time, how many robots were on each activity on average,
//! how many plans the robots had made, and how many objects were free, carried and
//! deposited at its end. The episode's [`crate::episode::Conduct`] sums the activities
//! over the whole episode; this is the same as a series, where a team that drives to one
//! corner at the start, or stands idle round a last pile, shows up.

use std::ops::RangeInclusive;
use std::path::Path;

use robot_agent::policy::Activity;

use crate::output::Csv;

/// The intervals `--timeline-every` takes, s: from a hundredth of a second (an interval
/// shorter than a tick is a tick: intervals hold whole ticks) to a day, the longest
/// episode.
pub const EVERY_S: RangeInclusive<f64> = 0.01..=86_400.0;

/// One interval of an episode: the whole ticks that end by its boundary, a multiple of
/// the interval asked for (within half a tick), and after the interval before.
#[derive(Debug, Clone, PartialEq)]
pub struct Interval {
    /// When its last tick ends, s of simulated time.
    pub end_s: f64,
    /// `robots[a]`: live robots on `Activity::ALL[a]`, on average over the interval.
    pub robots: [f64; Activity::ALL.len()],
    /// Plans made so far (the first plan and every relearning), by the robot, alive or
    /// not, that made the most.
    pub plans_made: u32,
    /// Objects free, carried and deposited when the interval ends.
    pub objects: [usize; 3],
}

/// Builds the intervals tick by tick.
#[derive(Debug, Clone)]
pub struct Course {
    every_s: f64,
    rows: Vec<Interval>,
    /// Ticks so far, and those of the interval under way with its robot-seconds per
    /// activity.
    ticks: u64,
    interval_ticks: u64,
    robot_s: [f64; Activity::ALL.len()],
    /// The interval under way as it stands, until it closes.
    open: Option<Interval>,
}

impl Course {
    /// Intervals of `every_s` seconds, within [`EVERY_S`] (checked by the caller).
    pub fn new(every_s: f64) -> Self {
        Self {
            every_s,
            rows: Vec::new(),
            ticks: 0,
            interval_ticks: 0,
            robot_s: [0.0; Activity::ALL.len()],
            open: None,
        }
    }

    /// One tick of `tick_s` seconds: what each live robot was doing, the plans made so
    /// far, and the objects free, carried and deposited once the tick was stepped.
    pub fn observe(
        &mut self,
        live: impl Iterator<Item = Activity>,
        plans_made: u32,
        objects: [usize; 3],
        tick_s: f64,
    ) {
        for activity in live {
            self.robot_s[activity.index()] += tick_s;
        }
        self.ticks += 1;
        self.interval_ticks += 1;
        let now_s = self.ticks as f64 * tick_s;
        let covered_s = self.interval_ticks as f64 * tick_s;
        let row = Interval {
            end_s: now_s,
            robots: self.robot_s.map(|s| s / covered_s),
            plans_made,
            objects,
        };
        // The boundaries are multiples of the interval; a tick that ends within half a
        // tick of the next one (or past it) closes the interval.
        let boundary_s = self.boundaries_passed(now_s, tick_s) * self.every_s;
        let closed_s = self.rows.last().map_or(0.0, |r| r.end_s);
        if boundary_s > closed_s + tick_s / 2.0 {
            self.rows.push(row);
            self.interval_ticks = 0;
            self.robot_s = [0.0; Activity::ALL.len()];
            self.open = None;
        } else {
            self.open = Some(row);
        }
    }

    /// The boundaries the tick ending at `now_s` has reached, counting one it ends
    /// within half a tick of.
    fn boundaries_passed(&self, now_s: f64, tick_s: f64) -> f64 {
        ((now_s + tick_s / 2.0) / self.every_s).floor()
    }

    /// The intervals, with the last one's ticks if the episode ended within it.
    pub fn finish(mut self) -> Vec<Interval> {
        self.rows.extend(self.open.take());
        self.rows
    }
}

/// Writes the rows as CSV: `end_s`, the mean robots on each activity (by its label), then
/// `plans_made`, `free`, `carried`, `deposited`.
pub fn write_csv(rows: &[Interval], path: &Path) -> Result<(), String> {
    let activities = Activity::ALL.map(Activity::label);
    let mut columns = vec!["end_s"];
    columns.extend(activities);
    columns.extend(["plans_made", "free", "carried", "deposited"]);
    let mut csv = Csv::new(&columns);
    for row in rows {
        let mut fields = vec![format!("{:.2}", row.end_s)];
        fields.extend(row.robots.iter().map(|r| format!("{r:.2}")));
        fields.push(row.plans_made.to_string());
        fields.extend(row.objects.iter().map(|o| o.to_string()));
        csv.row(&fields);
    }
    csv.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_average_the_robots_and_keep_the_last_objects() {
        let mut course = Course::new(1.0);
        // 2.5 s of 0.05 s ticks: three robots fetching, one of them idle from 1.5 s on.
        for tick in 0..50 {
            let idle = tick >= 30;
            let third = if idle {
                Activity::Idle
            } else {
                Activity::Fetching
            };
            let live = [Activity::Fetching, Activity::Fetching, third];
            course.observe(live.into_iter(), 2, [50 - tick, 0, tick], 0.05);
        }
        let rows = course.finish();
        let ends: Vec<f64> = rows.iter().map(|r| r.end_s).collect();
        assert_eq!(ends.len(), 3);
        assert!((ends[0] - 1.0).abs() < 1e-9 && (ends[1] - 2.0).abs() < 1e-9);
        assert!(
            (ends[2] - 2.5).abs() < 1e-9,
            "the part of the last interval"
        );
        let (fetching, idle) = (Activity::Fetching.index(), Activity::Idle.index());
        assert!((rows[0].robots[fetching] - 3.0).abs() < 1e-9);
        assert!(
            (rows[1].robots[fetching] - 2.5).abs() < 1e-9,
            "{:?}",
            rows[1]
        );
        assert!((rows[1].robots[idle] - 0.5).abs() < 1e-9);
        assert!((rows[2].robots[idle] - 1.0).abs() < 1e-9);
        assert_eq!(
            rows[0].objects,
            [31, 0, 19],
            "as the interval's last tick left them"
        );
        assert_eq!(rows[2].objects, [1, 0, 49]);
        assert_eq!(rows[2].plans_made, 2);
    }

    /// Whole ticks per interval, whatever the interval: each row ends where its last
    /// tick does, and the rows' robot-seconds add up to the ticks'.
    #[test]
    fn an_interval_not_a_multiple_of_the_tick_holds_whole_ticks() {
        let tick_s = f64::from(0.05f32); // as a scenario stores it
        for every in [0.01, 0.05, 0.12, 1.01, 7.0] {
            let mut course = Course::new(every);
            let ticks = 2_000;
            for _ in 0..ticks {
                course.observe([Activity::Fetching].into_iter(), 1, [0, 0, 0], tick_s);
            }
            let rows = course.finish();
            let total_s = ticks as f64 * tick_s;
            let last = rows.last().unwrap().end_s;
            assert!(
                (last - total_s).abs() < 1e-9,
                "every {every}: ends at {last}"
            );
            let mut start = 0.0;
            let mut robot_s = 0.0;
            for row in &rows {
                let ticks_in = ((row.end_s - start) / tick_s).round();
                assert!(ticks_in >= 1.0, "every {every}: a row of no tick");
                assert!((row.end_s - start - ticks_in * tick_s).abs() < 1e-9);
                robot_s += row.robots[Activity::Fetching.index()] * (row.end_s - start);
                start = row.end_s;
            }
            assert!((robot_s - total_s).abs() < 1e-6, "every {every}");
            let expected = (total_s / every.max(tick_s)).round() as usize;
            let near = rows.len().abs_diff(expected) <= 1;
            assert!(near, "every {every}: {} rows", rows.len());
        }
    }
}
