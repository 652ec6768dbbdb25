//! The shipped fields: the default scenario, and the same field grown for a number of
//! objects, for benchmarks and the scale study.

use super::{ScenarioError, ScenarioSpec};

/// The shipped default field (scenarios/default.toml), built into the binary so that
/// experiments and benchmarks do not depend on the working directory.
pub fn default_field() -> ScenarioSpec {
    ScenarioSpec::from_toml(include_str!("../../../scenarios/default.toml"))
        .expect("the shipped default scenario is valid")
}

/// The side of the square field [`scaled_field`] lays `objects` on, m: the default 10 m
/// up to 28 objects, then as many square metres per object as 256 objects on 30 × 30 m
/// (the scale issue's field), rounded up to a decimetre.
pub fn scaled_side(objects: usize) -> f32 {
    let side = 30.0 * (objects as f64 / 256.0).sqrt();
    ((side * 10.0).ceil() / 10.0).max(10.0) as f32
}

/// The default field with `objects` objects on a square of [`scaled_side`], the deposit
/// in its centre, the default team of `robots`, and the longest time limit (a day), so
/// that a small team can finish a large field.
pub fn scaled_field(objects: usize, robots: usize) -> Result<ScenarioSpec, ScenarioError> {
    scaled(default_field(), objects, robots)
}

/// [`scaled_field`] grown from `base` instead of the default field: its objects' layout
/// settings, physics and timing (but a day's time limit) are kept.
pub fn scaled(
    mut spec: ScenarioSpec,
    objects: usize,
    robots: usize,
) -> Result<ScenarioSpec, ScenarioError> {
    let side = scaled_side(objects);
    spec.name = format!("scaled-{objects}-objects-{robots}-robots");
    spec.arena.width = side;
    spec.arena.height = side;
    spec.deposit.center = [side / 2.0, side / 2.0];
    spec.objects.count = Some(objects);
    spec.objects.positions = None;
    spec.timing.time_limit_s = 86_400.0;
    spec.with_default_team(robots)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaled_fields_keep_the_density_and_build() {
        assert_eq!(scaled_side(18), 10.0);
        assert_eq!(scaled_side(256), 30.0);
        assert_eq!(scaled_side(1024), 60.0);
        for (objects, robots) in [(18, 3), (64, 8), (256, 32), (1024, 3)] {
            let scenario = scaled_field(objects, robots).unwrap().build(1);
            assert_eq!(scenario.objects.len(), objects);
            assert_eq!(scenario.robots.len(), robots);
        }
        let error = scaled_field(4000, 3).unwrap_err();
        assert_eq!(error.key, "objects.count", "{error}");
    }

    /// scenarios/large.toml says it is `scaled_field(512, 32)` with its own name and
    /// timing: the same arena, deposit, objects, team and starts for a seed.
    #[test]
    fn the_shipped_large_scenario_is_the_scaled_field_of_512_objects_and_32_robots() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/large.toml");
        let large = ScenarioSpec::from_file(std::path::Path::new(path)).unwrap();
        let scaled = scaled_field(512, 32).unwrap();
        for seed in [large.seed, 1, 2] {
            let (a, b) = (large.build(seed), scaled.build(seed));
            assert_eq!(a.objects.len(), 512);
            assert_eq!(a.robots.len(), 32);
            assert_eq!(
                (a.arena, a.deposit_center, a.deposit_radius, a.object_radius),
                (b.arena, b.deposit_center, b.deposit_radius, b.object_radius)
            );
            assert_eq!(a.objects, b.objects, "seed {seed}");
            assert_eq!(a.robots, b.robots, "seed {seed}");
            assert_eq!(a.physics, b.physics);
        }
    }
}
