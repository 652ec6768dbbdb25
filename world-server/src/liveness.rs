//! Which robots are alive: identity, answer tracking and timeouts.
//!
//! Pure bookkeeping; the world-server shell feeds it what it observes (commands, the
//! secrets they carry and the publishers they came from, wall-clock seconds, dead
//! iceoryx2 nodes) and acts on its verdicts.
//!
//! Identity: given the robots' secrets ([`Liveness::require_secrets`]), a command is
//! robot K's only if it carries robot K's secret; given none (a world-server run by
//! hand), robot K is the publisher of its first valid command, and no other publisher.
//!
//! A robot has *started* once a command from its process arrived (accepted or not), and
//! has *answered* tick t once a command of its for tick t was accepted: only accepted
//! commands are answers. A robot is dead when its process died, when it never sent a
//! first command within the start-up timeout, or when it stopped answering past the
//! lockstep timeout (so a robot that sends only rejected commands dies of that too).
//! Once dead, a robot stays dead.

use std::fmt;

use protocol::messages::RobotSecret;

/// Why a robot was declared dead.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeathCause {
    /// iceoryx2 reported its node dead: the process is gone.
    ProcessDied,
    /// It never sent a first command within the start-up timeout.
    NeverStarted,
    /// It stopped answering past the lockstep timeout.
    StoppedAnswering,
    /// Robot K's commands came from a new process (a new pid): the old one is gone.
    Replaced,
}

impl fmt::Display for DeathCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DeathCause::ProcessDied => "process died (dead iceoryx2 node)",
            DeathCause::NeverStarted => "never started within the start-up timeout",
            DeathCause::StoppedAnswering => "stopped answering within the lockstep timeout",
            DeathCause::Replaced => "replaced by a new process (a restart)",
        })
    }
}

#[derive(Debug, Clone)]
struct Link<P> {
    publisher: Option<P>,
    /// A command from this robot's process arrived (accepted or not).
    started: bool,
    answered_tick: Option<u64>,
    last_heard_s: Option<f64>,
    dead: bool,
}

/// The liveness of a team, generic over the publisher identity `P` of the transport.
#[derive(Debug, Clone)]
pub struct Liveness<P> {
    links: Vec<Link<P>>,
    /// Each robot's secret; `None`: bind the first publisher.
    secrets: Option<Vec<RobotSecret>>,
    startup_timeout_s: f64,
    answer_timeout_s: f64,
}

/// Why a command is not robot K's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Impostor {
    /// It does not carry robot K's secret.
    WrongSecret,
    /// (No secrets) The publisher is bound to another robot.
    OtherRobotsPublisher { owner: usize },
    /// (No secrets) The robot is bound to a different publisher.
    NotTheBoundPublisher,
}

impl fmt::Display for Impostor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Impostor::WrongSecret => write!(f, "it does not carry this robot's secret"),
            Impostor::OtherRobotsPublisher { owner } => {
                write!(f, "sample origin is robot {owner}'s publisher")
            }
            Impostor::NotTheBoundPublisher => {
                write!(f, "sample origin is not the publisher bound to this robot")
            }
        }
    }
}

impl<P: PartialEq + Clone> Liveness<P> {
    /// A team of `robots` with no secrets: robots bind their first publisher.
    pub fn new(robots: usize, startup_timeout_s: f64, answer_timeout_s: f64) -> Self {
        let link = Link {
            publisher: None,
            started: false,
            answered_tick: None,
            last_heard_s: None,
            dead: false,
        };
        Self {
            links: vec![link; robots],
            secrets: None,
            startup_timeout_s,
            answer_timeout_s,
        }
    }

    /// From now on robot K's commands must carry `secrets[K]` (the rest of `secrets` is
    /// ignored); publishers are no longer bound. Panics if there are fewer secrets than
    /// robots (the shell checks).
    pub fn require_secrets(&mut self, mut secrets: Vec<RobotSecret>) {
        assert!(secrets.len() >= self.links.len(), "a secret per robot");
        secrets.truncate(self.links.len());
        self.secrets = Some(secrets);
    }

    /// Whether robots are told apart by their secrets (else by their first publisher).
    pub fn uses_secrets(&self) -> bool {
        self.secrets.is_some()
    }

