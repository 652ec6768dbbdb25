//! The monotonic clock every message is stamped with.
//!
//! All processes on one host read `CLOCK_MONOTONIC`, so a timestamp written by the
//! world-server can be compared with one written by a robot-agent: that is what the
//! latency profiling on the roadmap needs.

/// Nanoseconds of `CLOCK_MONOTONIC`, comparable across processes on the same host.
pub fn monotonic_ns() -> u64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) cannot fail");
    (now.tv_sec as u64) * 1_000_000_000 + now.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_ns_counts_nanoseconds_of_the_clock_instant_reads() {
        // std's Instant reads CLOCK_MONOTONIC too: two stamps taken between two Instants
        // lie no farther apart than the Instants, and at least the sleep between them.
        let outer = std::time::Instant::now();
        let first = monotonic_ns();
        std::thread::sleep(std::time::Duration::from_millis(20));
        let second = monotonic_ns();
        let bracket = outer.elapsed().as_nanos() as u64;
        let stamped = second - first;
        assert!(stamped >= 20_000_000, "{stamped} ns across a 20 ms sleep");
        assert!(stamped <= bracket, "{stamped} ns inside {bracket} ns");
    }
}
