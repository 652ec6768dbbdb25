//! Robot side of the link faults: [`SensationFaults`], and [`FaultyRobotLink`] that
//! applies them. Robots keep their last view: a faulty sensation delivers stale content
//! under the received sensation's stamp, simulated time and episode status, so that the
//! robot still answers the current tick and lockstep goes on.

use std::collections::VecDeque;

use super::spec::{Direction, Fault, FaultCounts, LinkFaults, HISTORY_TICKS};
use crate::transport::RobotLink;
use crate::{Command, Sensation};

/// A sensation as the robot gets it, and the fault it suffered.
#[derive(Debug, Clone, Copy)]
pub struct Delivered {
    pub sensation: Sensation,
    pub fault: Fault,
}

/// One robot's sensation faults: what it was sent recently, and what it sees now.
///
/// The received sensations of the last [`HISTORY_TICKS`] new ticks (a delay's whole
/// reach) give a delayed or reordered sensation its stale content; the last delivered
/// sensation (the robot's view) gives a dropped one its content.
#[derive(Debug, Clone)]
pub struct SensationFaults {
    faults: LinkFaults,
    /// Oldest first; only new ticks, at most `HISTORY_TICKS`.
    received: VecDeque<Sensation>,
    /// The last sensation delivered, with its tick (the newest tick seen).
    view: Option<Sensation>,
    counts: FaultCounts,
}

impl SensationFaults {
    pub fn new(faults: LinkFaults) -> Self {
        Self {
            faults,
            received: VecDeque::with_capacity(HISTORY_TICKS),
            view: None,
            counts: FaultCounts::default(),
        }
    }

    /// What robot `robot` gets for the sensation it `received`. The delivered sensation
    /// always carries the received stamp, simulated time and episode status; what may be
    /// stale is its content. A sensation whose episode is over is delivered as received.
    /// Only a new tick draws a fault: a re-send of a tick already seen shows the robot's
    /// current view (for the newest tick, exactly its first delivery) with no fault.
    pub fn apply(&mut self, robot: usize, received: Sensation) -> Delivered {
        if self.view.is_some_and(|view| view.epoch != received.epoch) {
            // A restarted world (a new epoch) may be back at an older tick: what was
            // received from its predecessor is no view of it.
            self.view = None;
            self.received.clear();
        }
        if received.status().is_over() {
            return self.deliver(received, Fault::None);
        }
        if !self.is_new(received.stamp.tick) {
            let view = self.view.as_ref().unwrap_or(&received);
            return Delivered {
                sensation: restamped(view, &received),
                fault: Fault::None,
            };
        }
        let fault = self
            .faults
            .draw(Direction::Sensation, robot, received.stamp.tick);
        self.deliver(received, fault)
    }

    fn is_new(&self, tick: u64) -> bool {
        self.view.as_ref().is_none_or(|view| tick > view.stamp.tick)
    }

    /// Delivers a sensation of a new tick under a given fault, and remembers it.
    fn deliver(&mut self, received: Sensation, fault: Fault) -> Delivered {
        self.counts.record(fault);
        let sensation = restamped(self.content(&received, fault), &received);
        self.remember(received);
        self.view = Some(sensation);
        Delivered { sensation, fault }
    }

    /// Whose content the robot perceives under `fault`.
    fn content<'a>(&'a self, received: &'a Sensation, fault: Fault) -> &'a Sensation {
        let older = match fault {
            Fault::None | Fault::Duplicate => None,
            // The robot keeps its last view.
            Fault::Drop => self.view.as_ref(),
            Fault::Delay(ticks) => self.received_at(received.stamp.tick.saturating_sub(ticks)),
            // The previous sensation came after this one: it is the newest seen.
            Fault::Reorder => self.received.back(),
        };
        older.unwrap_or(received)
    }

    /// The newest sensation received at or before `tick`, or else the oldest remembered.
    fn received_at(&self, tick: u64) -> Option<&Sensation> {
        self.received
            .iter()
            .rev()
            .find(|s| s.stamp.tick <= tick)
            .or(self.received.front())
    }

    fn remember(&mut self, received: Sensation) {
        if self.received.len() == HISTORY_TICKS {
            self.received.pop_front();
        }
        self.received.push_back(received);
    }

    /// The faults injected so far, one per new tick at most.
    pub fn counts(&self) -> FaultCounts {
        self.counts
    }
}

/// `content`'s perception under `received`'s header: its stamp, simulated time, episode
/// status and epoch, and who is in the team (each robot's `alive` and `incarnation`: the
/// world's word on membership, which every brain must see at the same tick).
fn restamped(content: &Sensation, received: &Sensation) -> Sensation {
    let mut delivered = Sensation {
        stamp: received.stamp,
        sim_time_s: received.sim_time_s,
        episode: received.episode,
        epoch: received.epoch,
        ..*content
    };
    for (view, now) in delivered.robots.iter_mut().zip(&received.robots) {
        view.alive = now.alive;
        view.incarnation = now.incarnation;
    }
    delivered
}

