//! Capacity limits of the fixed-layout messages.
//!
//! The hot-path messages are `#[repr(C)]` arrays of fixed size, so that they can be sent
//! zero-copy through shared memory. These constants bound every arena: a scenario with
//! more robots or objects is rejected when it is loaded, not when a message overflows.

/// Most robots in one team (one robot-agent process each).
pub const MAX_ROBOTS: usize = 32;
/// Most objects in one arena, deposited ones included.
pub const MAX_OBJECTS: usize = 256;
/// Most objects a single pick may name (the P2 role's capacity).
pub const MAX_PICK: usize = 2;
/// Longest namespace, in bytes.
pub const MAX_NAMESPACE_LEN: usize = 48;
/// Largest encoded team message, in bytes.
pub const MAX_TEAM_MESSAGE_BYTES: usize = 256;
