//! The iceoryx2 services of a team, with the settings both ends must agree on.
//!
//! Every service is opened with `open_or_create` and identical settings from here, so
//! processes may start in any order.
//!
//! | service                    | pattern                 | publishers | notes                      |
//! |----------------------------|-------------------------|------------|----------------------------|
//! | `NS/sensation`             | pub-sub `Sensation`     | 1 (world)  | history 1: late joiners see the last tick |
//! | `NS/sensation-ready`       | event                   | world      | wakes the robots           |
//! | `NS/robot/K/command`       | pub-sub `Command`       | 1 (robot K)| one service per robot      |
//! | `NS/command-ready`         | event                   | robots     | wakes the world            |
//! | `NS/team`                  | pub-sub `[u8]` slice    | robots     | bincode `TeamMessage`s     |

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, FileName, NodeBuilder, NodeName, SemanticString, ServiceName};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::limits::{MAX_ROBOTS, MAX_TEAM_MESSAGE_BYTES};
use crate::messages::{Command, Sensation};
use crate::names::Namespace;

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

pub fn command_service(
    node: &Node<ipc::Service>,
    namespace: &Namespace,
    robot: usize,
) -> Result<CommandService, IpcError> {
    let name = namespace.command_service(robot);
    node.service_builder(&service_name(&name)?)
        .publish_subscribe::<Command>()
        .max_publishers(1)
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
        .max_publishers(MAX_ROBOTS + 1)
        .max_subscribers(MAX_ROBOTS + 2)
        .max_nodes(MAX_NODES)
        .history_size(0)
        .subscriber_max_buffer_size(MAX_ROBOTS * 2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| ipc_error(format!("open service {name}"))(&e))
}

/// The largest slice a team publisher must be able to loan.
pub const TEAM_SLICE_LEN: usize = MAX_TEAM_MESSAGE_BYTES;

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
