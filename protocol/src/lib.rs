//! The contract between thinkalike's processes.
//!
//! Everything that crosses a process boundary is defined, bounded and validated here:
//! service names ([`names`]), capacity limits ([`limits`]), the bounds every input is
//! checked against ([`bounds`]), the fixed-layout hot-path
//! messages ([`messages`]), their validation ([`validate`]), the serde/bincode encoding
//! of variable-sized data ([`codec`]), the team channel ([`team`]), the shared monotonic
//! clock ([`clock`]), the plan and state digest ([`digest`]), the transport abstraction
//! with its in-memory implementation ([`transport`]) and, with the default `ipc` feature,
//! the iceoryx2 service settings and a namespace's iceoryx2 files (`ipc`).
//!
//! Processes never build iceoryx2 services or parse messages themselves; they call this
//! crate so that both ends of every channel agree by construction. Pure users of the
//! contract (the brain) depend on it with `default-features = false` and do not build
//! iceoryx2; the messages then lack only their `ZeroCopySend` impls.

pub mod bounds;
pub mod clock;
pub mod codec;
pub mod digest;
pub mod faults;
#[cfg(feature = "ipc")]
pub mod ipc;
pub mod limits;
pub mod messages;
pub mod names;
pub mod recording;
pub mod supervision;
pub mod team;
pub mod transport;
pub mod validate;

pub use messages::{
    Action, Capability, Command, EpisodeStatus, ObjectState, ObjectView, RobotView, Role,
    Sensation, Stamp, WorldInfo,
};
pub use names::Namespace;
