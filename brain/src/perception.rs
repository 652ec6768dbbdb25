//! Neural Perception (NP, section IV, eq. 7–8): grouping object positions into entities.
//!
//! An entity is a single object or a cluster: objects a picker can take together, all
//! within the pick radius of the cluster's centre. A competitive-learning network finds
//! them: for a randomly drawn normalized input x̂, the winning neuron is
//! `j = argmax_j ŵ_jᵀ x̂` (eq. 7), and only the winner learns, `ŵ_j ← ŵ_j + η(x̂ − ŵ_j)`,
//! renormalized (eq. 8).
//!
//! **Input normalization.** Unit-normalizing (x, y) itself would keep only the direction
//! from the origin and lose the distance. Instead each position is centred and scaled by
//! the arena, `u = (p − centre) / max(w, h)`, lifted to `(u_x, u_y, 1)` and then
//! unit-normalized. The lift is injective (the inverse gnomonic projection), so two
//! positions map to the same unit vector only if they are the same position, and for
//! nearby positions `ŵᵀx̂` falls with their planar distance, as eq. 7 needs.
//!
//! **Neurons: how many, and pruning.** The network grows: it starts with one neuron, at
//! the first object of a seeded order. After each training round every object is assigned
//! to its winner; every cluster with a member farther than the pick radius from the
//! cluster's centroid gets a new neuron at that farthest member, and training resumes
//! (warm start). Growth stops when every cluster fits within the pick radius, which at
//! worst is one neuron per object. Neurons that win no object are pruned. The result is
//! deterministic for a seed.

use nalgebra::Vector3;

use geometry::distance;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A perceived entity: its member objects (indices into the input) and its centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Entity {
    pub members: Vec<usize>,
    pub center: [f64; 2],
}

#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionConfig {
    /// Members of one entity lie within this distance of its centre, m.
    pub pick_radius: f64,
    /// Arena width and height, m (for the input normalization).
    pub arena: [f64; 2],
    /// Initial learning rate η₀; it decays as η₀ / (1 + t / n) over the t-th sample.
    pub learning_rate: f64,
    /// Passes over the inputs per training round.
    pub epochs: usize,
    pub seed: u64,
}

impl PerceptionConfig {
    pub fn new(pick_radius: f64, arena: [f64; 2], seed: u64) -> Self {
        Self {
            pick_radius,
            arena,
            learning_rate: 0.5,
            epochs: 20,
            seed,
        }
    }

    fn normalize(&self, [x, y]: [f64; 2]) -> Vector3<f64> {
        let scale = self.arena[0].max(self.arena[1]).max(f64::EPSILON);
        let u = Vector3::new(
            (x - self.arena[0] / 2.0) / scale,
            (y - self.arena[1] / 2.0) / scale,
            1.0,
        );
        u.normalize()
    }
}

/// The most objects one network groups. A larger field (beyond the paper's sizes) is cut
/// into cells of at most this many objects by median bisection (`geometry::cells`), and
/// each cell is grouped by a network of its own: a network's cost grows with its objects
/// times its neurons, so cells keep NP linear in the objects. Objects on either side of
/// a cut are never one entity.
pub const NETWORK_OBJECTS: usize = 64;

/// The competitive-learning network's entities for `points`, ordered by their lowest
/// member index.
pub fn competitive_entities(points: &[[f64; 2]], config: &PerceptionConfig) -> Vec<Entity> {
    if points.len() <= NETWORK_OBJECTS {
        return network_entities(points, config);
    }
    let mut all: Vec<Entity> = Vec::new();
    for cell in geometry::cells::median_cells(points, NETWORK_OBJECTS) {
        let cell_points: Vec<[f64; 2]> = cell.iter().map(|&i| points[i]).collect();
        all.extend(
            network_entities(&cell_points, config)
                .into_iter()
                .map(|e| Entity {
                    members: e.members.iter().map(|&m| cell[m]).collect(),
                    center: e.center,
                }),
        );
    }
    all.sort_by_key(|e| e.members[0]);
    all
}

