//! The live timeline: what the viewer has seen of a running team, as the page's data.
//! Pure: the watcher feeds it sensations and team messages, the server reads it.
//!
//! A live view sees what a robot sees, sampled (it looks every `--poll-ms`): the field,
//! deaths and rejoins from the robots' `alive` and `incarnation`, relearnings from the
//! plan digests on the team channel. What a brain intends is not on any channel: the
//! tasks and the plan's entities are in a recording's view (`forage-lab view`).

use forage_lab::view::timeline::Timeline;
use protocol::recording::SensationRecord;
use protocol::team::{TeamBody, TeamMessage, WORLD_SENDER};
use protocol::Sensation;

/// What the page says about a live view's missing tasks.
pub const NOTICE: &str = "live: the field as the robots sense it; each robot's task and the \
                          plan's entities are in a recording's view (team.sh --record FILE, \
                          then forage-lab view FILE)";

pub struct Live {
    pub timeline: Timeline,
    /// Each robot's (alive, incarnation) at the newest frame.
    membership: Vec<(u8, u8)>,
    /// The (epoch, tick) of the newest frame.
    newest: Option<(u16, u64)>,
}

impl Live {
    pub fn new(namespace: &str) -> Self {
        let mut timeline = Timeline::default();
        timeline.scenario = format!("live view of namespace {namespace}");
        timeline.clock = "live".into();
        timeline.recorded_by = "viewer".into();
        timeline.notice = Some(NOTICE.into());
        timeline.live = true;
        Self {
            timeline,
            membership: Vec::new(),
            newest: None,
        }
    }

    /// Whether the world has published anything yet.
    pub fn has_frames(&self) -> bool {
        !self.timeline.ticks.is_empty()
    }

    /// A sensation the watcher took: a new frame if it is of a new tick.
    pub fn see(&mut self, sensation: &Sensation) {
        let at = (sensation.epoch, sensation.stamp.tick);
        if self.newest == Some(at) {
            return;
        }
        self.newest = Some(at);
        self.timeline
            .push_sensation(&SensationRecord::from(sensation));
        let tick = sensation.stamp.tick;
        for (robot, view) in sensation.robots().iter().enumerate() {
            let now = (view.alive, view.incarnation);
            match self.membership.get(robot).copied() {
                Some((1, _)) if view.alive == 0 => {
                    self.timeline.mark(tick, "death", robot, String::new());
                }
                Some((_, incarnation)) if incarnation != view.incarnation && view.alive == 1 => {
                    self.timeline.mark(tick, "rejoin", robot, String::new());
                }
                _ => {}
            }
            if self.membership.len() <= robot {
                self.membership.push(now);
            } else {
                self.membership[robot] = now;
            }
        }
        let status = sensation.status();
        if status.is_over() {
            self.timeline.status = Some(status.label().into());
        }
    }

    /// A team message the watcher heard.
    pub fn hear(&mut self, message: &TeamMessage) {
        if let (TeamBody::PlanDigest { digest }, true) =
            (&message.body, message.sender != WORLD_SENDER)
        {
            let robot = message.sender as usize;
            self.timeline
                .hear_digest(robot, message.stamp.tick, *digest);
        }
    }

    /// Whether the episode is over.
    pub fn over(&self) -> bool {
        self.timeline.status.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{EpisodeStatus, Stamp};

    fn sensation(tick: u64, alive: [u8; 2], incarnation: [u8; 2]) -> Sensation {
        let mut sensation = Sensation {
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            robot_count: 2,
            object_count: 1,
            ..Sensation::default()
        };
        for robot in 0..2 {
            sensation.robots[robot].alive = alive[robot];
            sensation.robots[robot].incarnation = incarnation[robot];
            sensation.robots[robot].position = [tick as f32, robot as f32];
        }
        sensation
    }

    #[test]
    fn frames_deaths_rejoins_and_relearnings_are_seen_once() {
        let mut live = Live::new("t");
        assert!(!live.has_frames());
        live.see(&sensation(0, [1, 1], [0, 0]));
        live.see(&sensation(0, [1, 1], [0, 0]));
        live.see(&sensation(5, [1, 0], [0, 0]));
        live.see(&sensation(9, [1, 1], [0, 1]));
        let digest = |tick, digest| TeamMessage {
            sender: 0,
            seq: 0,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body: TeamBody::PlanDigest { digest },
        };
        live.hear(&digest(0, 1));
        live.hear(&digest(9, 1));
        live.hear(&digest(9, 2));
        let timeline = &live.timeline;
        assert_eq!(timeline.ticks, [0, 5, 9], "a frame per new tick");
        let events: Vec<(&str, usize, u64)> = timeline
            .events
            .iter()
            .map(|e| (e.kind, e.robot, e.tick))
            .collect();
        assert_eq!(events, [("death", 1, 5), ("rejoin", 1, 9), ("plan", 0, 9)]);
        assert!(!live.over());
        let mut over = sensation(12, [1, 1], [0, 1]);
        over.episode = EpisodeStatus::Completed as u8;
        live.see(&over);
        assert_eq!(live.timeline.status.as_deref(), Some("completed"));
        let since = live.timeline.frames_since(2, 1);
        assert_eq!(since.ticks, [9, 12]);
        assert_eq!(since.events.len(), 2, "the events after the first");
    }
}