/// A robot's link with sensation faults: sensations go through [`SensationFaults`];
/// commands and team messages pass unchanged (command faults are the world's, in
/// [`CommandSchedule`](super::CommandSchedule), so that lockstep still hears every answer).
pub struct FaultyRobotLink<L: RobotLink> {
    inner: L,
    robot: usize,
    faults: SensationFaults,
}

impl<L: RobotLink> FaultyRobotLink<L> {
    pub fn new(inner: L, robot: usize, faults: LinkFaults) -> Self {
        Self {
            inner,
            robot,
            faults: SensationFaults::new(faults),
        }
    }

    /// The sensation faults injected so far.
    pub fn counts(&self) -> FaultCounts {
        self.faults.counts()
    }
}

impl<L: RobotLink> RobotLink for FaultyRobotLink<L> {
    type Error = L::Error;

    fn newest_sensation(&mut self) -> Result<Option<Sensation>, L::Error> {
        let received = self.inner.newest_sensation()?;
        Ok(received.map(|s| self.faults.apply(self.robot, s).sensation))
    }

    fn team_messages(&mut self) -> Result<Vec<Result<crate::team::TeamMessage, String>>, L::Error> {
        self.inner.team_messages()
    }

    fn send_command(&mut self, command: Command) -> Result<(), L::Error> {
        self.inner.send_command(command)
    }

