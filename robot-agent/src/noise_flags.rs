//! The perception-noise flags every shell that starts robots shares (robot-agent and
//! `forage-lab episode`): one declaration, one check, the same names everywhere, and the
//! way back from a noise model to the flags (for shells that start robot-agents).

use brain::sensation::NoiseModel;

const SIGMA: &str = "noise-sigma";
const MISS: &str = "miss-probability";
const ROLE_MISREAD: &str = "role-misread-probability";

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
}

impl NoiseFlags {
    /// The checked noise model; an error names the flag and the problem.
    pub fn model(&self) -> Result<NoiseModel, String> {
        let sigma = self.noise_sigma;
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(format!("--{SIGMA}: {sigma} is not a distance >= 0"));
        }
        for (flag, p) in [
            (MISS, self.miss_probability),
            (ROLE_MISREAD, self.role_misread_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("--{flag}: {p} is not a probability in [0, 1]"));
            }
        }
        Ok(NoiseModel {
            position_sigma: sigma,
            miss_probability: self.miss_probability,
            role_misread_probability: self.role_misread_probability,
        })
    }

    /// The flags that give `model`, as robot-agent takes them.
    pub fn args(model: &NoiseModel) -> Vec<String> {
        [
            (SIGMA, model.position_sigma),
            (MISS, model.miss_probability),
            (ROLE_MISREAD, model.role_misread_probability),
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
        };
        let args = std::iter::once("robot".to_owned()).chain(NoiseFlags::args(&model));
        assert_eq!(Cli::parse_from(args).noise.model(), Ok(model));
        for (flag, value) in [(SIGMA, "-1"), (MISS, "1.5"), (ROLE_MISREAD, "NaN")] {
            let cli = Cli::parse_from(["robot", &format!("--{flag}={value}")]);
            let error = cli.noise.model().unwrap_err();
            assert!(error.starts_with(&format!("--{flag}:")), "{error}");
        }
    }
}
