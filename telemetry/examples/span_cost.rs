//! What a profile span costs: a tracing span (target "profile") and a `profile::span`
//! guard, with profiling off and on (`cargo run --release -p telemetry --example
//! span_cost [on]`). Wall-clock means over 200 000 spans of each kind (all kept for the
//! trace), on a quiet machine.

use std::time::Instant;

use telemetry::profile::{self, Process, Profile};

fn per_span_ns(mut make: impl FnMut()) -> f64 {
    let n = 200_000;
    let started = Instant::now();
    for _ in 0..n {
        make();
    }
    started.elapsed().as_nanos() as f64 / n as f64
}

fn main() {
    let on = std::env::args().nth(1).as_deref() == Some("on");
    let dir = std::env::temp_dir().join(format!("span-cost-{}", std::process::id()));
    let profile = on.then(|| Profile::new(&dir, Process::World).expect("a temporary directory"));
    let guard = telemetry::init_profiled("info", profile);
    let tracing_ns = per_span_ns(|| {
        let _span = tracing::trace_span!(target: "profile", "tracing").entered();
    });
    let guard_ns = per_span_ns(|| {
        let _span = profile::span("guard");
    });
    let flight_ns = per_span_ns(|| profile::flight_to("flight", 1, profile::receipt()));
    println!(
        "profiling {}: tracing span {tracing_ns:.1} ns, profile::span {guard_ns:.1} ns, \
         flight with its receipt {flight_ns:.1} ns (span clock: {})",
        if on { "on" } else { "off" },
        if profile::reads_counter() {
            "time-stamp counter"
        } else {
            "CLOCK_MONOTONIC"
        }
    );
    drop(guard);
    let _ = std::fs::remove_dir_all(&dir);
}
