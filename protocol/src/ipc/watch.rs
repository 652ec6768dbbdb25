//! A read-only watcher of a team's sensation, for tools outside the team (fault
//! injection, viewers): it subscribes as a robot would and never publishes, so the
//! world does not wait for it and the team does not see it.

use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

use super::{ipc_error, node, sensation_service, IpcError};
use crate::messages::Sensation;
use crate::names::Namespace;

pub struct Watcher {
    // Field order matters: the port drops before its node.
    sensations: Subscriber<ipc::Service, Sensation, ()>,
    _node: Node<ipc::Service>,
}

impl Watcher {
    /// Watches `namespace`'s sensation as node `name` (unique in the namespace).
    pub fn new(namespace: &Namespace, name: &str) -> Result<Self, IpcError> {
        let node = node(namespace, &format!("{namespace}/{name}"))?;
        let sensations = sensation_service(&node, namespace)?
            .subscriber_builder()
            .create()
            .map_err(|e| ipc_error("subscribe to the sensation")(&e))?;
        Ok(Self {
            sensations,
            _node: node,
        })
    }

    /// The newest sensation since the last look, if any.
    pub fn newest(&self) -> Result<Option<Sensation>, IpcError> {
        let mut newest = None;
        while let Some(sample) = self
            .sensations
            .receive()
            .map_err(|e| ipc_error("receive the sensation")(&e))?
        {
            newest = Some(*sample.payload());
        }
        Ok(newest)
    }
}
