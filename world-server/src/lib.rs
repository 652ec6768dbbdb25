//! The world of thinkalike: the foraging field and its rules, as a pure library.
//!
//! [`scenario`] loads an arena; [`rules`] decides what robots may do; [`physics`] moves
//! bodies with rapier2d; [`world`] ties them into one deterministic tick function from
//! commands to sensation; [`liveness`] decides which robots are dead; [`summary`] is the
//! episode's report, and [`team_record`] what it keeps of the team channel. [`referee`]
//! runs an episode on them: it admits commands and team messages, steps the world and
//! writes the summary; [`snapshot`] turns a referee into bytes and back, so that a
//! restarted world-server resumes; [`recording`] and [`journal`] record an episode
//! (`protocol::recording`). The world-server binary is a thin IPC shell around a referee, and
//! the experiments drive the same referee in-process.

pub mod journal;
pub mod liveness;
pub mod physics;
pub mod recording;
pub mod referee;
pub mod rules;
pub mod scenario;
pub mod snapshot;
pub mod summary;
pub mod team_record;
pub mod world;
