//! robot-agent: one robot as its own process.
//!
//! A thin iceoryx2 shell around the `robot_agent` library. It looks for the next
//! sensation, then sleeps until the world's sensation event wakes it
//! (`protocol::ipc::wait_for_sensation`), validates the newest sensation, asks its policy
//! for a command, and publishes the command on its own command service. It exits 0 when
//! the episode is over, 2 on bad input, 3 when the world-server goes silent, 4 when the
//! world declared it dead and the episode is over (while it goes on, a robot declared
//! dead asks to rejoin), 5 when the run fails (iceoryx2, or no such robot in the arena). Bad input is one line on stderr
//! naming the flag, the value and the allowed range (a malformed command line too);
//! `--check` checks every flag as a run would and exits, joining no team.

use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use iceoryx2::node::Node;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use protocol::bounds::within;
use protocol::faults::{LinkFaults, SensationFaults};
use protocol::ipc::{self as services, ipc_error, IpcError, SPIN_US};
use protocol::limits::MAX_ROBOTS;
use protocol::messages::RobotSecret;
use protocol::team::TeamMessage;
use protocol::transport::RobotLink;
use protocol::{clock, Command, Namespace, Sensation};
use robot_agent::agent::{Agent, Leave, Turn, TurnError};
use robot_agent::cli::Cli;
use robot_agent::policy::Policy;
use robot_agent::registry;
use telemetry::profile::{self, Process, RunMeta};
use tracing::{debug, info, warn};

/// `--world-timeout-s`, s: from a blink to an hour.
const WORLD_TIMEOUT_S: std::ops::RangeInclusive<f64> = 0.01..=3600.0;

/// How long a wait for the sensation lasts before the robot looks around anyway.
const WAKE_CHECK: Duration = Duration::from_millis(100);

enum Exit {
    EpisodeOver,
    Terminated,
    WorldSilent,
    DeclaredDead,
}

fn main() -> ExitCode {
    let cli = match parse_command_line() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    if let Err(e) = within("--id", cli.id, 0..=MAX_ROBOTS - 1) {
        return bad_input(&e.to_string());
    }
    let profile = match &cli.profile {
        Some(dir) => match telemetry::profile::Profile::new(dir, Process::Robot(cli.id)) {
            Ok(profile) => Some(profile),
            Err(message) => return bad_input(&message),
        },
        None => None,
    };
    let profiled = telemetry::init_profiled("info,iceoryx2=warn", profile);
    debug!(robot = cli.id, "tracing up");
    let namespace = match Namespace::resolve(cli.namespace.as_deref()) {
        Ok(ns) => ns,
        Err(e) => return bad_input(&format!("--namespace: {e}")),
    };
    if let Err(e) = within("--world-timeout-s", cli.world_timeout_s, WORLD_TIMEOUT_S) {
        return bad_input(&e.to_string());
    }
    if let Err(e) = within("--spin-us", cli.spin_us, SPIN_US) {
        return bad_input(&e.to_string());
    }
    if let Some(Err(e)) = cli
        .profile_by_turns
        .map(|ticks| within("--profile-by-turns", ticks, profile::TURN_TICKS))
    {
        return bad_input(&e.to_string());
    }
    let options = match cli.policy_options() {
        Ok(options) => options,
        Err(message) => return bad_input(&message),
    };
    let policy = match registry::by_name(&cli.policy, &options) {
        Ok(p) => p,
        Err(e) => return bad_input(&format!("--policy: {e}")),
    };
    let link_faults = match cli.link_faults() {
        Ok(faults) => faults,
        Err(message) => return bad_input(&message),
    };
    let secret = match robot_secret() {
        Ok(secret) => secret,
        Err(message) => return bad_input(&message),
    };
    if cli.check {
        return ExitCode::SUCCESS;
    }
    let policy_name = policy.name();
    let outcome = run(&cli, &namespace, policy, secret, link_faults);
    if let Some(profiled) = profiled {
        let meta = RunMeta::default().with(&format!("robot {}", cli.id), policy_name);
        if let Err(e) = profiled.finish(meta) {
            warn!(robot = cli.id, "--profile: {e}");
        }
    }
    // Its node is gone: if it was the namespace's last, nothing of the namespace stays.
    if let Err(e) = protocol::ipc::remove_namespace_files_if_unused(&namespace) {
        warn!(robot = cli.id, "removing the namespace's files: {e}");
    }
    match outcome {
        Ok(Exit::EpisodeOver | Exit::Terminated) => ExitCode::SUCCESS,
        Ok(Exit::WorldSilent) => ExitCode::from(3),
        Ok(Exit::DeclaredDead) => ExitCode::from(4),
        Err(e) => runtime_failure(&format!("robot {}: {e}", cli.id)),
    }
}

