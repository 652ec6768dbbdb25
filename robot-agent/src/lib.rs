//! The robot side of thinkalike, as a pure library.
//!
//! A [`policy::Policy`] turns each sensation into the robot's command. Policies plan in
//! [`task`]s (go to, pick, carry to the deposit, drop, sweep along a path, switch role),
//! which [`task::step`] turns into motor commands with the [`motion`] controller
//! (arrival and right of way). [`hybrid_q`] is the paper's brain (the default policy),
//! [`greedy`] the think-alike baseline, [`cbba`] the talk-alike one (the Consensus-Based
//! Bundle Algorithm: robots bid for objects over the team channel); [`registry`] builds
//! them by name.
//! [`agent`] is one robot's turn over any transport (read the team channel and the
//! newest sensation, answer once per tick, announce the plan digest). The robot-agent
//! binary is a thin iceoryx2 shell around it, and the experiments run the same agents
//! in-process over the in-memory transport; [`cli`] is its command line, which a
//! replay reads back from a recording.

pub mod agent;
pub mod cbba;
pub mod cli;
pub mod consensus;
#[cfg(test)]
mod fixtures;
pub mod greedy;
pub mod hybrid_q;
pub mod motion;
pub mod noise_flags;
pub mod policy;
pub mod registry;
pub mod settling;
pub mod task;
