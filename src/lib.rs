//! thinkalike: cooperative multi-robot reinforcement learning in hybrid state space.
//!
//! This root package holds the multi-process integration tests (`tests/`). The system
//! itself lives in the workspace crates: `protocol` (the contract between processes),
//! `world-server` (the field and its rules), `robot-agent` (one robot per process),
//! `brain` (the paper's decision framework) and `forage-lab` (experiments).