/// The secret the launcher gave this robot (`$THINKALIKE_ROBOT_SECRET`), stamped into
/// every command so that the world knows this process is robot `--id`; none when it was
/// started by hand (a world given secrets then refuses its commands).
fn robot_secret() -> Result<RobotSecret, String> {
    match std::env::var(RobotSecret::ROBOT_ENV) {
        Ok(hex) => {
            RobotSecret::from_hex(&hex).map_err(|e| format!("${}: {e}", RobotSecret::ROBOT_ENV))
        }
        Err(std::env::VarError::NotPresent) => Ok(RobotSecret::NONE),
        // Not the error's text: it would show the value, a secret.
        Err(std::env::VarError::NotUnicode(_)) => Err(format!(
            "${}: not valid Unicode (the value is not shown)",
            RobotSecret::ROBOT_ENV
        )),
    }
}

/// The allowed range of a numeric flag, for errors about values clap could not parse.
fn flag_range(flag: &str) -> Option<String> {
    use robot_agent::noise_flags::{BUDGET_EPISODES, BUDGET_MS, PROBABILITY, SIGMA_M};
    use telemetry::range_text;
    match flag {
        "--id" => Some(range_text(&(0..=MAX_ROBOTS - 1))),
        "--budget" => Some(range_text(&BUDGET_EPISODES)),
        "--budget-ms" => Some(range_text(&BUDGET_MS)),
        "--world-timeout-s" => Some(range_text(&WORLD_TIMEOUT_S)),
        "--spin-us" => Some(range_text(&SPIN_US)),
        "--profile-by-turns" => Some(range_text(&profile::TURN_TICKS)),
        "--noise-sigma" => Some(range_text(&SIGMA_M)),
        "--miss-probability" | "--role-misread-probability" => Some(range_text(&PROBABILITY)),
        "--brain-seed" => Some(range_text(&(0..=u64::MAX))),
        _ => None,
    }
}

/// One line on stderr and exit code 5: the run failed (iceoryx2, the arena), not its
/// input, so a supervisor may try again.
fn runtime_failure(message: &str) -> ExitCode {
    let _ = writeln!(std::io::stderr(), "robot-agent: {message}");
    ExitCode::from(5)
}

fn bad_input(message: &str) -> ExitCode {
    // Not eprintln!: it panics when stderr is closed.
    let _ = writeln!(std::io::stderr(), "robot-agent: {message}");
    ExitCode::from(2)
}

/// The command line, or the exit code: 0 after `--help` or `--version`, else 2 after one
/// line naming the problem (clap's first line, without its usage and tips).
fn parse_command_line() -> Result<Cli, ExitCode> {
    match Cli::try_parse() {
        Ok(cli) => Ok(cli),
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            Err(ExitCode::SUCCESS)
        }
        Err(e) => Err(bad_input(&telemetry::one_line_with_range(&e, flag_range))),
    }
}

/// The robot's end of the iceoryx2 services: a [`RobotLink`] over shared memory.
struct IpcRobotLink {
    sensations: Subscriber<ipc::Service, Sensation, ()>,
    commands: Publisher<ipc::Service, Command, ()>,
    command_ready: Notifier<ipc::Service>,
    team: Publisher<ipc::Service, [u8], ()>,
    team_inbox: Subscriber<ipc::Service, [u8], ()>,
    /// Stamped into every command.
    secret: RobotSecret,
    /// The newest sensation taken: its tick, its stamp and when it was taken.
    taken: Option<(u64, u64, profile::Receipt)>,
    /// Lossy links' sensation half, if asked for.
    faults: Option<SensationFaults>,
    /// `--profile-by-turns`: the ticks of a turn.
    profile_turns: Option<u64>,
    id: usize,
}

impl RobotLink for IpcRobotLink {
    type Error = IpcError;

    fn newest_sensation(&mut self) -> Result<Option<Sensation>, IpcError> {
        // Only the newest sample is copied out of shared memory, once it is taken: its
        // flight ends at its receipt, as the raw floor's does.
        let mut newest_sample = None;
        while let Some(sample) = self
            .sensations
            .receive()
            .map_err(|e| ipc_error("receive sensation")(&e))?
        {
            newest_sample = Some(sample);
        }
        let stamp = newest_sample.as_ref().map(|sample| sample.payload().stamp);
        if let Some(stamp) = stamp {
            if let Some(every) = self.profile_turns {
                profile::follow_turn(stamp.tick, every);
            }
            self.taken = Some((stamp.tick, stamp.monotonic_ns, profile::receipt()));
        }
        let newest = newest_sample.map(|sample| *sample.payload());
        Ok(match (&mut self.faults, newest) {
            (Some(faults), Some(sensation)) => Some(faults.apply(self.id, sensation).sensation),
            (_, newest) => newest,
        })
    }

