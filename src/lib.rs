//! thinkalike: cooperative multi-robot reinforcement learning in hybrid state space.
//!
//! The system lives in the workspace crates: `geometry` (the shared plane geometry),
//! `protocol` (the contract between processes),
//! `world-server` (the field and its rules), `robot-agent` (one robot per process),
//! `brain` (the paper's decision framework), `forage-lab` (experiments) and `telemetry`
//! (the binaries' tracing set-up).
//!
//! This root package is the harness of the multi-process integration tests (`tests/`):
//! [`harness`] runs real teams (through `forage_lab::launcher`) and reads their
//! summaries; [`observer`] watches a running team's sensation and injects commands.

pub mod harness;
pub mod observer;
