//! Capacity limits of the fixed-layout messages.
//!
//! The hot-path messages are `#[repr(C)]` arrays of fixed size, so that they can be sent
//! zero-copy through shared memory. These constants bound every arena: a scenario with
//! more robots or objects is rejected when it is loaded, not when a message overflows.

/// Most robots in one team (one robot-agent process each).
pub const MAX_ROBOTS: usize = 32;
/// Most objects in one arena, deposited ones included. A [`crate::Sensation`] holds them
/// all: 12 bytes an object, 13 408 bytes for the whole message at this limit (4 192 at
/// the earlier 256).
pub const MAX_OBJECTS: usize = 1024;
/// Most objects a single pick may name (the P2 role's capacity).
pub const MAX_PICK: usize = 2;
/// Longest namespace, in bytes.
pub const MAX_NAMESPACE_LEN: usize = 48;
/// Largest encoded team message, in bytes: a lead robot's view or a CBBA round of a
/// full arena fits with room to spare (a view: 4 bytes per object and 7 per robot, about
/// 4.5 kB for 1024 objects and 32 robots; a round: about 5 bytes per object and up to 9
/// per robot, about 5.5 kB). Publishers start at
/// [`TEAM_MESSAGE_BYTES_USUAL`] and grow their shared memory only if they send more.
pub const MAX_TEAM_MESSAGE_BYTES: usize = 16 * 1024;
/// What a team message usually weighs at most: hellos, digests, goal switches.
pub const TEAM_MESSAGE_BYTES_USUAL: usize = 256;
