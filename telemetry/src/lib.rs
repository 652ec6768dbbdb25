//! The one tracing set-up of every thinkalike binary (world-server, robot-agent,
//! forage-lab): the filter comes from `THINKALIKE_LOG` (an `EnvFilter` directive such as
//! `debug` or `info,iceoryx2=warn`), else from the binary's own default, and events are
//! written to stderr, so that stdout stays free for the binaries' output (the
//! world-server's JSON summary).
//!
//! Later, latency profiling (the messages' `CLOCK_MONOTONIC` stamps) lands here.

use tracing_subscriber::EnvFilter;

/// The environment variable holding the filter directive of every binary.
pub const ENV_VAR: &str = "THINKALIKE_LOG";

/// Installs the global tracing subscriber: the filter of `THINKALIKE_LOG`, else
/// `default_filter`, formatted to stderr. Call it once, early in `main`; it panics if a
/// global subscriber is already set.
pub fn init(default_filter: &str) {
    let filter =
        EnvFilter::try_from_env(ENV_VAR).unwrap_or_else(|_| EnvFilter::new(default_filter));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}
