//! Which robots are alive: answer tracking, publisher binding and timeouts.
//!
//! Pure bookkeeping; the world-server shell feeds it what it observes (commands, the
//! publishers they came from, wall-clock seconds, dead iceoryx2 nodes) and acts on its
//! verdicts. A robot is dead when its process died, when it never sent a first command
//! within the start-up timeout, or when it stopped answering past the lockstep timeout.
//! Once dead, a robot stays dead.

use std::fmt;

/// Why a robot was declared dead.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeathCause {
    /// iceoryx2 reported its node dead: the process is gone.
    ProcessDied,
    /// It never sent a first command within the start-up timeout.
    NeverStarted,
    /// It stopped answering past the lockstep timeout.
    StoppedAnswering,
}

impl fmt::Display for DeathCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DeathCause::ProcessDied => "process died (dead iceoryx2 node)",
            DeathCause::NeverStarted => "never started within the start-up timeout",
            DeathCause::StoppedAnswering => "stopped answering within the lockstep timeout",
        })
    }
}

#[derive(Debug, Clone)]
struct Link<P> {
    publisher: Option<P>,
    answered_tick: Option<u64>,
    last_heard_s: Option<f64>,
    dead: bool,
}

/// The liveness of a team, generic over the publisher identity `P` of the transport.
#[derive(Debug, Clone)]
pub struct Liveness<P> {
    links: Vec<Link<P>>,
    startup_timeout_s: f64,
    answer_timeout_s: f64,
}

/// Why a command was not admitted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Impostor {
    /// The publisher is bound to another robot.
    OtherRobotsPublisher { owner: usize },
    /// The robot is bound to a different publisher.
    NotTheBoundPublisher,
    /// The robot is already dead.
    Dead,
}

impl fmt::Display for Impostor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Impostor::OtherRobotsPublisher { owner } => {
                write!(f, "sample origin is robot {owner}'s publisher")
            }
            Impostor::NotTheBoundPublisher => {
                write!(f, "sample origin is not the publisher bound to this robot")
            }
            Impostor::Dead => write!(f, "the robot was already declared dead"),
        }
    }
}

impl<P: PartialEq + Clone> Liveness<P> {
    pub fn new(robots: usize, startup_timeout_s: f64, answer_timeout_s: f64) -> Self {
        let link = Link {
            publisher: None,
            answered_tick: None,
            last_heard_s: None,
            dead: false,
        };
        Self {
            links: vec![link; robots],
            startup_timeout_s,
            answer_timeout_s,
        }
    }

    /// Checks that a command for `robot` comes from the publisher bound to it, binding
    /// the robot to `publisher` on its first command.
    pub fn admit(&mut self, robot: usize, publisher: &P) -> Result<(), Impostor> {
        if self.links[robot].dead {
            return Err(Impostor::Dead);
        }
        if let Some(owner) = self
            .links
            .iter()
            .position(|l| l.publisher.as_ref() == Some(publisher))
        {
            if owner != robot {
                return Err(Impostor::OtherRobotsPublisher { owner });
            }
        }
        let link = &mut self.links[robot];
        match &link.publisher {
            Some(bound) if bound != publisher => Err(Impostor::NotTheBoundPublisher),
            Some(_) => Ok(()),
            None => {
                link.publisher = Some(publisher.clone());
                Ok(())
            }
        }
    }

    /// Records that `robot` answered `tick` at wall time `now_s`.
    pub fn answered(&mut self, robot: usize, tick: u64, now_s: f64) {
        let link = &mut self.links[robot];
        link.answered_tick = Some(link.answered_tick.map_or(tick, |t| t.max(tick)));
        link.last_heard_s = Some(now_s);
    }

    pub fn is_alive(&self, robot: usize) -> bool {
        !self.links[robot].dead
    }

    pub fn has_started(&self, robot: usize) -> bool {
        self.links[robot].answered_tick.is_some()
    }