    /// Checks that a command for `robot`, carrying `secret` and published by
    /// `publisher`, is robot `robot`'s: with secrets, that it carries the robot's secret
    /// (compared in constant time); without, that it comes from the publisher bound to
    /// the robot, binding the robot to `publisher` on its first command.
    pub fn admit(
        &mut self,
        robot: usize,
        publisher: &P,
        secret: &RobotSecret,
    ) -> Result<(), Impostor> {
        if let Some(secrets) = &self.secrets {
            return if secrets[robot].matches(secret) {
                Ok(())
            } else {
                Err(Impostor::WrongSecret)
            };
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

    /// Whether a command on `robot`'s channel is robot K's own (its secret; without
    /// secrets, its bound publisher), without binding anything.
    pub fn is_robot(&self, robot: usize, publisher: &P, secret: &RobotSecret) -> bool {
        match &self.secrets {
            Some(secrets) => secrets[robot].matches(secret),
            None => self.links[robot].publisher.as_ref() == Some(publisher),
        }
    }

    /// Whether a command from a dead `robot`'s channel is robot K again, asking to rejoin:
    /// with secrets, it carries robot K's; without, the robot's dead process can no longer
    /// speak, so the first publisher to ask takes robot K's place (anyone may: see
    /// docs/ARCHITECTURE.md, Identity).
    pub fn may_rejoin(&mut self, robot: usize, publisher: &P, secret: &RobotSecret) -> bool {
        let link = &self.links[robot];
        if !link.dead {
            return false;
        }
        match &self.secrets {
            Some(secrets) => secrets[robot].matches(secret),
            None => {
                let taken =
                    self.links.iter().enumerate().any(|(other, l)| {
                        other != robot && l.publisher.as_ref() == Some(publisher)
                    });
                if !taken {
                    self.links[robot].publisher = Some(publisher.clone());
                }
                !taken
            }
        }
    }

    /// Robot `robot` is alive again from tick `tick` on (it rejoined at wall time `now_s`):
    /// it must answer `tick` and the ticks after.
    pub fn revive(&mut self, robot: usize, now_s: f64) {
        let link = &mut self.links[robot];
        link.dead = false;
        link.started = true;
        link.answered_tick = None;
        link.last_heard_s = Some(now_s);
    }

    /// Records that `robot` answered `tick` at wall time `now_s`: a command of its for
    /// `tick` was accepted (the referee accepts no tick ahead of the world's).
    pub fn answered(&mut self, robot: usize, tick: u64, now_s: f64) {
        let link = &mut self.links[robot];
        link.started = true;
        link.answered_tick = Some(link.answered_tick.map_or(tick, |t| t.max(tick)));
        link.last_heard_s = Some(now_s);
    }

    /// Records that a command from `robot`'s process arrived but was not accepted (a
    /// stale or future tick): the robot has started, but this is no answer.
    pub fn heard_from(&mut self, robot: usize) {
        self.links[robot].started = true;
    }

    pub fn is_alive(&self, robot: usize) -> bool {
        !self.links[robot].dead
    }

    /// Whether a command from the robot's process has arrived.
    pub fn has_started(&self, robot: usize) -> bool {
        self.links[robot].started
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

    /// Whether some live robot has not answered `tick` yet ([`Self::waiting_on`] is not
    /// empty), without allocating: the lockstep loop asks it between every look.
    pub fn awaits(&self, tick: u64) -> bool {
        self.links
            .iter()
            .any(|l| !l.dead && l.answered_tick.is_none_or(|t| t < tick))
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

    const NONE: RobotSecret = RobotSecret::NONE;

    #[test]
    fn without_secrets_publishers_bind_on_first_command_and_impostors_are_refused() {
        let mut live: Liveness<u32> = Liveness::new(3, 10.0, 2.0);
        assert!(!live.uses_secrets());
        assert_eq!(live.admit(0, &100, &NONE), Ok(()));
        assert_eq!(live.admit(0, &100, &NONE), Ok(()));
        assert_eq!(
            live.admit(0, &101, &NONE),
            Err(Impostor::NotTheBoundPublisher)
        );
        assert_eq!(
            live.admit(1, &100, &NONE),
            Err(Impostor::OtherRobotsPublisher { owner: 0 })
        );
    }

    #[test]
    fn with_secrets_only_the_robots_secret_is_admitted_whoever_publishes_first() {
        let secret = |b: u8| RobotSecret([b; 16]);
        let mut live: Liveness<u32> = Liveness::new(2, 10.0, 2.0);
        live.require_secrets(vec![secret(1), secret(2), secret(3)]);
        assert!(live.uses_secrets());
        // An impostor publishes first, with no secret and with robot 1's: refused, and it
        // binds nothing.
        assert_eq!(live.admit(0, &900, &NONE), Err(Impostor::WrongSecret));
        assert_eq!(live.admit(0, &900, &secret(2)), Err(Impostor::WrongSecret));
        assert!(!live.has_started(0), "an impostor does not start the robot");
        assert_eq!(live.admit(0, &100, &secret(1)), Ok(()));
        assert_eq!(live.admit(1, &200, &secret(2)), Ok(()));
        // A third robot's secret is ignored: there is no robot 2.
        assert_eq!(live.links.len(), 2);
    }

    #[test]
    fn a_robot_whose_commands_are_all_rejected_has_started_but_never_answers() {
        let mut live: Liveness<u32> = Liveness::new(2, 10.0, 2.0);
        live.answered(0, 0, 0.5);
        live.heard_from(1); // say, stamped u64::MAX
        assert!(live.has_started(1));
        assert_eq!(live.waiting_on(0), vec![1]);
        // Started: the lockstep timeout applies, not the start-up one.
        assert_eq!(
            live.overdue_for_tick(0, 0.0, 2.5),
            vec![(1, DeathCause::StoppedAnswering)]
        );
        // Realtime: silent, though it sent commands (robot 0 answered at 0.5 s).
        assert_eq!(
            live.overdue_silent(0.0, 2.5),
            vec![(1, DeathCause::StoppedAnswering)]
        );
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
        assert!(live.awaits(1));
        assert!(live.overdue_for_tick(1, 2.0, 3.9).is_empty());
        assert_eq!(
            live.overdue_for_tick(1, 2.0, 4.1),
            vec![(1, DeathCause::StoppedAnswering)]
        );
        assert!(live.mark_dead(1));
        assert!(!live.awaits(1), "the dead are not awaited");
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
