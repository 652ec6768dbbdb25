//! Where things start: the default team, its start positions, and random object layouts.

use geometry::distance;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::spec::{RobotSpec, ScenarioSpec};

/// The default mix for `n` robots: about two thirds P2, the rest S/P1.
pub fn default_team(n: usize) -> Vec<RobotSpec> {
    let pickers = (2 * n).div_ceil(3);
    (0..n)
        .map(|i| RobotSpec {
            capability: if i < pickers { "P2" } else { "S/P1" }.into(),
            start: None,
        })
        .collect()
}

/// Robots packed in rings inside the deposit zone (spilling outside it for large teams).
pub(super) fn default_starts(spec: &ScenarioSpec) -> Vec<[f32; 2]> {
    let spacing = spec.physics.robot_radius * 2.6;
    let [cx, cy] = spec.deposit.center;
    let mut starts = vec![[cx, cy]];
    let mut ring = 1;
    while starts.len() < spec.robots.len() {
        let radius = ring as f32 * spacing;
        let slots = ((std::f32::consts::TAU * radius) / spacing).floor() as usize;
        for k in 0..slots {
            let angle = k as f32 / slots as f32 * std::f32::consts::TAU;
            starts.push([cx + radius * angle.cos(), cy + radius * angle.sin()]);
        }
        ring += 1;
    }
    starts.truncate(spec.robots.len());
    starts
}

/// A random layout with natural clusters: most objects scatter around a few centres,
/// the rest lie alone. Objects keep clear of walls, of the deposit zone and of each other.
pub(super) fn clustered_layout(spec: &ScenarioSpec, count: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let margin = spec.physics.robot_radius * 2.0 + spec.objects.radius;
    let keep_out = spec.deposit.radius + spec.physics.robot_radius * 3.0;
    let min_gap = spec.objects.radius * 3.0;
    let (w, h) = (spec.arena.width, spec.arena.height);
    let acceptable = |p: [f32; 2], placed: &[[f32; 2]]| {
        (margin..=w - margin).contains(&p[0])
            && (margin..=h - margin).contains(&p[1])
            && distance(p, spec.deposit.center) > keep_out
            && placed.iter().all(|&q| distance(p, q) >= min_gap)
    };
    let uniform = |rng: &mut ChaCha8Rng| [rng.gen_range(0.0..w), rng.gen_range(0.0..h)];

    let per_cluster = spec.objects.cluster_size.unwrap_or(4.0);
    let clusters = spec
        .objects
        .clusters
        .unwrap_or(((count as f64 / per_cluster) as usize).max(1));
    // At most 10 000 draws below, whatever `clusters` says.
    let mut centres = Vec::with_capacity(clusters.min(10_000));
    for _ in 0..10_000 {
        if centres.len() == clusters {
            break;
        }
        let c = uniform(&mut rng);
        if acceptable(c, &[]) {
            centres.push(c);
        }
    }
    let spread = spec
        .objects
        .cluster_spread
        .unwrap_or(spec.physics.reach * 0.8);
    let share = spec.objects.clustered_fraction.unwrap_or(0.7);
    let mut placed: Vec<[f32; 2]> = Vec::with_capacity(count);
    let mut attempts = 0;
    let mut dealt = 0;
    while placed.len() < count {
        attempts += 1;
        let clustered = !centres.is_empty() && rng.gen_bool(share) && attempts < 200_000;
        let candidate = if clustered {
            let centre = if spec.objects.even_clusters {
                dealt % centres.len()
            } else {
                rng.gen_range(0..centres.len())
            };
            let [cx, cy] = centres[centre];
            let [dx, dy] = geometry::standard_normal_pair::<f32, _>(&mut rng);
            [cx + dx * spread, cy + dy * spread]
        } else {
            uniform(&mut rng)
        };
        if acceptable(candidate, &placed) || attempts > 400_000 {
            dealt += usize::from(clustered);
            placed.push(candidate);
        }
    }
    placed
}
