//! The world-server's IPC shell: runs a [`Referee`] (and its world) over iceoryx2.
//!
//! Each tick it publishes the sensation and wakes the robots through an event; it then
//! waits (on a WaitSet, woken by the robots' command event) for the live robots'
//! commands. Every received command goes to the [`Referee`], which validates it, and the
//! shell checks it against the publisher bound to its robot before the referee keeps it;
//! the referee steps the world and writes the summary. Deaths are detected two ways:
//! iceoryx2's dead-node detection (a killed process), and the liveness timeouts (a robot
//! that never starts, or stops answering).

use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::{Node, NodeCleanupFailure, NodeState, NodeView, NodeWaitFailure};
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, CallbackProgression};
use protocol::ipc::{self as services, ipc_error, IpcError};
use protocol::team::TeamMessage;
use protocol::{clock, Command, EpisodeStatus, Namespace, Sensation};
use tracing::{debug, info, warn};
use world_server::liveness::{DeathCause, Liveness};
use world_server::referee::Referee;
use world_server::summary::Summary;
use world_server::world::RefusedAction;

use crate::cli::{Clock, Setup};

/// How long one wait on the WaitSet may last before the loop looks around again.
const POLL: Duration = Duration::from_millis(20);
/// Shorter waits only poll: see `wait_for_commands`.
const MIN_WAIT: Duration = Duration::from_millis(1);
/// How often a waiting world re-sends its wake-up event and looks for dead nodes.
const RECHECK: Duration = Duration::from_millis(200);

/// How long the final sweep waits for one dead node's resources.
const CLEANUP_WAIT: Duration = Duration::from_secs(1);

fn report_cleanup(result: Result<(), NodeCleanupFailure>) {
    match result {
        Ok(()) => {}
        Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => {
            debug!("dead node already cleaned up")
        }
        Err(e) => warn!("cleaning up a dead node failed: {e:?}"),
    }
}

pub struct Outcome {
    pub summary: Summary,
    pub interrupted: bool,
}

impl Outcome {
    pub fn exit_code(&self) -> u8 {
        if self.interrupted {
            130
        } else if self.summary.completed {
            0
        } else {
            1
        }
    }
}

struct Ports {
    node: Node<ipc::Service>,
    sensation: Publisher<ipc::Service, Sensation, ()>,
    wake_robots: Notifier<ipc::Service>,
    commands: Vec<Subscriber<ipc::Service, Command, ()>>,
    command_ready: Listener<ipc::Service>,
    team: Subscriber<ipc::Service, [u8], ()>,
}

fn open_ports(namespace: &Namespace, robots: usize) -> Result<Ports, IpcError> {
    let node = services::node(namespace, &namespace.world_node())?;
    let sensation = services::sensation_service(&node, namespace)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            ipc_error(
                "create sensation publisher (is another world-server running in this namespace?)",
            )(&e)
        })?;
    let wake_robots = services::sensation_event(&node, namespace)?
        .notifier_builder()
        .create()
        .map_err(|e| ipc_error("create sensation notifier")(&e))?;
    let commands = (0..robots)
        .map(|id| {
            services::command_service(&node, namespace, id)?
                .subscriber_builder()
                .create()
                .map_err(|e| ipc_error(format!("subscribe to robot {id}'s commands"))(&e))
        })
        .collect::<Result<_, _>>()?;
    let command_ready = services::command_event(&node, namespace)?
        .listener_builder()
        .create()
        .map_err(|e| ipc_error("create command listener")(&e))?;
    let team = services::team_service(&node, namespace)?
        .subscriber_builder()
        .create()
        .map_err(|e| ipc_error("subscribe to the team channel")(&e))?;
    Ok(Ports {
        node,
        sensation,
        wake_robots,
        commands,
        command_ready,
        team,
    })
}

/// The referee and everything the shell tracks around it.
struct Session<'a> {
    setup: &'a Setup,
    ports: Ports,
    referee: Referee,
    liveness: Liveness<UniquePublisherId>,
    started: Instant,
    last_recheck: Instant,
    interrupted: bool,
}

