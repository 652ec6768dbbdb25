//! The iceoryx2 services of a team, with the settings both ends must agree on.
//!
//! Every service is opened with `open_or_create` and identical settings from here, so
//! processes may start in any order.
//!
//! | service                    | pattern                 | publishers | notes                      |
//! |----------------------------|-------------------------|------------|----------------------------|
//! | `NS/sensation`             | pub-sub `Sensation`     | 1 (world)  | history 1: late joiners see the last tick |
//! | `NS/sensation-ready`       | event                   | world      | wakes the robots           |
//! | `NS/robot/K/command`       | pub-sub `Command`       | robot K (at most 4) | one service per robot; robot K told apart by its secret |
//! | `NS/command-ready`         | event                   | robots     | wakes the world            |
//! | `NS/team`                  | pub-sub `[u8]` slice    | robots, world | bincode `TeamMessage`s  |
//!
//! [`floor`] exchanges a Sensation and a Command over these very services with nothing in
//! between: the floor a tick's latency is measured against.
//!
//! [`namespace_files`] and [`remove_namespace_files`] are the one place that knows where a
//! namespace's iceoryx2 files are on the host; launchers call them once every process of
//! the namespace has ended.

pub mod floor;
pub mod watch;

use std::ffi::OsStr;
use std::io;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeWaitFailure};
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{
    ipc, AllocationStrategy, CallbackProgression, FileName, NodeBuilder, NodeName, SemanticString,
    ServiceName,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::clock;
use crate::limits::{MAX_ROBOTS, TEAM_MESSAGE_BYTES_USUAL};
use crate::messages::{Command, Sensation};
use crate::names::Namespace;
use crate::team::TeamMessage;

/// An iceoryx2 failure, with what was being attempted.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {detail}")]
pub struct IpcError {
    pub what: String,
    pub detail: String,
}

/// Wraps any iceoryx2 error with the action that failed.
pub fn ipc_error(what: impl Into<String>) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError {
    let what = what.into();
    move |detail| IpcError {
        what,
        detail: format!("{detail:?}"),
    }
}

pub type SensationService = publish_subscribe::PortFactory<ipc::Service, Sensation, ()>;
pub type CommandService = publish_subscribe::PortFactory<ipc::Service, Command, ()>;
pub type TeamService = publish_subscribe::PortFactory<ipc::Service, [u8], ()>;
pub type EventService = event::PortFactory<ipc::Service>;

/// How long, by default, a lockstep world looks for its robots' commands, and a robot for
/// the next sensation, before sleeping until an event wakes it (their `--spin-us`), µs.
/// On a machine with fewer cores than processes, a wake-up through the scheduler is most
/// of a lockstep tick: looking first (and yielding the core between looks) more than
/// doubles the ticks per second (docs/PERFORMANCE.md).
pub const DEFAULT_SPIN_US: u64 = 1_000;

/// `--spin-us`: up to a tenth of a second.
pub const SPIN_US: std::ops::RangeInclusive<u64> = 0..=100_000;

/// Looks for `ready()` for up to `spin`, yielding the core between looks; whether it came.
/// What a lockstep world and a robot do before they sleep (`--spin-us`).
pub fn spin_until(spin: Duration, mut ready: impl FnMut() -> bool) -> bool {
    if spin.is_zero() {
        return false;
    }
    let until = Instant::now() + spin;
    while Instant::now() < until {
        if ready() {
            return true;
        }
        std::thread::yield_now();
    }
    false
}

/// The shortest wait on an event: the socket underneath takes its timeout in whole
/// microseconds, and a zero timeout means none at all, so a wait with less time left
/// only looks.
pub const SHORTEST_WAIT: Duration = Duration::from_millis(1);

/// How a robot waits for the next sensation (and the raw floor's echo, which stands where
/// a robot does): it looks for a sample for up to `spin` ([`spin_until`]), else drains
/// the wake-ups of the sensation event `wake` and sleeps on it (`Listener::timed_wait`)
/// until a sample is there or `timeout` is over. Returns true when a SIGINT or SIGTERM
/// that iceoryx2 caught ([`termination_requested`]) asks the process to end: it looks
/// before every sleep, as a WaitSet did, and a signal that comes during the sleep
/// interrupts it (any signal does, a SIGCONT after a SIGSTOP say; only those two end it).
/// A process that waits here calls [`termination_requested`] once as it starts, so that
/// iceoryx2's handler is in place before the first signal.
///
/// A robot that found its sample by looking leaves the wake-up undrained, on purpose:
/// iceoryx2 sends an event's datagram only to a listener that has drained the last one
/// (`iceoryx2_cal::event::common`), so the world's next notification is an atomic in
/// shared memory instead of a `sendto`, and the robot's look is not a `recvfrom`.
///
/// It sleeps with `timed_wait`, not on a WaitSet, because `timed_wait` looks at the
/// listener's state before its socket. iceoryx2 marks a listener idle before it reads the
/// socket, so a late notification (for a sample already taken) that lands inside a drain
/// can leave the listener marked notified with an empty socket: every later notification
/// then skips its datagram, and a WaitSet, which waits on the socket alone, would sleep
/// through them all. `timed_wait` returns at once on such a mark and clears it; the loop
/// then looks, and waits again for what is left of `timeout`.
pub fn wait_for_sensation(
    node: &Node<ipc::Service>,
    wake: &Listener<ipc::Service>,
    sensations: &Subscriber<ipc::Service, Sensation, ()>,
    spin: Duration,
    timeout: Duration,
) -> Result<bool, IpcError> {
    let has_samples = || sensations.has_samples().unwrap_or(true);
    if spin_until(spin, has_samples) {
        return Ok(false);
    }
    // The wake-ups of the ticks found by looking: drained, or the first wait returns at
    // once for them.
    let _ = wake.try_wait(|_| {});
    let until = Instant::now() + timeout;
    loop {
        if has_samples() {
            return Ok(false);
        }
        if termination_requested(node) {
            return Ok(true);
        }
        let left = until.saturating_duration_since(Instant::now());
        if left < SHORTEST_WAIT {
            return Ok(false);
        }
        match wake.timed_wait(|_| {}, left) {
            // A signal: the loop looks whether it asks to end.
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(ipc_error("wait for the sensation")(&e)),
        }
    }
}

/// Whether a SIGINT or SIGTERM asked this process to end since the last call. iceoryx2
/// installs its handler for them on the first call (`Node::wait`), which takes the
/// signal it records: a process that asks should ask from one place.
pub fn termination_requested(node: &Node<ipc::Service>) -> bool {
    matches!(
        node.wait(Duration::ZERO),
        Err(NodeWaitFailure::TerminationRequest)
    )
}

/// Every process of the team, plus room for observers.
const MAX_NODES: usize = MAX_ROBOTS + 4;

/// The iceoryx2 configuration of a namespace: its own file prefix isolates the team.
///
/// Automatic dead-node cleanup is off: by default every node created or dropped anywhere
/// in the namespace would sweep away a dead robot's node before the world-server could
/// see it die, and a sweep racing a starting node can remove that node's fresh resources.
/// The world-server alone looks for dead nodes, attributes each death to its robot and
/// cleans up after it.
pub fn config(namespace: &Namespace) -> Result<Config, IpcError> {
    let mut config = Config::default();
    config.global.prefix = FileName::new(namespace.file_prefix().as_bytes())
        .map_err(|e| ipc_error("namespace file prefix")(&e))?;
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    Ok(config)
}

/// Creates this process's node, named `name`, in `namespace`.
pub fn node(namespace: &Namespace, name: &str) -> Result<Node<ipc::Service>, IpcError> {
    let node_name = NodeName::new(name).map_err(|e| ipc_error(format!("node name {name}"))(&e))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config(namespace)?)
        .create::<ipc::Service>()
        .map_err(|e| ipc_error(format!("create node {name}"))(&e))
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| ipc_error(format!("service name {name}"))(&e))
}

