//! Boltzmann exploration (section II, Table I): `Pr(a) = e^{Q(s,a)/τ} / Σ_b e^{Q(s,b)/τ}`,
//! and the draw of an action from it. The draw walks the actions in their list's order,
//! subtracting each one's probability in turn: that order fixes the drawn action bit for
//! bit, so the shortcut for a state never updated gives the walk's index exactly.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Boltzmann probabilities of `values` at temperature `tau` (numerically stable).
pub fn boltzmann(values: &[f64], tau: f64) -> Vec<f64> {
    let mut weights = Vec::with_capacity(values.len());
    let total = self::weights(values, tau, &mut weights);
    weights.into_iter().map(|w| w / total).collect()
}

/// The unnormalized Boltzmann weights `e^{(Q − max Q)/τ}` into `weights`; returns their
/// sum. Unseen pairs (Q = 0, most of a young table) share one exponential.
pub(crate) fn weights(values: &[f64], tau: f64, weights: &mut Vec<f64>) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    weights_under(values, max, tau, weights)
}

/// [`weights`] for values whose largest, `max`, is known (the learner found it as V(s)).
pub(crate) fn weights_under(values: &[f64], max: f64, tau: f64, weights: &mut Vec<f64>) -> f64 {
    // Rewards are costs, so an unseen pair is most often the best: e⁰ is exactly 1 (for
    // any τ > 0; a τ of 0 or NaN keeps the NaN it always gave).
    let unseen = match max == 0.0 && tau > 0.0 {
        true => 1.0,
        false => ((0.0 - max) / tau).exp(),
    };
    weights.clear();
    // Summed as they are made, in order: the sum of the list, without reading it again.
    let mut total = 0.0;
    weights.extend(values.iter().map(|&q| {
        let weight = if q == 0.0 {
            unseen
        } else {
            ((q - max) / tau).exp()
        };
        total += weight;
        weight
    }));
    total
}

/// Draws an index with probability `weights[i] / total`, each probability computed only
/// as far as the draw goes.
pub(crate) fn sample(weights: &[f64], total: f64, rng: &mut ChaCha8Rng) -> usize {
    let mut draw = rng.gen_range(0.0..1.0);
    for (i, w) in weights.iter().enumerate() {
        let p = w / total;
        if draw < p {
            return i;
        }
        draw -= p;
    }
    weights.len() - 1
}

/// [`sample`] for a state never seen: every Q is 0, so every weight is exactly 1 and
/// their sum exactly `n`, and the draw needs no exponential (the same index, bit for bit).
///
/// The walk subtracts `p` (1/n, rounded) from the draw until less than `p` is left: in
/// exact arithmetic it stops at ⌊draw / p⌋. Each subtraction rounds by at most 2⁻⁵⁴ (its
/// result lies in [0, 1)), so after i of them the walk is off by at most i·2⁻⁵⁴, which
/// moves the quotient by at most n²·2⁻⁵³; the product draw·n is within 2n·2⁻⁵³ of
/// draw / p (p and the product each round once; exact for n = 1), no more than that for
/// n ≥ 2. A product further than twice n²·2⁻⁵³ from a whole number is the walk's index;
/// one nearer (about one draw in 10¹² with 45 actions) is walked.
pub(crate) fn sample_uniform(n: usize, rng: &mut ChaCha8Rng) -> usize {
    uniform_index(rng.gen_range(0.0..1.0), n)
}

/// The index [`sample_uniform`] draws for `draw`, in [0, 1).
fn uniform_index(draw: f64, n: usize) -> usize {
    let quotient = draw * n as f64;
    let index = quotient as usize; // quotient ≥ 0: rounds down
    let fraction = quotient - index as f64; // exact
    let margin = n as f64 * n as f64 * f64::EPSILON;
    if index < n && fraction > margin && fraction < 1.0 - margin {
        return index;
    }
    walk_uniform(draw, 1.0 / n as f64, n)
}

/// The walk of [`sample`] over `n` weights of 1: subtracting `p` each time.
fn walk_uniform(mut draw: f64, p: f64, n: usize) -> usize {
    for i in 0..n {
        if draw < p {
            return i;
        }
        draw -= p;
    }
    n - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn boltzmann_probabilities_are_correct() {
        let p = boltzmann(&[1.0, 0.0], 1.0);
        let e = std::f64::consts::E;
        assert!((p[0] - e / (e + 1.0)).abs() < 1e-12);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let cold = boltzmann(&[1.0, 0.0, 0.5], 0.01);
        assert!(cold[0] > 0.999, "a cold softmax is greedy");
        let hot = boltzmann(&[1.0, 0.0], 1e6);
        assert!((hot[0] - 0.5).abs() < 1e-3, "a hot softmax is uniform");
        let huge = boltzmann(&[1e6, 0.0], 1.0);
        assert!(huge[0].is_finite() && huge[0] > 0.999, "stable for large Q");
    }

    #[test]
    fn a_uniform_draw_is_the_walk_over_equal_weights() {
        for n in 1..=64 {
            let weights = vec![1.0; n];
            let total: f64 = weights.iter().sum();
            let mut walked = ChaCha8Rng::seed_from_u64(n as u64);
            let mut uniform = walked.clone();
            for _ in 0..200 {
                let expected = sample(&weights, total, &mut walked);
                assert_eq!(sample_uniform(n, &mut uniform), expected, "{n} actions");
            }
        }
    }

    /// The least draw the walk over `n` equal weights takes to index `k` or beyond (the
    /// walk is monotonic in the draw), by bisection on the bits of draws in [0, 1).
    fn walks_crossing(k: usize, n: usize) -> f64 {
        let p = 1.0 / n as f64;
        let (mut below, mut at) = (0u64, 1.0f64.to_bits()); // walk(below) < k ≤ walk(at)
        while at - below > 1 {
            let mid = below + (at - below) / 2;
            match walk_uniform(f64::from_bits(mid), p, n) >= k {
                true => at = mid,
                false => below = mid,
            }
        }
        f64::from_bits(at)
    }

    #[test]
    fn a_draw_near_a_boundary_draws_what_the_walk_draws() {
        // Around the walk's own crossing into each index: a few representable draws
        // either side (walked), and draws just beyond the margin, where the product
        // decides. A margin of n·ε instead of n²·ε fails here.
        let lists = (1..=64).chain([100, 1000, 4096]);
        for n in lists {
            let p = 1.0 / n as f64;
            let margin = n as f64 * n as f64 * f64::EPSILON;
            for k in (1..n).step_by((n / 64).max(1)) {
                let crossing = walks_crossing(k, n);
                let mut around = Vec::new();
                let (mut down, mut up) = (crossing, crossing);
                for _ in 0..8 {
                    down = down.next_down();
                    around.extend([down, up]);
                    up = up.next_up();
                }
                for beyond in [1.01, 1.5, 3.0, 100.0] {
                    let off = beyond * margin;
                    around.extend([(k as f64 - off) / n as f64, (k as f64 + off) / n as f64]);
                }
                for draw in around.into_iter().filter(|d| (0.0..1.0).contains(d)) {
                    let walked = walk_uniform(draw, p, n);
                    assert_eq!(uniform_index(draw, n), walked, "{n} actions, draw {draw}");
                }
            }
        }
    }
}
