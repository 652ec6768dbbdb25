//! The think-alike brain: the decision framework of Sun, Mao, Kralik and Ray (sections
//! III–IV, Table I), as a pure, deterministic library with no IO and no clocks.
//!
//! Built so far:
//! - [`schedule`]: Progressive Reschedule's task allocation — Least Workload (LPT), Brute
//!   Force with symmetry pruning, and an exact branch-and-bound allocator.
//! - [`exact`]: the exact reference — exhaustive search of the planning model for small
//!   instances, to measure the Q-learning gap.
//! - [`hybrid_state`]: the hybrid state s̃ = [o, e] of eq. 5, with a compact key.
//! - [`model`]: EX and RS at the planning stage — the team model pseudo-actions run in,
//!   and rewards as the negative increase of the team objective.
//! - [`q_learning`]: DP — tabular Q-learning (eq. 1–4) with Boltzmann exploration under a
//!   learning budget, anytime.
//! - [`plan`]: one pass of Table I — learn, then Progressive Reschedule of π* into
//!   per-robot task lists, with the predicted completion time and the plan digest.
//! - [`perception`]: Neural Perception (eq. 7–8) — a competitive-learning network that
//!   groups object positions into entities, with k-means for comparison.

pub mod exact;
pub mod hybrid_state;
pub mod model;
pub mod perception;
pub mod plan;
pub mod q_learning;
pub mod schedule;
