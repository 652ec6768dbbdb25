//! A read-only watcher of a team's sensation (and, if asked, its team channel), for
//! tools outside the team (fault injection, viewers): it subscribes as a robot would
//! and never publishes, so the world does not wait for it and the team does not see it.
//! Both services overwrite a slow subscriber's oldest samples (safe overflow): a
//! watcher that falls behind misses samples, and nobody waits for it.

use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

use super::{ipc_error, node, sensation_service, team_service, IpcError};
use crate::messages::Sensation;
use crate::names::Namespace;
use crate::team::TeamMessage;

pub struct Watcher {
    // Field order matters: the ports drop before their node.
    sensations: Subscriber<ipc::Service, Sensation, ()>,
    team: Option<Subscriber<ipc::Service, [u8], ()>>,
    node: Node<ipc::Service>,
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
            team: None,
            node,
        })
    }

    /// Also hears the team channel, from now on ([`Self::team_messages`]).
    pub fn hearing_team(mut self, namespace: &Namespace) -> Result<Self, IpcError> {
        let team = team_service(&self.node, namespace)?
            .subscriber_builder()
            .create()
            .map_err(|e| ipc_error("subscribe to the team channel")(&e))?;
        self.team = Some(team);
        Ok(self)
    }

    /// The team messages heard since the last look (none unless hearing the team), or
    /// why one could not be decoded.
    pub fn team_messages(&self) -> Result<Vec<Result<TeamMessage, String>>, IpcError> {
        let mut messages = Vec::new();
        let Some(team) = &self.team else {
            return Ok(messages);
        };
        while let Some(sample) = team
            .receive()
            .map_err(|e| ipc_error("receive a team message")(&e))?
        {
            messages.push(TeamMessage::decode(sample.payload()).map_err(|r| r.to_string()));
        }
        Ok(messages)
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