    /// Live robots that have not answered `tick` yet.
    pub fn waiting_on(&self, tick: u64) -> Vec<usize> {
        self.links
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.dead && l.answered_tick.is_none_or(|t| t < tick))
            .map(|(id, _)| id)
            .collect()
    }

    /// Lockstep: the robots still missing for `tick` after waiting since `since_s`.
    pub fn overdue_for_tick(
        &self,
        tick: u64,
        since_s: f64,
        now_s: f64,
    ) -> Vec<(usize, DeathCause)> {
        self.waiting_on(tick)
            .into_iter()
            .filter_map(|id| {
                let (timeout, cause) = self.timeout_of(id);
                (now_s - since_s > timeout).then_some((id, cause))
            })
            .collect()
    }

    /// Realtime: live robots not heard from within their timeout, counting from `start_s`.
    pub fn overdue_silent(&self, start_s: f64, now_s: f64) -> Vec<(usize, DeathCause)> {
        self.links
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.dead)
            .filter_map(|(id, link)| {
                let (timeout, cause) = self.timeout_of(id);
                let since = link.last_heard_s.unwrap_or(start_s);
                (now_s - since > timeout).then_some((id, cause))
            })
            .collect()
    }

    fn timeout_of(&self, robot: usize) -> (f64, DeathCause) {
        if self.has_started(robot) {
            (self.answer_timeout_s, DeathCause::StoppedAnswering)
        } else {
            (self.startup_timeout_s, DeathCause::NeverStarted)
        }
    }

    /// Marks `robot` dead; returns false if it already was.
    pub fn mark_dead(&mut self, robot: usize) -> bool {
        !std::mem::replace(&mut self.links[robot].dead, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn publishers_bind_on_first_command_and_impostors_are_refused() {
        let mut live: Liveness<u32> = Liveness::new(3, 10.0, 2.0);
        assert_eq!(live.admit(0, &100), Ok(()));
        assert_eq!(live.admit(0, &100), Ok(()));
        assert_eq!(live.admit(0, &101), Err(Impostor::NotTheBoundPublisher));
        assert_eq!(
            live.admit(1, &100),
            Err(Impostor::OtherRobotsPublisher { owner: 0 })
        );
        live.mark_dead(2);
        assert_eq!(live.admit(2, &300), Err(Impostor::Dead));
    }

    #[test]
    fn lockstep_waits_for_live_robots_and_times_out_silent_ones() {
        let mut live: Liveness<u32> = Liveness::new(3, 10.0, 2.0);
        live.answered(0, 0, 1.0);
        live.answered(1, 0, 1.0);
        assert_eq!(live.waiting_on(0), vec![2]);
        assert!(
            live.overdue_for_tick(0, 0.0, 5.0).is_empty(),
            "start-up is slower"
        );
        assert_eq!(
            live.overdue_for_tick(0, 0.0, 10.5),
            vec![(2, DeathCause::NeverStarted)]
        );
        live.mark_dead(2);
        live.answered(0, 1, 2.0);
        assert_eq!(live.waiting_on(1), vec![1]);
        assert!(live.overdue_for_tick(1, 2.0, 3.9).is_empty());
        assert_eq!(
            live.overdue_for_tick(1, 2.0, 4.1),
            vec![(1, DeathCause::StoppedAnswering)]
        );
        assert!(live.mark_dead(1));
        assert!(!live.mark_dead(1), "dead stays dead, once");
    }

    #[test]
    fn realtime_declares_robots_silent_past_the_timeout() {
        let mut live: Liveness<u32> = Liveness::new(2, 5.0, 1.0);
        live.answered(0, 3, 10.0);
        assert!(live.overdue_silent(8.0, 10.5).is_empty());
        let overdue = live.overdue_silent(8.0, 13.5);
        assert_eq!(
            overdue,
            vec![
                (0, DeathCause::StoppedAnswering),
                (1, DeathCause::NeverStarted)
            ]
        );
    }
}