/// One network's entities for `points` (eq. 7–8, grown and pruned as described above).
fn network_entities(points: &[[f64; 2]], config: &PerceptionConfig) -> Vec<Entity> {
    if points.is_empty() {
        return Vec::new();
    }
    let inputs: Vec<Vector3<f64>> = points.iter().map(|&p| config.normalize(p)).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.shuffle(&mut rng);
    let mut neurons = vec![inputs[order[0]]];
    for _round in 0..=points.len() {
        train(&mut neurons, &inputs, &mut order, config, &mut rng);
        let winners = assign(&neurons, &inputs);
        let clusters = group(&winners, neurons.len());
        let too_wide: Vec<usize> = clusters
            .iter()
            .filter_map(|members| farthest_outside(points, members, config.pick_radius))
            .collect();
        if too_wide.is_empty() {
            return entities(points, clusters);
        }
        neurons.extend(too_wide.into_iter().map(|p| inputs[p]));
    }
    // Unreachable in practice (one neuron per object always fits); fall back to singletons.
    (0..points.len())
        .map(|i| Entity {
            members: vec![i],
            center: points[i],
        })
        .collect()
}

fn train(
    neurons: &mut [Vector3<f64>],
    inputs: &[Vector3<f64>],
    order: &mut [usize],
    config: &PerceptionConfig,
    rng: &mut ChaCha8Rng,
) {
    let n = inputs.len() as f64;
    let mut t = 0.0;
    for _ in 0..config.epochs {
        order.shuffle(rng);
        for &i in order.iter() {
            let x = &inputs[i];
            let j = winner(neurons, x);
            let eta = config.learning_rate / (1.0 + t / n);
            neurons[j] = (neurons[j] + eta * (x - neurons[j])).normalize();
            t += 1.0;
        }
    }
}

/// Eq. 7: the neuron whose weight vector has the largest dot product with `x` (lowest
/// index on ties).
fn winner(neurons: &[Vector3<f64>], x: &Vector3<f64>) -> usize {
    let mut best = 0;
    let mut best_dot = neurons[0].dot(x);
    for (j, w) in neurons.iter().enumerate().skip(1) {
        let dot = w.dot(x);
        if dot > best_dot {
            (best, best_dot) = (j, dot);
        }
    }
    best
}

fn assign(neurons: &[Vector3<f64>], inputs: &[Vector3<f64>]) -> Vec<usize> {
    inputs.iter().map(|x| winner(neurons, x)).collect()
}

/// Members of each neuron; neurons that won nothing give empty groups (pruned later).
fn group(winners: &[usize], neurons: usize) -> Vec<Vec<usize>> {
    let mut groups = vec![Vec::new(); neurons];
    for (point, &neuron) in winners.iter().enumerate() {
        groups[neuron].push(point);
    }
    groups
}

fn centroid(points: &[[f64; 2]], members: &[usize]) -> [f64; 2] {
    geometry::centroid(members.iter().map(|&m| points[m]))
}

/// The member farthest from the cluster's centroid, if it lies beyond `radius`.
fn farthest_outside(points: &[[f64; 2]], members: &[usize], radius: f64) -> Option<usize> {
    let centre = centroid(points, members);
    members
        .iter()
        .map(|&m| (distance(points[m], centre), m))
        .filter(|&(d, _)| d > radius)
        .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
        .map(|(_, m)| m)
}

/// Non-empty groups as entities, ordered by their lowest member index.
fn entities(points: &[[f64; 2]], groups: Vec<Vec<usize>>) -> Vec<Entity> {
    let mut entities: Vec<Entity> = groups
        .into_iter()
        .filter(|g| !g.is_empty())
        .map(|members| Entity {
            center: centroid(points, &members),
            members,
        })
        .collect();
    entities.sort_by_key(|e| e.members[0]);
    entities
}