    fn team_messages(&mut self) -> Result<Vec<Result<TeamMessage, String>>, IpcError> {
        let mut messages = Vec::new();
        while let Some(sample) = self
            .team_inbox
            .receive()
            .map_err(|e| ipc_error("receive team message")(&e))?
        {
            messages.push(TeamMessage::decode(sample.payload()).map_err(|r| r.to_string()));
        }
        Ok(messages)
    }

    fn send_command(&mut self, mut command: Command) -> Result<(), IpcError> {
        let _span = profile::span("send");
        command.stamp.monotonic_ns = clock::monotonic_ns();
        command.pid = std::process::id();
        command.secret = self.secret;
        self.commands
            .send_copy(command)
            .map_err(|e| ipc_error("send command")(&e))?;
        self.command_ready
            .notify()
            .map_err(|e| ipc_error("notify the world")(&e))?;
        Ok(())
    }

    fn send_team(&mut self, message: &TeamMessage) -> Result<(), IpcError> {
        services::publish_team(&self.team, message)
    }
}

fn open_link(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
    id: usize,
    secret: RobotSecret,
    faults: Option<LinkFaults>,
    profile_turns: Option<u64>,
) -> Result<IpcRobotLink, IpcError> {
    Ok(IpcRobotLink {
        profile_turns,
        secret,
        taken: None,
        faults: faults.map(SensationFaults::new),
        id,
        sensations: services::sensation_service(node, namespace)?
            .subscriber_builder()
            .create()
            .map_err(|e| ipc_error("subscribe to sensation")(&e))?,
        commands: services::command_service(node, namespace, id)?
            .publisher_builder()
            .create()
            .map_err(|e| {
                ipc_error(format!(
                    "create robot {id}'s command publisher (is robot {id} already running?)"
                ))(&e)
            })?,
        command_ready: services::command_event(node, namespace)?
            .notifier_builder()
            .create()
            .map_err(|e| ipc_error("create command notifier")(&e))?,
        team: services::team_publisher(node, namespace, &format!("robot {id}"))?,
        team_inbox: services::team_service(node, namespace)?
            .subscriber_builder()
            .create()
            .map_err(|e| ipc_error("subscribe to the team channel")(&e))?,
    })
}

fn run(
    cli: &Cli,
    namespace: &Namespace,
    policy: Box<dyn Policy>,
    secret: RobotSecret,
    faults: Option<LinkFaults>,
) -> Result<Exit, IpcError> {
    let id = cli.id;
    let node = services::node(namespace, &namespace.robot_node(id))?;
    // iceoryx2's SIGINT/SIGTERM handler, in place before the first signal.
    if services::termination_requested(&node) {
        return Ok(Exit::Terminated);
    }
    let mut link = open_link(&node, namespace, id, secret, faults, cli.profile_by_turns)?;
    let wake = services::sensation_event(&node, namespace)?
        .listener_builder()
        .create()
        .map_err(|e| ipc_error("create sensation listener")(&e))?;
    info!(robot = id, namespace = %namespace, policy = policy.name(), "robot-agent up");

    let mut agent = Agent::new(id, policy);
    let mut last_heard = Instant::now();
    let spin = Duration::from_micros(cli.spin_us);
    loop {
        // A robot that sleeps is woken through the scheduler: on a machine with fewer
        // cores than processes that trip is most of a lockstep tick.
        let terminated =
            services::wait_for_sensation(&node, &wake, &link.sensations, spin, WAKE_CHECK)?;
        if terminated {
            info!(robot = id, "terminated by signal");
            return Ok(Exit::Terminated);
        }
        let turn = agent.turn(&mut link).map_err(|e| match e {
            TurnError::Link(e) => e,
            other => IpcError {
                what: "--id".into(),
                detail: other.to_string(),
            },
        })?;
        match turn {
            Turn::Quiet if last_heard.elapsed().as_secs_f64() > cli.world_timeout_s => {
                warn!(
                    robot = id,
                    "no sensation for {} s; giving up", cli.world_timeout_s
                );
                return Ok(Exit::WorldSilent);
            }
            Turn::Quiet => {}
            Turn::Answered { tick } => {
                last_heard = Instant::now();
                // The flight of the sensation answered: once per tick, not per re-send.
                if let Some((taken_tick, stamp_ns, taken)) = link.taken {
                    if taken_tick == tick {
                        profile::flight_to("sensation", stamp_ns, taken);
                    }
                }
            }
            Turn::AskedToRejoin { .. } | Turn::AlreadyAnswered | Turn::Rejected(_) => {
                last_heard = Instant::now()
            }
            Turn::Leave(Leave::EpisodeOver) => return Ok(Exit::EpisodeOver),
            Turn::Leave(Leave::DeclaredDead) => return Ok(Exit::DeclaredDead),
        }
    }
}