pub fn sensation_service(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
) -> Result<SensationService, IpcError> {
    let name = namespace.sensation_service();
    node.service_builder(&service_name(&name)?)
        .publish_subscribe::<Sensation>()
        .max_publishers(1)
        .max_subscribers(MAX_ROBOTS + 2)
        .max_nodes(MAX_NODES)
        .history_size(1)
        .subscriber_max_buffer_size(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| ipc_error(format!("open service {name}"))(&e))
}

/// Publishers a robot's command service admits. Robot K is told apart by its secret, not
/// by being first: with one publisher only, a process that opened robot K's service
/// first would lock robot K out. More than one lets robot K in beside a stray or hostile
/// publisher, whose commands the world refuses; a process that opens all of them can
/// still lock robot K out (see docs/ARCHITECTURE.md, Identity).
pub const COMMAND_PUBLISHERS: usize = 4;

pub fn command_service(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
    robot: usize,
) -> Result<CommandService, IpcError> {
    let name = namespace.command_service(robot);
    node.service_builder(&service_name(&name)?)
        .publish_subscribe::<Command>()
        .max_publishers(COMMAND_PUBLISHERS)
        .max_subscribers(2)
        .max_nodes(MAX_NODES)
        .history_size(0)
        .subscriber_max_buffer_size(4)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| ipc_error(format!("open service {name}"))(&e))
}