/// Lloyd's k-means with k-means++ seeding, for comparison with the competitive network.
pub fn kmeans(points: &[[f64; 2]], k: usize, seed: u64, iterations: usize) -> Vec<Entity> {
    use rand::Rng;
    if points.is_empty() || k == 0 {
        return Vec::new();
    }
    let k = k.min(points.len());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut centres = vec![points[rng.gen_range(0..points.len())]];
    while centres.len() < k {
        let weights: Vec<f64> = points
            .iter()
            .map(|&p| {
                centres
                    .iter()
                    .map(|&c| distance(p, c).powi(2))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let total: f64 = weights.iter().sum();
        let mut pick = rng.gen_range(0.0..total.max(f64::MIN_POSITIVE));
        let mut chosen = points.len() - 1;
        for (i, w) in weights.iter().enumerate() {
            if pick < *w {
                chosen = i;
                break;
            }
            pick -= w;
        }
        centres.push(points[chosen]);
    }
    let mut labels = vec![0; points.len()];
    for _ in 0..iterations {
        for (i, &p) in points.iter().enumerate() {
            labels[i] = (0..k)
                .min_by(|&a, &b| distance(p, centres[a]).total_cmp(&distance(p, centres[b])))
                .expect("k > 0");
        }
        let groups = group(&labels, k);
        for (c, members) in groups.iter().enumerate() {
            if !members.is_empty() {
                centres[c] = centroid(points, members);
            }
        }
    }
    entities(points, group(&labels, k))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four tight clusters (of 3, 2, 4 and 2 objects) and three lone objects.
    fn planted() -> (Vec<[f64; 2]>, Vec<Vec<usize>>) {
        let points = vec![
            [2.0, 2.0],
            [2.1, 2.05],
            [1.95, 2.1],
            [8.0, 2.0],
            [8.1, 2.0],
            [5.0, 8.0],
            [5.1, 8.1],
            [4.9, 8.05],
            [5.05, 7.9],
            [1.0, 9.0],
            [1.05, 8.9],
            [9.0, 9.0],
            [7.0, 5.0],
            [3.0, 5.5],
        ];
        let planted = vec![
            vec![0, 1, 2],
            vec![3, 4],
            vec![5, 6, 7, 8],
            vec![9, 10],
            vec![11],
            vec![12],
            vec![13],
        ];
        (points, planted)
    }

    fn member_sets(entities: &[Entity]) -> Vec<Vec<usize>> {
        let mut sets: Vec<Vec<usize>> = entities.iter().map(|e| e.members.clone()).collect();
        sets.sort();
        sets
    }

    #[test]
    fn the_network_recovers_planted_clusters_for_any_seed() {
        let (points, mut planted) = planted();
        planted.sort();
        for seed in 0..10 {
            let config = PerceptionConfig::new(0.35, [10.0, 10.0], seed);
            let entities = competitive_entities(&points, &config);
            assert_eq!(member_sets(&entities), planted, "seed {seed}");
        }
    }

    #[test]
    fn kmeans_with_the_true_k_recovers_them_too() {
        let (points, mut planted) = planted();
        planted.sort();
        let entities = kmeans(&points, planted.len(), 3, 50);
        assert_eq!(member_sets(&entities), planted);
    }

    #[test]
    fn every_entity_fits_the_pick_radius_and_runs_are_deterministic() {
        use rand::{Rng, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let points: Vec<[f64; 2]> = (0..60)
            .map(|_| [rng.gen_range(0.0..10.0), rng.gen_range(0.0..10.0)])
            .collect();
        let config = PerceptionConfig::new(0.5, [10.0, 10.0], 9);
        let entities = competitive_entities(&points, &config);
        assert_eq!(entities, competitive_entities(&points, &config));
        let mut covered: Vec<usize> = entities.iter().flat_map(|e| e.members.clone()).collect();
        covered.sort_unstable();
        assert_eq!(covered, (0..60).collect::<Vec<_>>());
        for entity in &entities {
            for &m in &entity.members {
                assert!(distance(points[m], entity.center) <= 0.5 + 1e-12);
            }
        }
    }

    #[test]
    fn a_large_field_is_grouped_cell_by_cell_and_every_entity_still_fits() {
        use rand::{Rng, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let points: Vec<[f64; 2]> = (0..300)
            .map(|_| [rng.gen_range(0.0..30.0), rng.gen_range(0.0..30.0)])
            .collect();
        let config = PerceptionConfig::new(0.5, [30.0, 30.0], 4);
        let entities = competitive_entities(&points, &config);
        assert_eq!(entities, competitive_entities(&points, &config));
        let mut covered: Vec<usize> = entities.iter().flat_map(|e| e.members.clone()).collect();
        covered.sort_unstable();
        assert_eq!(covered, (0..300).collect::<Vec<_>>());
        assert!(entities
            .windows(2)
            .all(|w| w[0].members[0] < w[1].members[0]));
        for entity in &entities {
            for &m in &entity.members {
                assert!(distance(points[m], entity.center) <= 0.5 + 1e-12);
            }
        }
    }

    #[test]
    fn normalization_keeps_position_information() {
        let config = PerceptionConfig::new(0.35, [10.0, 10.0], 0);
        // (1, 1) and (2, 2) lie on one ray from the origin: plain unit-normalization
        // would make them identical.
        let a = config.normalize([1.0, 1.0]);
        let b = config.normalize([2.0, 2.0]);
        assert!((a.norm() - 1.0).abs() < 1e-12);
        assert!(a.dot(&b) < 1.0 - 1e-6);
        // Nearer positions score higher (eq. 7 picks the nearer neuron).
        let c = config.normalize([2.1, 2.0]);
        assert!(b.dot(&c) > b.dot(&a));
    }
}
