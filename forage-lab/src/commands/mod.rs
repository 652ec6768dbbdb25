//! The flags of forage-lab's process experiments (`latency`, `chaos`), and the checks
//! every command shares: a value within its range, a list of them, a policy's name.

use std::fmt::Display;
use std::ops::RangeInclusive;

use brain::sensation::NoiseModel;
use protocol::bounds::within;
use robot_agent::noise_flags::{PROBABILITY, SIGMA_M};
use robot_agent::registry::POLICY_NAMES;

pub mod chaos;
pub mod latency;
pub mod replay;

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

/// An optional list flag: empty, or as [`each`].
pub fn each_if_any<T: PartialOrd + Display + Copy>(
    flag: &str,
    values: &[T],
    range: RangeInclusive<T>,
) -> Result<(), String> {
    if values.is_empty() {
        return Ok(());
    }
    each(flag, values, range)
}

/// One `--combined SIGMA:MISS:ROBOT_SIGMA:ROLE` level of the noise study.
pub fn combined_level(spec: &str) -> Result<NoiseModel, String> {
    let parts: Vec<&str> = spec.split(':').collect();
    if parts.len() != 4 {
        return Err(format!(
            "--combined: `{spec}` is not SIGMA:MISS:ROBOT_SIGMA:ROLE (four numbers)"
        ));
    }
    let names = ["sigma", "miss", "robot sigma", "role"];
    let ranges = [SIGMA_M, PROBABILITY, SIGMA_M, PROBABILITY];
    let mut values = [0.0; 4];
    for (i, part) in parts.iter().enumerate() {
        let flag = format!("--combined {}", names[i]);
        let value: f64 = part
            .parse()
            .map_err(|_| format!("{flag}: `{part}` is not a number"))?;
        values[i] = bounded(&flag, value, ranges[i].clone())?;
    }
    Ok(NoiseModel {
        position_sigma: values[0],
        miss_probability: values[1],
        robot_position_sigma: values[2],
        role_misread_probability: values[3],
    })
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