pub fn team_service(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
) -> Result<TeamService, IpcError> {
    let name = namespace.team_service();
    node.service_builder(&service_name(&name)?)
        .publish_subscribe::<[u8]>()
        // Every robot, the world (its goal switches) and an observer.
        .max_publishers(MAX_ROBOTS + 2)
        .max_subscribers(MAX_ROBOTS + 2)
        .max_nodes(MAX_NODES)
        .history_size(0)
        .subscriber_max_buffer_size(MAX_ROBOTS * 2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| ipc_error(format!("open service {name}"))(&e))
}

/// Publishes `message` on the team channel through `publisher`, stamped with the send
/// time and encoded by the codec, as every sender (robots, the world) must.
pub fn publish_team(
    publisher: &Publisher<ipc::Service, [u8], ()>,
    message: &TeamMessage,
) -> Result<(), IpcError> {
    let mut message = message.clone();
    message.stamp.monotonic_ns = clock::monotonic_ns();
    let bytes = message
        .encode()
        .map_err(|e| ipc_error("encode team message")(&e))?;
    let sample = publisher
        .loan_slice_uninit(bytes.len())
        .map_err(|e| ipc_error("loan team sample")(&e))?;
    sample
        .write_from_slice(&bytes)
        .send()
        .map_err(|e| ipc_error("send team message")(&e))?;
    Ok(())
}

/// A team publisher in `node`, for `who` (named in an error): its shared memory starts
/// at the size of the usual message and doubles when a larger one is loaned (a lead
/// robot's view, a CBBA round), up to [`crate::limits::MAX_TEAM_MESSAGE_BYTES`].
pub fn team_publisher(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
    who: &str,
) -> Result<Publisher<ipc::Service, [u8], ()>, IpcError> {
    team_service(node, namespace)?
        .publisher_builder()
        .initial_max_slice_len(TEAM_MESSAGE_BYTES_USUAL)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| ipc_error(format!("create {who}'s team publisher"))(&e))
}

fn event_service(node: &Node<ipc::Service>, name: &str) -> Result<EventService, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(MAX_ROBOTS + 2)
        .max_listeners(MAX_ROBOTS + 2)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| ipc_error(format!("open event {name}"))(&e))
}

pub fn sensation_event(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
) -> Result<EventService, IpcError> {
    event_service(node, &namespace.sensation_event())
}

