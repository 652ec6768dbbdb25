//! The robot side of thinkalike, as a pure library.
//!
//! A [`policy::Policy`] turns each sensation into the robot's command. Policies plan in
//! [`task`]s (go to, pick, carry to the deposit, drop, sweep along a path, switch role),
//! which [`task::step`] turns into motor commands with the [`motion`] controller
//! (arrival and right of way). [`hybrid_q`] is the paper's brain (the default policy),
//! [`greedy`] the baseline.
//! The robot-agent binary is a thin iceoryx2 shell around this library, and the
//! experiments run the same policies in-process.

#[cfg(test)]
mod fixtures;
pub mod greedy;
pub mod hybrid_q;
pub mod motion;
pub mod policy;
pub mod task;
