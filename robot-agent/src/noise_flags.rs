//! The perception-noise flags every shell that starts robots shares (robot-agent and
//! `forage-lab episode`): one declaration, one check, the same names everywhere.

use brain::sensation::NoiseModel;

#[derive(Debug, Clone, clap::Args)]
pub struct NoiseFlags {
    /// Perception noise: standard deviation of object positions, m.
    #[arg(long, default_value_t = 0.0)]
    pub noise_sigma: f64,
    /// Perception noise: probability that an object goes unseen in a tick.
    #[arg(long, default_value_t = 0.0)]
    pub miss_probability: f64,
    /// Perception noise: probability that a robot's role is misread in a tick.
    #[arg(long, default_value_t = 0.0)]
    pub role_misread_probability: f64,
}

impl NoiseFlags {
    /// The checked noise model; an error names the flag and the problem.
    pub fn model(&self) -> Result<NoiseModel, String> {
        NoiseModel::from_flags(
            self.noise_sigma,
            self.miss_probability,
            self.role_misread_probability,
        )
    }
}
