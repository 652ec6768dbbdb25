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
    fn monotonic_clock_never_goes_back() {
        let first = monotonic_ns();
        let second = monotonic_ns();
        assert!(second >= first);
        assert!(first > 0);
    }
}
