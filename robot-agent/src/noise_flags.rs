//! The perception-noise flags every shell that starts robots shares (robot-agent and
//! `forage-lab episode`): one declaration, one check, the same names everywhere, and the
//! way back from a noise model to the flags (for shells that start robot-agents). The
//! ranges of the brain's other flags, which the same shells (and forage-lab's
//! experiments) take, are here too, so that every shell allows the same values.

use std::ops::RangeInclusive;

use brain::sensation::NoiseModel;
use protocol::bounds::within;

const SIGMA: &str = "noise-sigma";
const MISS: &str = "miss-probability";
const ROLE_MISREAD: &str = "role-misread-probability";
const ROBOT_SIGMA: &str = "robot-noise-sigma";

/// `--noise-sigma`, m: beyond a few metres noise drowns every arena the scenarios allow.
pub const SIGMA_M: RangeInclusive<f64> = 0.0..=10.0;
/// `--miss-probability`, `--role-misread-probability`.
pub const PROBABILITY: RangeInclusive<f64> = 0.0..=1.0;
/// `--budget`: learning episodes per plan (T_b). 400 take 24 ms on the default scenario
/// (release, docs/BRAIN.md), so 100 000 take seconds per plan; the experiments use up to
/// 1 600.
pub const BUDGET_EPISODES: RangeInclusive<u32> = 1..=100_000;
/// `--budget-ms`: a wall-clock learning budget per plan, ms (at most a minute).
pub const BUDGET_MS: RangeInclusive<u64> = 1..=60_000;

#[derive(Debug, Clone, clap::Args)]
pub struct NoiseFlags {
    /// Perception noise: standard deviation of object positions, m.
    #[arg(long = SIGMA, default_value_t = 0.0)]
    pub noise_sigma: f64,
    /// Perception noise: probability that an object goes unseen in a tick.
    #[arg(long = MISS, default_value_t = 0.0)]
    pub miss_probability: f64,
    /// Perception noise: probability that a robot's role is misread in a tick.
    #[arg(long = ROLE_MISREAD, default_value_t = 0.0)]
    pub role_misread_probability: f64,
    /// Perception noise: standard deviation of robot positions, m.
    #[arg(long = ROBOT_SIGMA, default_value_t = 0.0)]
    pub robot_noise_sigma: f64,
}

impl NoiseFlags {
    /// The checked noise model; an error names the flag, the value and the allowed range.
    pub fn model(&self) -> Result<NoiseModel, String> {
        let bounded = |flag: &str, value: f64, range: RangeInclusive<f64>| {
            within(&format!("--{flag}"), value, range).map_err(|e| e.to_string())
        };
        bounded(SIGMA, self.noise_sigma, SIGMA_M)?;
        bounded(MISS, self.miss_probability, PROBABILITY)?;
        bounded(ROLE_MISREAD, self.role_misread_probability, PROBABILITY)?;
        bounded(ROBOT_SIGMA, self.robot_noise_sigma, SIGMA_M)?;
        Ok(NoiseModel {
            position_sigma: self.noise_sigma,
            miss_probability: self.miss_probability,
            role_misread_probability: self.role_misread_probability,
            robot_position_sigma: self.robot_noise_sigma,
        })
    }

    /// The flags that give `model`, as robot-agent takes them.
    pub fn args(model: &NoiseModel) -> Vec<String> {
        [
            (SIGMA, model.position_sigma),
            (MISS, model.miss_probability),
            (ROLE_MISREAD, model.role_misread_probability),
            (ROBOT_SIGMA, model.robot_position_sigma),
        ]
        .into_iter()
        .flat_map(|(flag, value)| [format!("--{flag}"), value.to_string()])
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        noise: NoiseFlags,
    }

    #[test]
    fn a_model_round_trips_through_its_flags_and_bad_values_name_their_flag() {
        let model = NoiseModel {
            position_sigma: 0.05,
            miss_probability: 0.1,
            role_misread_probability: 0.0,
            robot_position_sigma: 0.2,
        };
        let args = std::iter::once("robot".to_owned()).chain(NoiseFlags::args(&model));
        assert_eq!(Cli::parse_from(args).noise.model(), Ok(model));
        for (flag, value, shown, allowed) in [
            (SIGMA, "-1", "-1", "[0, 10]"),
            (SIGMA, "1e300", "1e300", "[0, 10]"),
            (SIGMA, "inf", "inf", "[0, 10]"),
            (MISS, "1.5", "1.5", "[0, 1]"),
            (ROLE_MISREAD, "NaN", "NaN", "[0, 1]"),
            (ROBOT_SIGMA, "11", "11", "[0, 10]"),
        ] {
            let cli = Cli::parse_from(["robot", &format!("--{flag}={value}")]);
            let error = cli.noise.model().unwrap_err();
            assert_eq!(
                error,
                format!("--{flag}: {shown} is outside the allowed range {allowed}")
            );
        }
        let edge = Cli::parse_from(["robot", "--noise-sigma=10", "--miss-probability=1"]);
        assert!(edge.noise.model().is_ok(), "the ranges are closed");
    }
}
