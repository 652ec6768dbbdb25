//! Robots that come back: a new process of robot K (a restart, noticed by its pid sooner
//! than its dead node), or robot K's process answering while declared dead (respawned,
//! resumed after a stop, or a late joiner). They rejoin between two ticks, so that every
//! robot sees them back at the same tick (docs/ARCHITECTURE.md, Liveness).

use iceoryx2::identifiers::UniquePublisherId;
use protocol::Command;
use tracing::{info, warn};
use world_server::liveness::DeathCause;

use super::Session;

impl Session<'_> {
    /// Robot K's command from another process than the one it heard so far (a restart,
    /// sooner than its dead node was noticed): the old process is dead, so that what it
    /// carried falls and every brain sees the robot rejoin.
    pub(super) fn notice_a_new_process(
        &mut self,
        robot: usize,
        origin: &UniquePublisherId,
        command: &Command,
    ) {
        let replaced = self.pids[robot].is_some_and(|pid| pid != command.pid)
            && self.referee.world().is_alive(robot)
            && self.liveness.is_robot(robot, origin, &command.secret);
        if replaced {
            self.pids[robot] = None;
            self.declare_dead(robot, DeathCause::Replaced);
        }
    }

    /// Whether a command on dead robot `robot`'s channel asks to rejoin: robot K's process
    /// (by its secret) answering while dead, a respawned one or one that resumed after a
    /// stop. It rejoins between this tick and the next ([`Self::step`]), so that every
    /// robot sees it alive at the same tick.
    pub(super) fn asks_to_rejoin(
        &mut self,
        robot: usize,
        origin: &UniquePublisherId,
        command: &Command,
    ) -> bool {
        if self.referee.world().is_alive(robot) || self.referee.status().is_over() {
            return false;
        }
        if self.rejoining.contains(&robot) {
            return true;
        }
        if self.liveness.may_rejoin(robot, origin, &command.secret) {
            info!(robot, tick = self.referee.tick(), "robot asks to rejoin");
            self.rejoining.push(robot);
            self.pids[robot] = Some(command.pid);
            return true;
        }
        false
    }

    /// Brings back the robots that asked to rejoin during the tick just stepped.
    pub(super) fn rejoin_waiting(&mut self) {
        let now = self.now_s();
        for robot in std::mem::take(&mut self.rejoining) {
            if self.referee.rejoin(robot) {
                self.liveness.revive(robot, now);
                warn!(robot, tick = self.referee.tick(), "robot rejoined");
            }
        }
    }
}
