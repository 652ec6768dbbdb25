//! The flags of forage-lab's process experiments (`latency`, `chaos`), and the checks
//! every command shares: a value within its range, a list of them, a policy's name.

use std::fmt::Display;
use std::ops::RangeInclusive;

use protocol::bounds::within;
use robot_agent::registry::POLICY_NAMES;

pub mod chaos;
pub mod latency;

/// `--speedup`, as world-server's.
pub const SPEEDUP: RangeInclusive<f64> = 0.01..=1000.0;

/// How many values a list flag (`--budgets`, `--sigmas`, `--misses`) may hold.
pub const LIST_LEN: RangeInclusive<usize> = 1..=32;

/// `value` if it lies in `range`, else the error naming `flag`, the value and the range.
pub fn bounded<T: PartialOrd + Display>(
    flag: &str,
    value: T,
    range: RangeInclusive<T>,
) -> Result<T, String> {
    within(flag, value, range).map_err(|e| e.to_string())
}

/// A list flag: 1–32 values, each within `range`.
pub fn each<T: PartialOrd + Display + Copy>(
    flag: &str,
    values: &[T],
    range: RangeInclusive<T>,
) -> Result<(), String> {
    bounded(
        &format!("{flag} (number of values)"),
        values.len(),
        LIST_LEN,
    )?;
    for &value in values {
        bounded(flag, value, range.clone())?;
    }
    Ok(())
}

/// A policy name robot-agent's `--policy` takes.
pub fn policy_name(name: &str) -> Result<(), String> {
    if POLICY_NAMES.contains(&name) {
        Ok(())
    } else {
        Err(format!(
            "--policy: unknown policy `{name}`; expected one of: {}",
            POLICY_NAMES.join(", ")
        ))
    }
}
