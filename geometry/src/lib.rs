//! Plane geometry and the one Gaussian sampler of thinkalike: the leaf every other crate
//! may use, and which uses none of them.
//!
//! The world lays out objects and the robots steer in `f32` (the wire's precision); the
//! brain plans in `f64`. Both precisions go through the same generic functions here, so
//! each computes exactly what it computed before they were shared: `distance` is one
//! `hypot` in the caller's precision, and the sampler draws its uniforms in it too.
//!
//! It is a crate of its own, not a module of the brain, because the world-server uses it
//! as well and must not depend on the robots' brain.

pub mod cells;

use num_traits::{Float, FloatConst};
use rand::distributions::uniform::SampleUniform;
use rand::Rng;

/// A point of the brain's planning geometry, m.
pub type Point = [f64; 2];

/// The Euclidean distance between two points, in their own precision.
pub fn distance<F: Float>(a: [F; 2], b: [F; 2]) -> F {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The mean of `points`, summed in order in their own precision (the origin for none).
pub fn centroid<F: Float>(points: impl IntoIterator<Item = [F; 2]>) -> [F; 2] {
    let (x, y, n) = points
        .into_iter()
        .fold((F::zero(), F::zero(), 0usize), |(x, y, n), p| {
            (x + p[0], y + p[1], n + 1)
        });
    let n = F::from(n.max(1)).expect("a count is a float");
    [x / n, y / n]
}

/// The Box–Muller transform: two independent standard normal numbers from two uniform
/// numbers, `u1` in (0, 1] (its logarithm is taken) and `u2` in [0, 1).
pub fn box_muller<F: Float + FloatConst>(u1: F, u2: F) -> [F; 2] {
    let two = F::one() + F::one();
    let r = (-two * u1.ln()).sqrt();
    let theta = F::TAU() * u2;
    [r * theta.cos(), r * theta.sin()]
}

/// Two independent standard normal numbers from `rng`, drawn in the caller's precision:
/// `u1` uniform in [ε, 1), `u2` uniform in [0, 1).
pub fn standard_normal_pair<F, R>(rng: &mut R) -> [F; 2]
where
    F: Float + FloatConst + SampleUniform,
    R: Rng + ?Sized,
{
    let u1 = rng.gen_range(F::epsilon()..F::one());
    let u2 = rng.gen_range(F::zero()..F::one());
    box_muller(u1, u2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn distance_is_the_same_in_both_precisions_and_symmetric() {
        assert_eq!(distance([0.0f64, 0.0], [3.0, 4.0]), 5.0);
        assert_eq!(distance([0.0f32, 0.0], [3.0, 4.0]), 5.0);
        assert_eq!(
            distance([1.5f64, -2.0], [0.25, 7.0]),
            distance([0.25, 7.0], [1.5, -2.0])
        );
    }

    #[test]
    fn the_centroid_is_the_mean_and_the_origin_of_nothing() {
        assert_eq!(
            centroid([[0.0f32, 0.0], [2.0, 4.0], [4.0, 2.0]]),
            [2.0, 2.0]
        );
        assert_eq!(centroid(Vec::<[f64; 2]>::new()), [0.0, 0.0]);
    }

    #[test]
    fn box_muller_maps_known_uniforms_to_known_normals() {
        // u2 = 0: all of r on the first axis; u2 = 1/4: all on the second.
        let [x, y] = box_muller(std::f64::consts::E.recip().powi(2), 0.0);
        assert!((x - 2.0).abs() < 1e-12 && y.abs() < 1e-12, "{x} {y}");
        let [x, y] = box_muller(std::f64::consts::E.recip().powi(2), 0.25);
        assert!(x.abs() < 1e-12 && (y - 2.0).abs() < 1e-12, "{x} {y}");
    }

    #[test]
    fn the_sampler_is_seeded_and_roughly_standard() {
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..20_000)
                .map(|_| standard_normal_pair::<f64, _>(&mut rng)[0])
                .collect::<Vec<_>>()
        };
        let samples = draw(3);
        assert_eq!(samples, draw(3));
        assert_ne!(samples, draw(4));
        let n = samples.len() as f64;
        let mean = samples.iter().sum::<f64>() / n;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }
}
