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

/// The intervals `--timeline-every` takes, s: from a hundredth of a second (shorter than
/// a tick gives a row a tick) to a day, the longest episode.
pub const EVERY_S: RangeInclusive<f64> = 0.01..=86_400.0;

/// One interval of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Interval {
    /// When the interval ends, s of simulated time.
    pub end_s: f64,
    /// `robots[a]`: live robots on `Activity::ALL[a]`, on average over the interval.
    pub robots: [f64; Activity::ALL.len()],
    /// Plans made so far (the first plan and every relearning), by the robot that made
    /// the most.
    pub plans_made: u32,
    /// Objects free, carried and deposited when the interval ends.
    pub objects: [usize; 3],
}

/// Builds the intervals tick by tick.
#[derive(Debug, Clone)]
pub struct Course {
    every_s: f64,
    rows: Vec<Interval>,
    /// The interval under way: its ticks so far, and its robot-seconds per activity.
    elapsed_s: f64,
    ticks: u32,
    robot_s: [f64; Activity::ALL.len()],
    last: Option<Interval>,
}

impl Course {
    /// Intervals of `every_s` seconds, within [`EVERY_S`] (checked by the caller).
    pub fn new(every_s: f64) -> Self {
        Self {
            every_s,
            rows: Vec::new(),
            elapsed_s: 0.0,
            ticks: 0,
            robot_s: [0.0; Activity::ALL.len()],
            last: None,
        }
    }

    /// One tick of `tick_s` seconds: for each live robot what it was doing and how many
    /// plans it had made, and the objects free, carried and deposited once the tick was
    /// stepped.
    pub fn observe(
        &mut self,
        robots: impl Iterator<Item = (Activity, u32)>,
        objects: [usize; 3],
        tick_s: f64,
    ) {
        let mut plans_made = 0;
        for (activity, plans) in robots {
            self.robot_s[activity.index()] += tick_s;
            plans_made = plans_made.max(plans);
        }
        self.ticks += 1;
        let end_s = (self.rows.len() as f64 + 1.0) * self.every_s;
        let now_s = self.elapsed_s + f64::from(self.ticks) * tick_s;
        let row = Interval {
            end_s: now_s,
            robots: self.robot_s.map(|s| s / (f64::from(self.ticks) * tick_s)),
            plans_made,
            objects,
        };
        // Within half a tick of the boundary: a sum of ticks drifts from their product.
        if now_s + tick_s / 2.0 >= end_s {
            self.rows.push(Interval { end_s, ..row });
            self.elapsed_s = end_s;
            self.ticks = 0;
            self.robot_s = [0.0; Activity::ALL.len()];
            self.last = None;
        } else {
            self.last = Some(row);
        }
    }

    /// The rows, with the last interval's part if the episode ended within it.
    pub fn finish(mut self) -> Vec<Interval> {
        self.rows.extend(self.last.take());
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
            let robots = [(Activity::Fetching, 1), (Activity::Fetching, 1), (third, 2)];
            course.observe(robots.into_iter(), [50 - tick, 0, tick], 0.05);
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
}
