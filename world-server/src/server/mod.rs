//! The world-server's IPC shell: runs a [`Referee`] (and its world) over iceoryx2.
//!
//! Each tick it publishes the sensation and wakes the robots through an event; it then
//! looks for the live robots' commands, then waits for them on the robots' command event
//! (`Listener::timed_wait`). Every received command goes to the [`Referee`], which
//! validates it and checks its stamp; the shell checks that it is robot K's (see Identity
//! below) before the referee keeps it; the referee steps the world and writes the
//! summary. Deaths are detected two ways: iceoryx2's dead-node detection (a killed
//! process), and the liveness timeouts (a robot that never starts, or stops answering:
//! only accepted commands are answers).
//!
//! Identity: the launcher hands the world every robot's per-episode secret in
//! `$THINKALIKE_ROBOT_SECRETS` (and robot K its own); robot K's commands are accepted
//! only with robot K's secret. A world-server given no secrets (run by hand) says so and
//! falls back to binding robot K to the publisher of its first valid command.
//!
//! With `--switch-goal TICK:GOAL` the world announces the goal switch on the team channel
//! (as `protocol::team::WORLD_SENDER`) when the referee says it is due
//! (`Referee::announcement`).

use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use protocol::ipc::{self as services, ipc_error, IpcError};
use protocol::messages::RobotSecret;
use protocol::team::TeamMessage;
use protocol::{clock, Command, EpisodeStatus, Namespace, Sensation};
use telemetry::profile::{self, Deadline};
use tracing::{debug, info, warn};
use world_server::liveness::Liveness;
use world_server::referee::Referee;
use world_server::summary::Summary;
use world_server::world::RefusedAction;

use crate::cli::{Clock, Setup};

mod deaths;
mod nodes;
mod record;
mod rejoin;
pub mod turns;

pub use record::Recorder;

use nodes::sweep_dead_nodes_of;

/// How long one wait on the command event may last before the loop looks around again.
const POLL: Duration = Duration::from_millis(20);

/// How often the world re-sends tick 0 while its robots start: a subscriber that connects
/// after a sample was sent gets it only with the publisher's next one (iceoryx2 delivers
/// history when the publisher updates its connections), and a robot that subscribed in
/// that gap would wait for the next recheck (`deaths::RECHECK`).
const STARTUP_RESEND: Duration = Duration::from_millis(5);

pub struct Outcome {
    pub summary: Summary,
    pub interrupted: bool,
    /// Each robot's deadlines: in lockstep none is ever missed.
    pub deadlines: Vec<Deadline>,
    /// `--profile-by-turns`: which ticks were profiled, and how fast each turn ran.
    pub turns: Option<turns::Turns>,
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
    /// The world's own voice on the team channel, if it has something to announce.
    team_out: Option<Publisher<ipc::Service, [u8], ()>>,
}

/// The world's ports, and whether a SIGINT or SIGTERM came while they were opened.
/// iceoryx2's handler for them is put in place right after the node is created: without
/// it a signal before the first wait ended the process at once and left the namespace's
/// shared memory behind.
fn open_ports(
    namespace: &Namespace,
    robots: usize,
    announces: bool,
) -> Result<(Ports, bool), IpcError> {
    let node = services::node(namespace, &namespace.world_node())?;
    let interrupted = services::termination_requested(&node);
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
    let team_out = if announces {
        Some(services::team_publisher(&node, namespace, "the world")?)
    } else {
        None
    };
    let ports = Ports {
        node,
        sensation,
        wake_robots,
        commands,
        command_ready,
        team,
        team_out,
    };
    Ok((ports, interrupted))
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
    /// When the current tick's sensation first went out (`clock::monotonic_ns`), until
    /// its last command is in: the tick's reaction time.
    tick_published_ns: Option<u64>,
    /// The tick whose sensation was published last.
    published_tick: Option<u64>,
    /// The tick this process started at: 0, or a resumed snapshot's.
    first_tick: u64,
    /// When the published tick first went out.
    first_published_ns: u64,
    /// Dead robots whose process asked to rejoin during this tick.
    rejoining: Vec<usize>,
    /// The pid of each robot's process, as its accepted commands say.
    pids: Vec<Option<u32>>,
    /// Deposits when the last snapshot was written.
    snapshot_deposits: usize,
    /// When the first and the last step were taken.
    steps: Option<(Instant, Instant, u64)>,
    /// `--profile-by-turns`: which ticks are profiled, and their rates.
    turns: Option<turns::Turns>,
    deadlines: Vec<Deadline>,
    /// `--record`: the recording, written once a tick.
    recorder: Option<Recorder>,
}

