//! Cleaning up after dead iceoryx2 nodes of a namespace: at the start (a crashed
//! predecessor's node holds the sensation service's one publisher) and at the end.

use std::time::Duration;

use iceoryx2::node::{Node, NodeCleanupFailure, NodeState, NodeView};
use iceoryx2::prelude::{ipc, CallbackProgression};
use protocol::ipc as services;
use protocol::Namespace;
use tracing::{debug, warn};

/// How long a sweep waits for one dead node's resources.
const CLEANUP_WAIT: Duration = Duration::from_secs(1);

pub(super) fn report_cleanup(result: Result<(), NodeCleanupFailure>) {
    match result {
        Ok(()) => {}
        Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => {
            debug!("dead node already cleaned up")
        }
        Err(e) => warn!("cleaning up a dead node failed: {e:?}"),
    }
}

/// Cleans up every dead node of `namespace` (a crashed process's), or only those named
/// `only`, waiting a moment for each.
pub(super) fn sweep_dead_nodes_of(namespace: &Namespace, only: Option<&str>) {
    let Ok(config) = services::config(namespace) else {
        return;
    };
    let listed = Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(view) = state {
            let named = view
                .details()
                .as_ref()
                .map(|d| d.name().as_str().to_owned());
            if only.is_none() || named.as_deref() == only {
                report_cleanup(view.blocking_remove_stale_resources(CLEANUP_WAIT));
            }
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        warn!("listing nodes failed: {e:?}");
    }
}
