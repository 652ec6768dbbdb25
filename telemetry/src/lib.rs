//! How every thinkalike binary (world-server, robot-agent, forage-lab) reports: its one
//! tracing set-up, its command-line errors as one line ([`one_line`]), and the latency
//! profile of a team ([`profile`]).
//!
//! The tracing set-up: the filter comes from `THINKALIKE_LOG` (an `EnvFilter` directive such as
//! `debug` or `info,iceoryx2=warn`), else from the binary's own default, and events are
//! written to stderr, so that stdout stays free for the binaries' output (the
//! world-server's JSON summary). A profiled process ([`init_profiled`]) also records the
//! spans of target [`profile::TARGET`] on its own layer, whatever the log filter says.

mod cli_errors;
pub mod profile;

pub use cli_errors::{one_line, one_line_with_range, range_text};

use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

/// The environment variable holding the filter directive of every binary.
pub const ENV_VAR: &str = "THINKALIKE_LOG";

/// Installs the global tracing subscriber: the filter of `THINKALIKE_LOG`, else
/// `default_filter`, formatted to stderr. Call it once, early in `main`; it panics if a
/// global subscriber is already set.
pub fn init(default_filter: &str) {
    let _unprofiled = init_profiled(default_filter, None);
}

/// As [`init`], and with `Some(profile)` this process is profiled: its profile spans and
/// flights are recorded until the returned guard is finished (or dropped), which writes
/// them to the profile's directory. Without a profile the profile spans stay disabled
/// callsites (one relaxed atomic load each), so profiling costs nothing when off.
pub fn init_profiled(
    default_filter: &str,
    profile: Option<profile::Profile>,
) -> Option<profile::ProfileGuard> {
    let filter =
        EnvFilter::try_from_env(ENV_VAR).unwrap_or_else(|_| EnvFilter::new(default_filter));
    let log = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_filter(filter);
    match profile {
        None => tracing_subscriber::registry().with(log).init(),
        Some(profile) => {
            let (layer, guard) = profile.start();
            tracing_subscriber::registry()
                .with(log)
                .with(layer.with_filter(profile::filter()))
                .init();
            return Some(guard);
        }
    }
    None
}