pub fn run(setup: &Setup, recorder: Option<Recorder>) -> Result<Outcome, IpcError> {
    let robots = setup.scenario.robots.len();
    let secrets = setup.secrets.clone();
    // A world-server restarted after a crash finds its predecessor's node dead, holding
    // the sensation service's one publisher: clear it away first (only the world's:
    // robots' dead nodes are its to find during the episode).
    sweep_dead_nodes_of(&setup.namespace, Some(&setup.namespace.world_node()));
    let (ports, interrupted) = open_ports(&setup.namespace, robots, setup.switch_goal.is_some())?;
    let timing = &setup.scenario.timing;
    let mut liveness = Liveness::new(
        robots,
        timing.startup_timeout_s as f64,
        timing.lockstep_timeout_s as f64,
    );
    match secrets {
        Some(secrets) => liveness.require_secrets(secrets),
        None => warn!(
            "no robot secrets given (${} is not set): robot K is whichever process \
             publishes robot K's first valid command",
            RobotSecret::WORLD_ENV
        ),
    }
    let mut referee = match &setup.resume {
        // Checked by the setup already; a snapshot knows its goal switch.
        Some(bytes) => Referee::resume(bytes).map_err(|e| IpcError {
            what: "--resume".into(),
            detail: e.to_string(),
        })?,
        None => setup.world_setup().referee(false),
    };
    if recorder.is_some() {
        referee.start_recording();
    }
    // The robots the snapshot's world had declared dead stay dead: nobody waits for them.
    for robot in 0..robots {
        if !referee.world().is_alive(robot) {
            liveness.mark_dead(robot);
        }
    }
    let first_tick = referee.tick();
    let first_deposits = referee.world().deposited();
    let mut session = Session {
        ports,
        referee,
        liveness,
        started: Instant::now(),
        last_recheck: Instant::now(),
        interrupted,
        tick_published_ns: None,
        published_tick: None,
        first_tick,
        first_published_ns: 0,
        rejoining: Vec::new(),
        pids: vec![None; robots],
        snapshot_deposits: first_deposits,
        steps: None,
        turns: setup.profile_turns.map(turns::Turns::new),
        deadlines: (0..robots)
            .map(|robot| Deadline {
                robot,
                ..Deadline::default()
            })
            .collect(),
        recorder,
        setup,
    };
    info!(
        namespace = %setup.namespace, scenario = %setup.scenario.name, seed = setup.scenario.seed,
        robots, objects = setup.scenario.objects.len(), clock = setup.clock.label(),
        secrets = session.liveness.uses_secrets(), tick = first_tick,
        epoch = session.referee.epoch(), "world-server up"
    );
    session.write_snapshot();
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
            self.announce_goal_if_due()?;
            self.publish_sensation()?;
            let tick = self.referee.tick();
            let starting = tick == self.first_tick;
            let since = if starting { 0.0 } else { self.now_s() };
            let waiting = profile::span("wait");
            if !starting {
                self.spin_for_commands(tick);
            }
            while self.liveness.awaits(tick) && !self.interrupted {
                let poll = if starting { STARTUP_RESEND } else { POLL };
                self.wait_for_commands(poll)?;
                if starting {
                    self.publish_sensation()?;
                }
                self.housekeeping(|live, now| live.overdue_for_tick(tick, since, now))?;
            }
            drop(waiting);
            if self.referee.status().is_over() || self.interrupted {
                // The last robot died while we waited, or we were told to stop: a tick
                // not every live robot answered is not stepped.
                break;
            }
            self.step();
        }
        Ok(())
    }

    fn run_realtime(&mut self, speedup: f64) -> Result<(), IpcError> {
        let period = Duration::from_secs_f64(self.setup.scenario.physics.tick_s as f64 / speedup);
        // Start once every robot has answered (or was declared dead), as in lockstep.
        self.publish_sensation()?;
        let first = self.first_tick;
        while self.liveness.awaits(first) && !self.interrupted {
            self.wait_for_commands(STARTUP_RESEND)?;
            self.publish_sensation()?;
            self.housekeeping(|live, now| live.overdue_for_tick(first, 0.0, now))?;
        }
        let start = self.now_s();
        let mut next = Instant::now() + period;
        while !self.referee.status().is_over() && !self.interrupted {
            // Take in what arrived at least once a tick, even when behind the clock: a
            // world that falls behind must not stop hearing its robots (it declared every
            // robot of an overloaded team silent, then dead).
            let waiting = profile::span("wait");
            self.wait_until(next)?;
            drop(waiting);
            next += period;
            self.housekeeping(|live, now| live.overdue_silent(start, now))?;
            self.step();
            self.announce_goal_if_due()?;
            self.publish_sensation()?;
        }
        Ok(())
    }

    /// Realtime: takes in commands until the clock reaches `deadline`, at least once.
    /// Commands apply at the tick anyway, so it need not wake for them: it sleeps
    /// (`nanosleep`, to the microsecond; a wait on the command event's socket would
    /// wake up to a whole kernel tick late, 4 ms here, a tick period at speedup 12) until
    /// `--spin-us` before the deadline, then looks (yielding the core between looks).
    fn wait_until(&mut self, deadline: Instant) -> Result<(), IpcError> {
        let spin = self.setup.spin;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left > spin {
                std::thread::sleep((left - spin).min(POLL));
                self.check_termination();
            }
            self.take_in();
            if Instant::now() >= deadline || self.interrupted {
                return Ok(());
            }
            if left <= spin {
                std::thread::yield_now();
            }
        }
    }

    /// Takes in whatever arrived without waiting: the robots' commands and the team
    /// channel. Their wake-ups are left undrained: iceoryx2 sends a datagram only to a
    /// listener that drained the last one, so an undrained listener costs the robots'
    /// notifications no `sendto` and this look no `recvfrom`, and its socket holds only
    /// the few datagrams sent while it was being marked notified.
    fn take_in(&mut self) {
        self.receive_commands();
        self.receive_team_messages();
    }

    /// Steps the referee; a live robot whose command for the tick is not in missed it.
    fn step(&mut self) {
        let tick = self.referee.tick();
        if self.liveness.awaits(tick) {
            for robot in self.liveness.waiting_on(tick) {
                self.deadlines[robot].missed += 1;
            }
        }
        self.tick_published_ns = None;
        let refused = {
            let _span = profile::span("step");
            self.referee.step()
        };
        self.log_refused(&refused);
        self.rejoin_waiting();
        if let Some(recorder) = &mut self.recorder {
            recorder.write_tick(self.referee.take_recorded());
        }
        if let Some((_, every)) = self.setup.snapshots {
            // Also at every deposit: a restart must never undo one (the team would
            // deposit that object again, and a real one cannot be).
            let deposited = self.referee.world().deposited();
            if self.referee.tick().is_multiple_of(every) || deposited != self.snapshot_deposits {
                self.snapshot_deposits = deposited;
                self.write_snapshot();
            }
        }
        let now = Instant::now();
        if let Some(turns) = &mut self.turns {
            turns.stepped(tick, now);
        }
        self.steps = Some(match self.steps {
            None => (now, now, 1),
            Some((first, _, steps)) => (first, now, steps + 1),
        });
    }

    /// Writes the referee's snapshot to `--snapshot`, if asked for, atomically. A failure
    /// is logged, not fatal: the episode goes on, and a restart resumes an older one.
    fn write_snapshot(&self) {
        let Some((path, _)) = &self.setup.snapshots else {
            return;
        };
        let _span = profile::span("snapshot");
        let written = self
            .referee
            .snapshot()
            .map_err(|e| e.to_string())
            .and_then(|bytes| {
                crate::write_atomically(path, &bytes, true).map_err(|e| e.to_string())
            });
        if let Err(e) = written {
            warn!(
                tick = self.referee.tick(),
                "--snapshot {}: {e}",
                path.display()
            );
        }
    }

    /// Ticks per second between the first and the last step.
    fn ticks_per_s(&self) -> Option<f64> {
        let (first, last, steps) = self.steps?;
        let seconds = (last - first).as_secs_f64();
        (steps > 1 && seconds > 0.0).then(|| (steps - 1) as f64 / seconds)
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
        let tick = self.referee.tick();
        let first_publication = self.published_tick != Some(tick);
        if first_publication {
            if let Some(turns) = &self.turns {
                // Before the tick's first span: the whole tick is in its turn.
                turns.begin(tick);
            }
        }
        let _span = profile::span("publish");
        // Stamped once built, as the raw floor's ping stamps its Sensation: the flight is
        // the message's, and building it is the publish span's. A re-send (housekeeping,
        // start-up) keeps the tick's first publication as its stamp: a robot that takes
        // it late shows its whole wait.
        let first_stamp = self.first_published_ns;
        let sensation = self.referee.publish_stamped(|| {
            if first_publication {
                clock::monotonic_ns()
            } else {
                first_stamp
            }
        });
        if first_publication {
            self.published_tick = Some(tick);
            self.first_published_ns = sensation.stamp.monotonic_ns;
            // The first tick's reaction is the robots' start-up: not a tick's.
            self.tick_published_ns = (tick != self.first_tick).then_some(self.first_published_ns);
        }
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

    /// Publishes the world's team message due now (a goal switch), if any, before the
    /// tick's sensation goes out.
    fn announce_goal_if_due(&mut self) -> Result<(), IpcError> {
        let Some(message) = self.referee.announcement() else {
            return Ok(());
        };
        // Opened whenever a switch is scheduled.
        let Some(publisher) = self.ports.team_out.as_ref() else {
            return Ok(());
        };
        services::publish_team(publisher, &message)?;
        info!(
            tick = self.referee.tick(),
            "announced on the team channel: {:?}", message.body
        );
        Ok(())
    }

    fn wake_robots(&mut self) -> Result<(), IpcError> {
        self.ports
            .wake_robots
            .notify()
            .map(|_| ())
            .map_err(|e| ipc_error("notify robots")(&e))
    }

    /// Looks for `tick`'s commands for up to `--spin-us` without sleeping, yielding the
    /// core between looks (a robot on it runs at once): a sleeping world is woken once per
    /// robot, and each wake-up is a trip through the scheduler. The robots' wake-ups are
    /// left undrained meanwhile ([`Self::take_in`]); a wait that follows drains them
    /// first, and returns at once if one came.
    fn spin_for_commands(&mut self, tick: u64) {
        if self.setup.spin.is_zero() {
            return;
        }
        services::spin_until(self.setup.spin, || {
            self.receive_commands();
            !self.liveness.awaits(tick)
        });
        self.receive_team_messages();
    }

    /// Blocks until a robot signals a command (or `timeout`), then takes in every command.
    fn wait_for_commands(&mut self, timeout: Duration) -> Result<(), IpcError> {
        // A wait with (almost) no time left only looks (`SHORTEST_WAIT` says why).
        let listener = &self.ports.command_ready;
        let waited = if timeout < services::SHORTEST_WAIT {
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
        let requested = services::termination_requested(&self.ports.node);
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
                self.notice_a_new_process(robot, &origin, &command);
                if self.asks_to_rejoin(robot, &origin, &command) {
                    // Recorded only if it is robot K's (anyone's command is swallowed
                    // while K's rejoin is pending).
                    if self.liveness.is_robot(robot, &origin, &command.secret) {
                        self.referee.note_rejoin_request(robot, &command);
                    }
                    continue;
                }
                let liveness = &mut self.liveness;
                let verdict = self
                    .referee
                    .admit_if(robot, &command, |_| {
                        liveness.admit(robot, &origin, &command.secret)
                    })
                    .map(|admitted| (admitted.pid, admitted.tick));
                match verdict {
                    Ok((pid, tick)) => {
                        self.referee.record_pid(robot, pid);
                        self.pids[robot] = Some(pid);
                        self.liveness.answered(robot, tick, now);
                        self.note_answer(robot, tick, command.stamp.monotonic_ns);
                    }
                    Err(rejected) => {
                        if rejected.from_the_robot() {
                            // Its process, but no answer: it still times out.
                            self.liveness.heard_from(robot);
                        }
                        warn!(
                            robot,
                            tick = self.referee.tick(),
                            reason = rejected.reason(),
                            "dropped a command: {rejected}"
                        );
                    }
                }
            }
        }
    }

    /// Profiles an accepted command: its flight, a late one, and the tick's reaction time
    /// once the last live robot's command for it is in.
    fn note_answer(&mut self, robot: usize, tick: u64, stamp_ns: u64) {
        let received = profile::receipt();
        profile::flight_to("command", stamp_ns, received);
        let current = self.referee.tick();
        if tick < current {
            self.deadlines[robot].late += 1;
        } else if !self.liveness.awaits(current) {
            if let Some(published_ns) = self.tick_published_ns.take() {
                profile::flight_to("tick", published_ns, received);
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

    fn finish(mut self) -> Result<Outcome, IpcError> {
        if self.interrupted && !self.referee.status().is_over() {
            self.referee.time_out();
        }
        // Tell the robots the episode is over; they exit when they see it.
        self.publish_sensation()?;
        self.write_snapshot();
        self.sweep_dead_nodes();
        let status = self.referee.status();
        self.receive_team_messages();
        let (free, carried, deposited) = self.referee.world().object_census();
        let ticks_per_s = self.ticks_per_s();
        let frames: Vec<_> = self.referee.take_recorded().collect();
        let mut summary = self.referee.finish(
            self.started.elapsed().as_secs_f64(),
            self.setup.clock.label(),
        );
        summary.ticks_per_s = ticks_per_s;
        if self.interrupted {
            summary.status = "interrupted".into();
        }
        if let Some(recorder) = self.recorder.take() {
            let json = serde_json::to_string(&summary).unwrap_or_default();
            recorder.finish(frames, json);
        }
        info!(
            status = ?status, ticks = summary.ticks, sim_time_s = summary.sim_time_s,
            wall_time_s = summary.wall_time_s, free, carried, deposited, "episode over"
        );
        debug_assert!(status != EpisodeStatus::Running);
        Ok(Outcome {
            summary,
            interrupted: self.interrupted,
            deadlines: self.deadlines,
            turns: self.turns,
        })
    }
}