pub fn run(setup: &Setup) -> Result<Outcome, IpcError> {
    let robots = setup.scenario.robots.len();
    let ports = open_ports(&setup.namespace, robots)?;
    let timing = &setup.scenario.timing;
    let mut session = Session {
        ports,
        referee: Referee::new(setup.scenario.clone()),
        liveness: Liveness::new(
            robots,
            timing.startup_timeout_s as f64,
            timing.lockstep_timeout_s as f64,
        ),
        started: Instant::now(),
        last_recheck: Instant::now(),
        interrupted: false,
        setup,
    };
    info!(
        namespace = %setup.namespace, scenario = %setup.scenario.name, seed = setup.scenario.seed,
        robots, objects = setup.scenario.objects.len(), clock = setup.clock.label(),
        "world-server up"
    );
    match setup.clock {
        Clock::Lockstep => session.run_lockstep()?,
        Clock::Realtime { speedup } => session.run_realtime(speedup)?,
    }
    session.finish()
}

impl Session<'_> {
    fn now_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    fn run_lockstep(&mut self) -> Result<(), IpcError> {
        while !self.referee.status().is_over() && !self.interrupted {
            self.check_termination();
            self.publish_sensation()?;
            let tick = self.referee.tick();
            let since = if tick == 0 { 0.0 } else { self.now_s() };
            while !self.liveness.waiting_on(tick).is_empty() && !self.interrupted {
                self.wait_for_commands(POLL)?;
                self.housekeeping(|live, now| live.overdue_for_tick(tick, since, now))?;
            }
            if self.referee.status().is_over() {
                break; // the last robot died while we waited
            }
            let refused = self.referee.step_lockstep();
            self.log_refused(&refused);
        }
        Ok(())
    }

    fn run_realtime(&mut self, speedup: f64) -> Result<(), IpcError> {
        let period = Duration::from_secs_f64(self.setup.scenario.physics.tick_s as f64 / speedup);
        // Start once every robot has answered (or was declared dead), as in lockstep.
        self.publish_sensation()?;
        while !self.liveness.waiting_on(0).is_empty() && !self.interrupted {
            self.wait_for_commands(POLL)?;
            self.housekeeping(|live, now| live.overdue_for_tick(0, 0.0, now))?;
        }
        let start = self.now_s();
        let mut next = Instant::now() + period;
        while !self.referee.status().is_over() && !self.interrupted {
            while Instant::now() < next && !self.interrupted {
                self.wait_for_commands(next.saturating_duration_since(Instant::now()).min(POLL))?;
            }
            next += period;
            self.housekeeping(|live, now| live.overdue_silent(start, now))?;
            let refused = self.referee.step_realtime();
            self.log_refused(&refused);
            self.publish_sensation()?;
        }
        Ok(())
    }

    fn log_refused(&self, refused: &[RefusedAction]) {
        for refused in refused {
            debug!(
                robot = refused.robot,
                tick = self.referee.tick(),
                "action refused: {}",
                refused.refusal
            );
        }
    }

    fn publish_sensation(&mut self) -> Result<(), IpcError> {
        let mut sensation = self.referee.sensation();
        sensation.stamp.monotonic_ns = clock::monotonic_ns();
        let sample = self
            .ports
            .sensation
            .loan_uninit()
            .map_err(|e| ipc_error("loan sensation sample")(&e))?;
        sample
            .write_payload(sensation)
            .send()
            .map_err(|e| ipc_error("send sensation")(&e))?;
        self.wake_robots()
    }

    fn wake_robots(&mut self) -> Result<(), IpcError> {
        self.ports
            .wake_robots
            .notify()
            .map(|_| ())
            .map_err(|e| ipc_error("notify robots")(&e))
    }

    /// Blocks until a robot signals a command (or `timeout`), then takes in every command.
    fn wait_for_commands(&mut self, timeout: Duration) -> Result<(), IpcError> {
        // The socket underneath takes its timeout in whole microseconds, and a zero
        // timeout means none at all: a wait shorter than that would block forever.
        // A wait with (almost) no time left only looks.
        let listener = &self.ports.command_ready;
        let waited = if timeout < MIN_WAIT {
            listener.try_wait(|_| {})
        } else {
            listener.timed_wait(|_| {}, timeout)
        };
        match waited {
            Ok(_) => {}
            // A signal broke the wait: see whether it asks us to stop.
            Err(ListenerWaitError::InterruptSignal) => self.check_termination(),
            Err(e) => return Err(ipc_error("wait for commands")(&e)),
        }
        self.receive_commands();
        self.receive_team_messages();
        Ok(())
    }

    /// Notes a SIGINT or SIGTERM, which iceoryx2's signal handling caught.
    fn check_termination(&mut self) {
        let requested = matches!(
            self.ports.node.wait(Duration::ZERO),
            Err(NodeWaitFailure::TerminationRequest)
        );
        if requested && !self.interrupted {
            warn!("termination requested; ending the episode");
            self.interrupted = true;
        }
    }

    fn receive_commands(&mut self) {
        let now = self.now_s();
        for robot in 0..self.ports.commands.len() {
            loop {
                let sample = match self.ports.commands[robot].receive() {
                    Ok(Some(sample)) => sample,
                    Ok(None) => break,
                    Err(e) => {
                        warn!(robot, "receiving a command failed: {e:?}");
                        break;
                    }
                };
                let origin = sample.origin();
                let command = *sample.payload();
                drop(sample);
                let liveness = &mut self.liveness;
                let verdict = self
                    .referee
                    .admit_if(robot, &command, |_| liveness.admit(robot, &origin))
                    .map(|valid| (valid.pid, valid.stamp.tick));
                match verdict {
                    Ok((pid, tick)) => {
                        self.referee.record_pid(robot, pid);
                        self.liveness.answered(robot, tick, now);
                    }
                    Err(reason) => warn!(robot, "dropped a command: {reason}"),
                }
            }
        }
    }

    fn receive_team_messages(&mut self) {
        let mut messages = Vec::new();
        while let Ok(Some(sample)) = self.ports.team.receive() {
            messages.push(TeamMessage::decode(sample.payload()).map_err(|r| r.to_string()));
        }
        for reason in self.referee.record_team(messages) {
            warn!("dropped a team message: {reason}");
        }
    }

    /// Every `RECHECK`: wakes the robots again, finds dead nodes, applies timeouts.
    fn housekeeping(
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
                    dead.push(robot);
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
    fn sweep_dead_nodes(&self) {
        let listed = Node::<ipc::Service>::list(self.ports.node.config(), |state| {
            if let NodeState::Dead(view) = state {
                report_cleanup(view.blocking_remove_stale_resources(CLEANUP_WAIT));
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            warn!("listing nodes failed: {e:?}");
        }
    }

    fn declare_dead(&mut self, robot: usize, cause: DeathCause) {
        if self.liveness.mark_dead(robot) && self.referee.declare_dead(robot, &cause.to_string()) {
            warn!(
                robot,
                tick = self.referee.tick(),
                "robot declared dead: {cause}"
            );
        }
    }

    fn finish(mut self) -> Result<Outcome, IpcError> {
        if self.interrupted && !self.referee.status().is_over() {
            self.referee.time_out();
        }
        // Tell the robots the episode is over; they exit when they see it.
        self.publish_sensation()?;
        self.sweep_dead_nodes();
        let status = self.referee.status();
        self.receive_team_messages();
        let (free, carried, deposited) = self.referee.world().object_census();
        let mut summary = self.referee.finish(
            self.started.elapsed().as_secs_f64(),
            self.setup.clock.label(),
        );
        if self.interrupted {
            summary.status = "interrupted".into();
        }
        info!(
            status = ?status, ticks = summary.ticks, sim_time_s = summary.sim_time_s,
            wall_time_s = summary.wall_time_s, free, carried, deposited, "episode over"
        );
        debug_assert!(status != EpisodeStatus::Running);
        Ok(Outcome {
            summary,
            interrupted: self.interrupted,
        })
    }
}
