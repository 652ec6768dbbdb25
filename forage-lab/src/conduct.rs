//! What the robots' intentions show during an in-process episode (`Policy::intent`):
//! conflicts over an object, objects no plan claims, the plans each robot made and where
//! its time went ([`Conduct`]), for the noise study and the scale study; the episode's
//! course over time when asked for (`crate::course`); and how often the robots' plans
//! disagreed ([`plan_disagreement`]).

use std::collections::BTreeSet;

use protocol::{ObjectState, Sensation};
use robot_agent::policy::{Activity, Intent};
use serde::Serialize;
use world_server::summary::PlanRecord;

use crate::course::{Course, Interval};

/// What the robots' intentions showed during an episode.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Conduct {
    /// Times two or more robots started heading for the same object at once.
    pub conflicts: u64,
    /// Times a free object became claimed by nobody's plan (once planning had begun).
    pub orphanings: u64,
    /// Free objects times seconds spent claimed by nobody.
    pub orphan_object_s: f64,
    /// Plans each robot made (the first plan and every relearning).
    pub plans_made: Vec<u32>,
    /// `activity_s[robot][a]`: seconds robot `robot` spent on `Activity::ALL[a]` while
    /// alive.
    pub activity_s: Vec<[f64; Activity::ALL.len()]>,
}

impl Conduct {
    /// Relearnings per robot, on average.
    pub fn mean_relearns(&self) -> f64 {
        if self.plans_made.is_empty() {
            return 0.0;
        }
        let total: u32 = self.plans_made.iter().map(|p| p.saturating_sub(1)).sum();
        total as f64 / self.plans_made.len() as f64
    }

    /// Robot-seconds per activity (`Activity::ALL`), summed over the team.
    pub fn team_time_use(&self) -> [f64; Activity::ALL.len()] {
        let mut total = [0.0; Activity::ALL.len()];
        for robot in &self.activity_s {
            for (sum, s) in total.iter_mut().zip(robot) {
                *sum += s;
            }
        }
        total
    }
}

/// Tracks conflicts and orphaned objects tick by tick, and the episode's course if asked
/// for.
#[derive(Default)]
pub(crate) struct ConductObserver {
    conduct: Conduct,
    contested: BTreeSet<usize>,
    orphaned: BTreeSet<usize>,
    course: Option<Course>,
    /// What this tick's live robots were doing (kept for the course only).
    live: Vec<Activity>,
}

impl ConductObserver {
    /// An observer that also keeps the episode's course in intervals of `timeline_every_s`,
    /// if given.
    pub(crate) fn new(timeline_every_s: Option<f64>) -> Self {
        Self {
            course: timeline_every_s.map(Course::new),
            ..Self::default()
        }
    }

    pub(crate) fn observe(&mut self, sensation: &Sensation, intents: &[Intent], tick_s: f64) {
        let live: Vec<&Intent> = intents
            .iter()
            .enumerate()
            .filter(|(id, _)| sensation.robots[*id].alive == 1)
            .map(|(_, intent)| intent)
            .collect();
        let mut heading = std::collections::BTreeMap::<usize, usize>::new();
        for intent in &live {
            for &object in &intent.heading_for {
                *heading.entry(object).or_default() += 1;
            }
        }
        let contested: BTreeSet<usize> = heading
            .into_iter()
            .filter(|&(_, robots)| robots >= 2)
            .map(|(object, _)| object)
            .collect();
        self.conduct.conflicts += contested.difference(&self.contested).count() as u64;
        self.contested = contested;

        let planning = live.iter().any(|i| !i.claimed.is_empty());
        let claimed: BTreeSet<usize> = live
            .iter()
            .flat_map(|i| i.claimed.iter().copied())
            .collect();
        let orphaned: BTreeSet<usize> = if planning {
            sensation
                .objects()
                .iter()
                .enumerate()
                .filter(|(o, object)| {
                    object.state == ObjectState::Free as u8 && !claimed.contains(o)
                })
                .map(|(o, _)| o)
                .collect()
        } else {
            BTreeSet::new()
        };
        self.conduct.orphanings += orphaned.difference(&self.orphaned).count() as u64;
        self.conduct.orphan_object_s += orphaned.len() as f64 * tick_s;
        self.orphaned = orphaned;
        self.conduct.plans_made = intents.iter().map(|i| i.plans_made).collect();
        self.account_time(sensation, intents, tick_s);
    }

    fn account_time(&mut self, sensation: &Sensation, intents: &[Intent], tick_s: f64) {
        let accounts = &mut self.conduct.activity_s;
        accounts.resize(intents.len(), [0.0; Activity::ALL.len()]);
        self.live.clear();
        for (robot, intent) in intents.iter().enumerate() {
            let view = &sensation.robots[robot];
            if view.alive != 1 {
                continue;
            }
            // What a robot holds it delivers, whatever its policy says it is doing.
            let activity = if view.carrying > 0 {
                Activity::Delivering
            } else {
                intent.activity
            };
            accounts[robot][activity.index()] += tick_s;
            if self.course.is_some() {
                self.live.push(activity);
            }
        }
    }

    /// Whether the episode's course is kept: then [`ConductObserver::stepped`] wants the
    /// world's objects after every step.
    pub(crate) fn keeps_course(&self) -> bool {
        self.course.is_some()
    }

    /// The tick was stepped, and left `objects` free, carried and deposited.
    pub(crate) fn stepped(&mut self, objects: (usize, usize, usize), tick_s: f64) {
        let plans_made = self.conduct.plans_made.iter().copied().max().unwrap_or(0);
        if let Some(course) = &mut self.course {
            let (free, carried, deposited) = objects;
            let objects = [free, carried, deposited];
            course.observe(self.live.drain(..), plans_made, objects, tick_s);
        }
    }

    pub(crate) fn finish(self) -> (Conduct, Vec<Interval>) {
        let course = self.course.map(Course::finish).unwrap_or_default();
        (self.conduct, course)
    }
}

/// The fraction of plan events at which the robots' current plans differ.
///
/// A plan event is a tick at which some robot announced a new plan digest. At each, every
/// robot's latest announced digest is compared; robots that have not announced yet are
/// left out. Returns (events, events with a disagreement).
pub fn plan_disagreement(plans: &[PlanRecord]) -> (usize, usize) {
    let mut latest = std::collections::BTreeMap::<usize, &str>::new();
    let (mut events, mut disagreeing) = (0, 0);
    let mut i = 0;
    while i < plans.len() {
        let tick = plans[i].tick;
        while i < plans.len() && plans[i].tick == tick {
            latest.insert(plans[i].robot, &plans[i].digest);
            i += 1;
        }
        events += 1;
        let mut digests = latest.values();
        let first = digests.next();
        if digests.any(|d| Some(d) != first) {
            disagreeing += 1;
        }
    }
    (events, disagreeing)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(robot: usize, tick: u64, digest: &str) -> PlanRecord {
        PlanRecord {
            robot,
            tick,
            digest: digest.into(),
        }
    }

    #[test]
    fn disagreement_compares_every_robots_latest_plan_at_each_event() {
        let plans = [
            record(0, 0, "a"),
            record(1, 0, "a"),
            record(0, 10, "b"), // robot 1 still on "a": disagree
            record(1, 11, "b"), // agree again
            record(1, 20, "c"), // disagree
        ];
        assert_eq!(plan_disagreement(&plans), (4, 2));
        assert_eq!(plan_disagreement(&[]), (0, 0));
    }
}
