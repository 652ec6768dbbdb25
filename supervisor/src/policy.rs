//! When a child is restarted: the restart policy of a team, as pure decisions from how a
//! process ended (Erlang/OTP-style: a restart per failure, with backoff, within a limit).

use std::time::Duration;

/// Which robot processes are restarted when they end (`--respawn`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Respawn {
    /// Never: a robot that ends stays gone (the world declares it dead).
    Never,
    /// When it fails: killed by a signal, or an exit code but 0 (done), 2 (bad input,
    /// which would fail again) and 4 (it left, declared dead, at the episode's end).
    OnFailure,
}

/// How a process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    Code(i32),
    Signal(i32),
}

impl Ending {
    pub fn of(status: std::process::ExitStatus) -> Self {
        use std::os::unix::process::ExitStatusExt;
        match (status.code(), status.signal()) {
            (Some(code), _) => Ending::Code(code),
            (None, Some(signal)) => Ending::Signal(signal),
            (None, None) => Ending::Code(-1),
        }
    }
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::Code(code) => write!(f, "exit code {code}"),
            Ending::Signal(signal) => write!(f, "signal {signal}"),
        }
    }
}

/// What to do about a process that ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// It finished its part: nothing to do.
    Done,
    /// Start it again after this long.
    Restart(Duration),
    /// It failed and will not be restarted (the policy, the limit, or bad input).
    GiveUp,
}

/// The team's restart policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartPolicy {
    pub respawn: Respawn,
    /// Restarts allowed per process over the episode.
    pub max_restarts: u32,
    /// The first restart's delay; each further one doubles it.
    pub backoff: Duration,
    /// Whether a world-server that fails is restarted from its last snapshot.
    pub restart_world: bool,
}

/// Exit code of a process refused its input: restarting it would fail the same way.
const BAD_INPUT: i32 = 2;
/// A robot's exit code when it leaves declared dead once the episode is over.
const LEFT_DEAD: i32 = 4;

impl RestartPolicy {
    /// What to do about robot process that ended `ending`, restarted `restarts` times
    /// already.
    pub fn robot(&self, ending: Ending, restarts: u32) -> Verdict {
        match (ending, self.respawn) {
            (Ending::Code(0 | LEFT_DEAD), _) => Verdict::Done,
            (Ending::Code(BAD_INPUT), _) | (_, Respawn::Never) => Verdict::GiveUp,
            (_, Respawn::OnFailure) => self.within_limit(restarts),
        }
    }

    /// What to do about the world-server that ended `ending`, restarted `restarts` times
    /// already. Exit codes 0, 1 and 130 end the episode (completed, failed, interrupted).
    pub fn world(&self, ending: Ending, restarts: u32) -> Verdict {
        match ending {
            Ending::Code(0 | 1 | 130) => Verdict::Done,
            Ending::Code(BAD_INPUT) => Verdict::GiveUp,
            _ if self.restart_world => self.within_limit(restarts),
            _ => Verdict::GiveUp,
        }
    }

    fn within_limit(&self, restarts: u32) -> Verdict {
        if restarts >= self.max_restarts {
            return Verdict::GiveUp;
        }
        let factor = 1u32 << restarts.min(16);
        Verdict::Restart(self.backoff.saturating_mul(factor))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(respawn: Respawn) -> RestartPolicy {
        RestartPolicy {
            respawn,
            max_restarts: 3,
            backoff: Duration::from_millis(100),
            restart_world: true,
        }
    }

    #[test]
    fn robots_restart_per_policy_with_doubling_backoff_up_to_the_limit() {
        let on_failure = policy(Respawn::OnFailure);
        let killed = Ending::Signal(9);
        assert_eq!(
            on_failure.robot(killed, 0),
            Verdict::Restart(Duration::from_millis(100))
        );
        assert_eq!(
            on_failure.robot(killed, 2),
            Verdict::Restart(Duration::from_millis(400))
        );
        assert_eq!(on_failure.robot(killed, 3), Verdict::GiveUp, "the limit");
        assert_eq!(
            on_failure.robot(Ending::Code(3), 0),
            Verdict::Restart(Duration::from_millis(100))
        );
        assert_eq!(on_failure.robot(Ending::Code(0), 0), Verdict::Done);
        assert_eq!(
            on_failure.robot(Ending::Code(2), 0),
            Verdict::GiveUp,
            "bad input"
        );
        assert_eq!(policy(Respawn::Never).robot(killed, 0), Verdict::GiveUp);
        assert_eq!(
            policy(Respawn::Never).robot(Ending::Code(0), 0),
            Verdict::Done
        );
        assert_eq!(
            on_failure.robot(Ending::Code(4), 0),
            Verdict::Done,
            "left, declared dead, at the end"
        );
    }

    #[test]
    fn a_failed_world_restarts_from_its_snapshot_and_a_finished_one_ends_the_episode() {
        let team = policy(Respawn::OnFailure);
        for done in [0, 1, 130] {
            assert_eq!(team.world(Ending::Code(done), 0), Verdict::Done);
        }
        assert_eq!(
            team.world(Ending::Signal(9), 0),
            Verdict::Restart(Duration::from_millis(100))
        );
        assert_eq!(team.world(Ending::Code(101), 3), Verdict::GiveUp);
        assert_eq!(team.world(Ending::Code(2), 0), Verdict::GiveUp);
        let no_restart = RestartPolicy {
            restart_world: false,
            ..team
        };
        assert_eq!(no_restart.world(Ending::Signal(9), 0), Verdict::GiveUp);
    }
}
