//! The robot side of thinkalike, as a pure library.
//!
//! A [`policy::Policy`] turns each sensation into the robot's command. [`motion`] is the
//! low-level controller (arrival and right of way), [`greedy`] the baseline policy.
//! The robot-agent binary is a thin iceoryx2 shell around this library, and the
//! experiments run the same policies in-process.

pub mod greedy;
pub mod motion;
pub mod policy;
