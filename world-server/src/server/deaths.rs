//! How the world-server finds dead robots: the periodic housekeeping (re-sends, dead
//! iceoryx2 nodes, liveness timeouts), and the declaration of a death.

use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::{ipc, CallbackProgression};
use protocol::ipc::IpcError;
use tracing::warn;
use world_server::liveness::{DeathCause, Liveness};

use super::nodes::{report_cleanup, sweep_dead_nodes_of};
use super::Session;

/// How often a waiting world re-sends its wake-up event and looks for dead nodes.
pub(super) const RECHECK: Duration = Duration::from_millis(200);

impl Session<'_> {
    /// Every `RECHECK`: wakes the robots again, finds dead nodes, applies timeouts.
    pub(super) fn housekeeping(
        &mut self,
        overdue: impl Fn(&Liveness<UniquePublisherId>, f64) -> Vec<(usize, DeathCause)>,
    ) -> Result<(), IpcError> {
        if self.last_recheck.elapsed() < RECHECK {
            return Ok(());
        }
        self.last_recheck = Instant::now();
        self.check_termination();
        // Re-send the current sensation: a robot that connected late, or missed the
        // sample, gets it now; robots answer each tick once.
        self.publish_sensation()?;
        for robot in self.dead_robot_nodes() {
            self.declare_dead(robot, DeathCause::ProcessDied);
        }
        for (robot, cause) in overdue(&self.liveness, self.now_s()) {
            self.declare_dead(robot, cause);
        }
        Ok(())
    }

    /// Robots of this namespace whose iceoryx2 node is dead, among those that have
    /// started; their stale resources are cleaned up on the way. Robots that never sent a
    /// command are left to the start-up timeout: a node that is still being created can
    /// look dead for a moment, and must not be swept away.
    fn dead_robot_nodes(&self) -> Vec<usize> {
        let namespace = &self.setup.namespace;
        let mut dead = Vec::new();
        let listed = Node::<ipc::Service>::list(self.ports.node.config(), |state| {
            if let NodeState::Dead(view) = state {
                let robot = view
                    .details()
                    .as_ref()
                    .and_then(|d| namespace.robot_of_node(d.name().as_str()))
                    .filter(|&r| {
                        r < self.referee.world().robot_count() && self.liveness.has_started(r)
                    });
                if let Some(robot) = robot {
                    // A node of a process robot K no longer runs in (it was replaced by a
                    // restart, and rejoined) is only cleaned up.
                    let pid = view
                        .id()
                        .pid::<ipc::Service>()
                        .ok()
                        .map(|p| p.value() as u32);
                    let current = self.pids[robot];
                    if current.is_none() || pid.is_none() || pid == current {
                        dead.push(robot);
                    }
                    report_cleanup(view.try_remove_stale_resources());
                }
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            warn!("listing nodes failed: {e:?}");
        }
        dead
    }

    /// At the end: cleans up every dead node of the namespace, started or not, waiting a
    /// moment for each (a first attempt during the episode may have been interrupted).
    pub(super) fn sweep_dead_nodes(&self) {
        sweep_dead_nodes_of(&self.setup.namespace, None);
    }

    pub(super) fn declare_dead(&mut self, robot: usize, cause: DeathCause) {
        if self.liveness.mark_dead(robot) && self.referee.declare_dead(robot, &cause.to_string()) {
            warn!(
                robot,
                tick = self.referee.tick(),
                "robot declared dead: {cause}"
            );
        }
    }
}
