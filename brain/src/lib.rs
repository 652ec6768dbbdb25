//! The think-alike brain: the decision framework of Sun, Mao, Kralik and Ray (sections
//! III–IV, Table I), as a pure, deterministic library with no IO and no clocks.
//!
//! The modules, in the order of the framework's cycle:
//! - [`sensation`]: ES — the sensation as the robot's view, with optional, seeded
//!   perception noise.
//! - [`object_memory`]: object permanence, so that a missed detection is not an object
//!   gone.
//! - [`tracking`]: perception that holds still under noise — every object tracked by id
//!   and its position filtered over time, roles held against misreads (the `filter` and
//!   `leader` consensus modes).
//! - [`perception`]: NP (eq. 7–8) — a competitive-learning network groups object
//!   positions into entities; k-means for comparison.
//! - [`hybrid_state`]: the hybrid state s̃ = [o, e] of eq. 5, with a compact key.
//! - [`model`]: EX and RS at the planning stage — the team model pseudo-actions run in,
//!   and rewards as the negative increase of the team objective.
//! - [`action_space`]: the pseudo-actions possible in a state of the model, in their
//!   fixed order.
//! - [`plan_geometry`]: what follows from the model's fixed entity positions (sweep
//!   targets, drop trips, the ways from drop points), computed once per plan.
//! - [`q_table`]: DP's Q table, Q(s, a) and the visit counts, looked up without
//!   allocating.
//! - [`boltzmann`]: DP's exploration — Boltzmann probabilities and the draw of an action.
//! - [`q_learning`]: DP — tabular Q-learning (eq. 1–4) with Boltzmann exploration under a
//!   learning budget, anytime.
//! - [`learning_model`]: the team model as DP's environment, rewards scaled.
//! - [`regions`]: planning at scale — beyond the paper's sizes, the field split into
//!   regions that are learned one after another (by [`plan`] twice, with sweeps and
//!   without).
//! - [`schedule`]: Progressive Reschedule's allocators — Least Workload (LPT), Brute Force
//!   with symmetry pruning, and an exact allocator.
//! - [`number_partition`]: the exact allocator's solver — optimal multi-way number
//!   partitioning by sequential partitioning with iterative weakening.
//! - [`plan`]: one pass of Table I — learn, then reschedule π* into per-robot task lists,
//!   with the predicted completion time and the plan digest; beyond the paper's sizes two
//!   passes, with sweeps and without, and the better plan kept.
//! - [`relearn`]: the inconsistencies between perceptions that raise the re-learning flag.
//! - [`exact`]: the exact reference — exhaustive search of the planning model for small
//!   instances, to measure the Q-learning gap.
//! - [`pipeline`]: ES → NP → DP in one call.

pub mod action_space;
pub mod boltzmann;
pub mod exact;
pub mod hybrid_state;
pub mod learning_model;
pub mod model;
pub mod number_partition;
pub mod object_memory;
pub mod perception;
pub mod pipeline;
pub mod plan;
pub mod plan_geometry;
pub mod q_learning;
pub mod q_table;
pub mod regions;
pub mod relearn;
pub mod schedule;
pub mod sensation;
pub mod tracking;