    fn send_team(&mut self, message: &crate::team::TeamMessage) -> Result<(), L::Error> {
        self.inner.send_team(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::spec::tests::FULL;
    use crate::transport::memory::bus;
    use crate::transport::WorldLink;
    use crate::EpisodeStatus;

    /// A sensation of `tick` whose content (robot 0's and object 0's positions) names
    /// the tick too.
    fn sensation(tick: u64) -> Sensation {
        let mut s = Sensation {
            robot_count: 1,
            object_count: 1,
            objects_deposited: tick as u16,
            sim_time_s: tick as f64 * 0.05,
            ..Sensation::default()
        };
        s.stamp = crate::Stamp {
            tick,
            monotonic_ns: 1_000 + tick,
        };
        s.robots[0].position = [tick as f32, 0.0];
        s.objects[0].position = [0.0, tick as f32];
        s
    }

    /// The tick whose content `delivered` shows, checking that its header is `received`'s.
    fn content_of(delivered: &Delivered, received: &Sensation) -> u64 {
        let s = &delivered.sensation;
        assert_eq!(s.stamp, received.stamp);
        assert_eq!(s.sim_time_s, received.sim_time_s);
        assert_eq!(s.episode, received.episode);
        let tick = s.robots[0].position[0] as u64;
        assert_eq!(
            s.objects[0].position[1] as u64, tick,
            "one content throughout"
        );
        assert_eq!(s.objects_deposited as u64, tick);
        tick
    }

    /// Delivers ticks `0..faults.len()` under the given faults; the content ticks seen.
    fn delivered(faults: &[Fault]) -> Vec<u64> {
        let mut robot = SensationFaults::new(LinkFaults::default());
        (0..faults.len() as u64)
            .map(|tick| {
                let received = sensation(tick);
                let delivered = robot.deliver(received, faults[tick as usize]);
                content_of(&delivered, &received)
            })
            .collect()
    }

    #[test]
    fn without_faults_every_sensation_is_delivered_as_received() {
        let mut robot = SensationFaults::new(LinkFaults::default());
        for tick in 0..40 {
            let received = sensation(tick);
            let delivered = robot.apply(2, received);
            assert_eq!(delivered.fault, Fault::None);
            assert_eq!(content_of(&delivered, &received), tick);
            assert_eq!(delivered.sensation.robots, received.robots);
            assert_eq!(delivered.sensation.objects, received.objects);
            assert_eq!(delivered.sensation.info, received.info);
        }
        assert_eq!(robot.counts(), FaultCounts::default());
    }

    #[test]
    fn a_dropped_sensation_keeps_the_last_view() {
        use Fault::{Drop, None as Ok};
        assert_eq!(delivered(&[Ok, Ok, Drop, Drop, Ok]), [0, 1, 1, 1, 4]);
        // A view that was itself stale stays so.
        assert_eq!(
            delivered(&[Ok, Ok, Ok, Fault::Delay(2), Drop]),
            [0, 1, 2, 1, 1]
        );
        assert_eq!(delivered(&[Drop, Drop]), [0, 0], "no view yet: as received");
    }

    #[test]
    fn a_delayed_sensation_shows_what_was_received_d_ticks_earlier() {
        use Fault::{Delay, None as Ok};
        assert_eq!(delivered(&[Ok, Ok, Ok, Ok, Delay(3)]), [0, 1, 2, 3, 1]);
        // Received, not delivered: tick 2 was delivered stale, but it was received.
        assert_eq!(delivered(&[Ok, Ok, Fault::Drop, Delay(1)]), [0, 1, 1, 2]);
        // Farther back than remembered: the oldest there is.
        assert_eq!(delivered(&[Ok, Ok, Delay(16)]), [0, 1, 0]);
        let mut long = vec![Ok; 30];
        long[29] = Delay(16);
        assert_eq!(delivered(&long)[29], 13);
    }

    #[test]
    fn a_reordered_sensation_shows_the_previous_and_a_duplicate_this_one() {
        use Fault::{Duplicate, None as Ok, Reorder};
        assert_eq!(delivered(&[Ok, Ok, Reorder, Ok]), [0, 1, 1, 3]);
        assert_eq!(delivered(&[Ok, Reorder, Reorder]), [0, 0, 1]);
        assert_eq!(delivered(&[Reorder, Duplicate, Duplicate]), [0, 1, 2]);
    }

    #[test]
    fn a_sensation_whose_episode_is_over_is_delivered_as_received() {
        let mut robot = SensationFaults::new(LinkFaults::parse("drop=1").unwrap());
        for tick in 0..3 {
            let delivered = robot.apply(0, sensation(tick));
            assert_eq!(
                (delivered.fault, content_of(&delivered, &sensation(tick))),
                (Fault::Drop, 0)
            );
        }
        let mut over = sensation(3);
        over.episode = EpisodeStatus::Completed as u8;
        let delivered = robot.apply(0, over);
        assert_eq!(delivered.fault, Fault::None);
        assert_eq!(content_of(&delivered, &over), 3);
        assert_eq!(delivered.sensation.status(), EpisodeStatus::Completed);
        assert_eq!(robot.counts().dropped, 3);
    }

    #[test]
    fn a_resent_tick_is_delivered_as_the_first_time_and_draws_nothing() {
        let mut robot = SensationFaults::new(LinkFaults::parse("reorder=1").unwrap());
        robot.apply(0, sensation(0));
        let first = robot.apply(0, sensation(1));
        assert_eq!(
            (first.fault, content_of(&first, &sensation(1))),
            (Fault::Reorder, 0)
        );
        let mut resent = sensation(1);
        resent.stamp.monotonic_ns += 500;
        let again = robot.apply(0, resent);
        assert_eq!(again.fault, Fault::None);
        assert_eq!(content_of(&again, &resent), 0);
        assert_eq!(
            again.sensation.stamp.monotonic_ns,
            resent.stamp.monotonic_ns
        );
        // An older tick than the newest seen is no new tick either.
        let older = robot.apply(0, sensation(0));
        assert_eq!(
            (older.fault, content_of(&older, &sensation(0))),
            (Fault::None, 0)
        );
        assert_eq!(robot.counts().reordered, 2);
    }

    #[test]
    fn applying_draws_the_sensations_fault_and_remembers_a_bounded_history() {
        let faults = LinkFaults::parse(FULL).unwrap();
        let mut robot = SensationFaults::new(faults.clone());
        let mut drawn = FaultCounts::default();
        for tick in 0..2_000 {
            let delivered = robot.apply(5, sensation(tick));
            assert_eq!(delivered.fault, faults.draw(Direction::Sensation, 5, tick));
            drawn.record(delivered.fault);
            let content = content_of(&delivered, &sensation(tick));
            assert!(content <= tick && robot.received.len() <= HISTORY_TICKS);
        }
        assert_eq!(robot.counts(), drawn);
    }

    #[test]
    fn a_faulty_robot_link_faults_sensations_and_passes_the_rest() {
        let (mut world, robots) = bus(2);
        let inner = robots.into_iter().nth(1).unwrap();
        let mut link = FaultyRobotLink::new(inner, 1, LinkFaults::parse("drop=1").unwrap());
        for tick in 0..3 {
            world.publish_sensation(&sensation(tick)).unwrap();
            let seen = link.newest_sensation().unwrap().unwrap();
            assert_eq!((seen.stamp.tick, seen.robots[0].position[0]), (tick, 0.0));
        }
        assert!(link.newest_sensation().unwrap().is_none());
        assert_eq!(link.counts().dropped, 3);
        let mut sent = Command::drive(1, [0.25, -0.5]);
        sent.stamp.tick = 2;
        link.send_command(sent).unwrap();
        let commands = world.receive_commands().unwrap();
        assert_eq!(commands.len(), 1);
        let (robot, received) = commands[0];
        assert_eq!(
            (robot, received.stamp.tick, received.velocity),
            (1, 2, sent.velocity)
        );
        let message = crate::team::TeamMessage {
            sender: 1,
            seq: 0,
            stamp: crate::Stamp::default(),
            body: crate::team::TeamBody::PlanDigest { digest: 9 },
        };
        link.send_team(&message).unwrap();
        let heard: Vec<_> = link.team_messages().unwrap();
        assert_eq!(heard.len(), 1);
        assert_eq!(heard[0].as_ref().unwrap().body, message.body);
    }
}