pub fn command_event(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
) -> Result<EventService, IpcError> {
    event_service(node, &namespace.command_event())
}

/// Every iceoryx2 file of `namespace` on this host: the files whose name starts with the
/// namespace's file prefix (`iox2_NS_`, [`Namespace::file_prefix`]), in
///
/// - the platform's POSIX shared-memory directory (`/dev/shm` on Linux): services' data
///   segments, dynamic configs and connections, the per-namespace management segment.
///   iceoryx2's `Config` has no entry for it (`shm_open` decides), so it comes from
///   iceoryx2's platform settings, `iceoryx2_pal_configuration::SHARED_MEMORY_DIRECTORY`;
/// - and anywhere under the namespace configuration's root path (`/tmp/iceoryx2` by
///   default): the services' static configs in `Global::service_dir()`, node details and
///   monitors in `Global::node_dir()` (one directory per node), event sockets.
///
/// The per-node directories under `node_dir()` are named by node id alone, not by the
/// prefix, so they cannot be told apart from another namespace's: they are not listed,
/// and [`remove_namespace_files`] removes one only once it has emptied it (a node that
/// ends cleanly removes its own). No namespace's prefix starts another's: the
/// prefix ends in `_`, which a namespace cannot hold (`Namespace::new`).
pub fn namespace_files(namespace: &Namespace) -> Vec<PathBuf> {
    // A namespace whose prefix is not a valid file name has no node, hence no file.
    let Ok(config) = config(namespace) else {
        return Vec::new();
    };
    let prefix = OsStr::from_bytes(config.global.prefix.as_bytes());
    let shm_dir = Path::new(OsStr::from_bytes(
        iceoryx2_pal_configuration::SHARED_MEMORY_DIRECTORY,
    ));
    let root = Path::new(OsStr::from_bytes(config.global.root_path().as_bytes()));
    let mut found = Vec::new();
    collect(shm_dir, prefix, false, &mut found);
    collect(root, prefix, true, &mut found);
    found
}

/// The files in `dir` (and, if `recurse`, its subdirectories) whose name starts with
/// `prefix`. A directory that is not there (or not readable) holds none.
fn collect(dir: &Path, prefix: &OsStr, recurse: bool, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            if recurse {
                collect(&path, prefix, recurse, found);
            }
        } else if entry.file_name().as_bytes().starts_with(prefix.as_bytes()) {
            found.push(path);
        }
    }
}

/// Removes every iceoryx2 file of `namespace` ([`namespace_files`]) and returns how many
/// it removed. Call it only once every process of the namespace has ended: it removes
/// what live nodes use. A file that is already gone (removed by its owner meanwhile) is
/// not an error; the first other failure is returned, after trying every file.
pub fn remove_namespace_files(namespace: &Namespace) -> io::Result<usize> {
    let mut removed = 0;
    let mut failure = None;
    let node_dir = config(namespace)
        .map(|config| PathBuf::from(OsStr::from_bytes(config.global.node_dir().as_bytes())));
    for path in namespace_files(namespace) {
        match std::fs::remove_file(&path) {
            Ok(()) => {
                removed += 1;
                remove_emptied_node_directory(&path, node_dir.as_deref().ok());
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => {
                failure.get_or_insert_with(|| {
                    io::Error::new(e.kind(), format!("cannot remove {}: {e}", path.display()))
                });
            }
        }
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(removed),
    }
}

/// Removes the directory of a node whose file `removed` was (`node_dir/<node id>/…`) if
/// nothing is left in it: a node killed before it ended leaves it, and its id names no
/// namespace. A directory that still holds a file is not empty, and stays.
fn remove_emptied_node_directory(removed: &Path, node_dir: Option<&Path>) {
    let Some(parent) = removed.parent() else {
        return;
    };
    if node_dir.is_some_and(|nodes| parent.parent() == Some(nodes)) {
        let _ = std::fs::remove_dir(parent);
    }
}

/// Removes the namespace's iceoryx2 files ([`remove_namespace_files`]) if no node of it is
/// left, and says how many (`None`: a node is still listed, in any state, or listing
/// failed, so the files stay). A process calls it after dropping its own node, so that
/// the last one of a namespace to end leaves nothing behind. A process that starts in the
/// namespace at that very moment could lose its files: launchers start the world first and
/// end it last.
pub fn remove_namespace_files_if_unused(namespace: &Namespace) -> io::Result<Option<usize>> {
    let Ok(config) = config(namespace) else {
        return Ok(None);
    };
    let mut listed = 0usize;
    let listing = Node::<ipc::Service>::list(&config, |_| {
        listed += 1;
        CallbackProgression::Stop
    });
    if listing.is_err() || listed > 0 {
        return Ok(None);
    }
    remove_namespace_files(namespace).map(Some)
}

/// Removes the namespace's files unless a process outside the caller's (a viewer, say)
/// still runs a node there: that process's launcher removes them once it has ended it.
/// Dead nodes (of killed processes) do not count. Returns how many files went, or `None`
/// if a live node kept them.
pub fn remove_namespace_files_unless_alive(namespace: &Namespace) -> io::Result<Option<usize>> {
    if let Ok(config) = config(namespace) {
        let mut alive = false;
        let _ = Node::<ipc::Service>::list(&config, |state| {
            alive = matches!(state, iceoryx2::node::NodeState::Alive(_));
            if alive {
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        if alive {
            return Ok(None);
        }
    }
    remove_namespace_files(namespace).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_namespace_s_files_are_found_and_removed_and_no_other_s() {
        let ns = Namespace::new(&format!("ptest-{}-files", std::process::id())).unwrap();
        let other = Namespace::new(&format!("ptest-{}-other", std::process::id())).unwrap();
        assert!(namespace_files(&ns).is_empty());
        {
            let node = node(&ns, &ns.world_node()).unwrap();
            let _sensation = sensation_service(&node, &ns).unwrap();
            let _event = sensation_event(&node, &ns).unwrap();
            let _other_node = super::node(&other, &other.world_node()).unwrap();
            let files = namespace_files(&ns);
            let prefix = ns.file_prefix();
            assert!(
                files
                    .iter()
                    .any(|f| f.starts_with("/dev/shm") && f.is_file()),
                "shared memory in /dev/shm: {files:?}"
            );
            assert!(
                files.iter().any(|f| f.starts_with("/tmp/iceoryx2")),
                "node and service files under /tmp/iceoryx2: {files:?}"
            );
            assert!(files.iter().all(|f| f
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(&prefix)));
        }
        let removed = remove_namespace_files(&ns).unwrap();
        assert!(removed > 0);
        assert!(namespace_files(&ns).is_empty());
        assert_eq!(remove_namespace_files(&ns).unwrap(), 0);
        remove_namespace_files(&other).unwrap();
        assert!(namespace_files(&other).is_empty());
    }

    #[test]
    fn a_node_that_never_ended_leaves_no_directory_once_its_files_are_removed() {
        let ns = Namespace::new(&format!("ptest-{}-killed", std::process::id())).unwrap();
        // Never dropped: what a SIGKILL leaves, its files and its node's directory.
        std::mem::forget(node(&ns, &ns.world_node()).unwrap());
        let node_dirs: Vec<PathBuf> = namespace_files(&ns)
            .iter()
            .filter_map(|f| f.parent().map(Path::to_path_buf))
            .filter(|d| d.parent().and_then(Path::file_name) == Some(OsStr::new("nodes")))
            .collect();
        assert!(
            !node_dirs.is_empty(),
            "the node's directory holds its files"
        );
        assert!(remove_namespace_files(&ns).unwrap() > 0);
        assert!(namespace_files(&ns).is_empty());
        for dir in &node_dirs {
            assert!(!dir.exists(), "{} is left", dir.display());
        }
    }
}
