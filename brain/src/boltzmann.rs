//! Boltzmann exploration (section II, Table I): `Pr(a) = e^{Q(s,a)/τ} / Σ_b e^{Q(s,b)/τ}`,
//! and the draw of an action from it.
//!
//! A learner's state offers up to a few dozen actions, of which its table holds values for
//! a few: every other action has Q = 0 (Table I), and so one weight, `e^{(0 − max Q)/τ}`.
//! So a draw is made off the valued actions alone ([`draw`]), with the unvalued ones
//! between them weighed a run at a time. The draw is defined in the actions' list order:
//! with `total` the sum of the weights (the valued ones in list order, then the unvalued
//! ones' count times their weight) and `u` a uniform number in [0, 1) from the learner's
//! generator, it is the first action whose weight, added to those before it, exceeds
//! `u × total`. A state never updated is a draw with no valued action: `⌊u × n⌋`
//! ([`sample_uniform`]).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Boltzmann probabilities of `values` at temperature `tau` (numerically stable).
pub fn boltzmann(values: &[f64], tau: f64) -> Vec<f64> {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = values.iter().map(|&q| weight(q, max, tau)).collect();
    let total: f64 = weights.iter().sum();
    weights.into_iter().map(|w| w / total).collect()
}

/// The unnormalized weight `e^{(q − max)/τ}` of a value `q` under the largest `max`.
/// Rewards are costs, so an unvalued action (Q = 0) is most often the best: e⁰ is exactly
/// 1 for any τ > 0 (a τ of 0 or NaN keeps the NaN it gives).
#[inline]
fn weight(q: f64, max: f64, tau: f64) -> f64 {
    match q == max && tau > 0.0 {
        true => 1.0,
        false => ((q - max) / tau).exp(),
    }
}

/// Where a [`draw`] landed: on the valued action at this index of its list, or on the
/// unvalued action at this position of the state's list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Drawn {
    Valued(usize),
    Unvalued(usize),
}

/// Draws one of a state's `n` actions by its Boltzmann probability at temperature `tau`
/// (the module's definition). `valued` holds the actions with a value in list order,
/// each giving its position in the state's list (below `n`) and its Q by `place`.
/// `largest` is the largest Q of the state's actions, 0 included if an action is
/// unvalued (the learner has it as V(s)). `weights` is scratch.
pub(crate) fn draw<T>(
    n: usize,
    valued: &[T],
    place: impl Fn(&T) -> (usize, f64),
    largest: f64,
    tau: f64,
    weights: &mut Vec<f64>,
    rng: &mut ChaCha8Rng,
) -> Drawn {
    debug_assert!(n > 0, "a draw over no action");
    debug_assert!(
        valued.windows(2).all(|w| place(&w[0]).0 < place(&w[1]).0),
        "valued actions at distinct places, in list order"
    );
    debug_assert!(
        valued.last().is_none_or(|t| place(t).0 < n),
        "within the list"
    );
    weights.clear();
    let mut total = 0.0;
    weights.extend(valued.iter().map(|t| {
        let w = weight(place(t).1, largest, tau);
        total += w;
        w
    }));
    let unvalued = n - valued.len();
    let each = weight(0.0, largest, tau);
    if unvalued > 0 {
        total += unvalued as f64 * each;
    }
    let draw = rng.gen_range(0.0..1.0) * total;
    // The weight of the actions before position `next`.
    let (mut below, mut next) = (0.0, 0);
    for (index, (t, &w)) in valued.iter().zip(weights.iter()).enumerate() {
        let at = place(t).0;
        let run = Run {
            from: next,
            to: at,
            each,
        };
        if let Some(drawn) = run.draw(draw, &mut below) {
            return Drawn::Unvalued(drawn);
        }
        if draw < below + w {
            return Drawn::Valued(index);
        }
        below += w;
        next = at + 1;
    }
    let run = Run {
        from: next,
        to: n,
        each,
    };
    match run.draw(draw, &mut below) {
        Some(drawn) => Drawn::Unvalued(drawn),
        // Rounding left the draw past the last action's end: the last action.
        None if next == n && n > 0 => Drawn::Valued(valued.len() - 1),
        None => Drawn::Unvalued(n.saturating_sub(1)),
    }
}

/// Unvalued actions at positions `from..to`, each of weight `each`.
struct Run {
    from: usize,
    to: usize,
    each: f64,
}

impl Run {
    /// The position the draw lands on in this run, whose first action starts at weight
    /// `below`; None if the draw lies beyond the run, whose weight is then added to
    /// `below`.
    #[inline]
    fn draw(&self, draw: f64, below: &mut f64) -> Option<usize> {
        let length = self.to - self.from;
        if length == 0 {
            return None;
        }
        let end = *below + length as f64 * self.each;
        if draw < end {
            // ⌊(draw − below) / each⌋: a draw at or beyond `below` (as the walk leaves
            // it), and within the run's end however the quotient rounds.
            let within = ((draw - *below) / self.each) as usize; // ≥ 0: rounds down
            return Some(self.from + within.min(length - 1));
        }
        *below = end;
        None
    }
}

/// [`draw`] in a state never updated: every action's weight is 1 and their sum `n`, so
/// the draw lands on `⌊u × n⌋`, with no exponential and nothing listed.
pub(crate) fn sample_uniform(n: usize, rng: &mut ChaCha8Rng) -> usize {
    let quotient = rng.gen_range(0.0..1.0) * n as f64;
    (quotient as usize).min(n.saturating_sub(1)) // ≥ 0: rounds down
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{prop_assert, prop_assert_eq, proptest};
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

    /// The module's definition walked over every action: the first whose weight, added
    /// to those before it in list order, exceeds `u × total`.
    fn walked(values: &[Option<f64>], tau: f64, u: f64) -> usize {
        let largest = values
            .iter()
            .map(|v| v.unwrap_or(0.0))
            .fold(f64::NEG_INFINITY, f64::max);
        let weights: Vec<f64> = values
            .iter()
            .map(|v| weight(v.unwrap_or(0.0), largest, tau))
            .collect();
        let valued: f64 = values
            .iter()
            .zip(&weights)
            .filter_map(|(v, w)| v.map(|_| w))
            .sum();
        let unvalued = values.iter().filter(|v| v.is_none()).count();
        let total = valued + unvalued as f64 * weight(0.0, largest, tau);
        let mut below = 0.0;
        for (i, w) in weights.iter().enumerate() {
            below += w;
            if u * total < below {
                return i;
            }
        }
        values.len() - 1
    }

    /// `values` as [`draw`] takes them: the valued ones, in list order.
    fn valued_of(values: &[Option<f64>]) -> Vec<(usize, f64)> {
        let valued = values.iter().enumerate();
        valued.filter_map(|(i, v)| v.map(|q| (i, q))).collect()
    }

    fn drawn_position(values: &[Option<f64>], tau: f64, rng: &mut ChaCha8Rng) -> usize {
        let valued = valued_of(values);
        let largest = values
            .iter()
            .map(|v| v.unwrap_or(0.0))
            .fold(f64::NEG_INFINITY, f64::max);
        let drawn = draw(
            values.len(),
            &valued,
            |&v| v,
            largest,
            tau,
            &mut Vec::new(),
            rng,
        );
        match drawn {
            Drawn::Valued(index) => {
                assert!(values[valued[index].0].is_some());
                valued[index].0
            }
            Drawn::Unvalued(at) => {
                assert!(values[at].is_none(), "an unvalued position");
                at
            }
        }
    }

    proptest! {
        /// The draw off the valued actions lands where the walk over every action does,
        /// up to rounding (the walk adds the weights in another order): at most one
        /// action apart, and only where the draw lies within rounding of a boundary.
        #[test]
        fn a_draw_off_the_valued_actions_is_the_walk_over_all(
            values in proptest::collection::vec(proptest::option::weighted(0.4, -3.0f64..0.0), 1..50),
            tau in 0.01f64..2.0,
            seed in 0u64..1000,
        ) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut one_draw = rng.clone();
            let u: f64 = one_draw.gen_range(0.0..1.0);
            let position = drawn_position(&values, tau, &mut rng);
            prop_assert_eq!(&rng, &one_draw, "one number drawn, as the walk drew");
            let walk = walked(&values, tau, u);
            if position != walk {
                let near = |u: f64| walked(&values, tau, u);
                let (low, high) = (near(u - 1e-12), near(u + 1e-12));
                prop_assert!((low..=high).contains(&position), "{} against {}", position, walk);
            }
        }

        /// Where the weights are whole numbers the sums are exact, and the draw is the
        /// walk's, bit for bit.
        #[test]
        fn with_exact_weights_the_draw_is_the_walks(
            values in proptest::collection::vec(proptest::option::weighted(0.3, proptest::bool::ANY), 1..60),
            seed in 0u64..1000,
        ) {
            // Every action valued 0 or unvalued: each weighs exactly 1.
            let values: Vec<Option<f64>> = values.iter().map(|v| v.map(|_| 0.0)).collect();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let u: f64 = rng.clone().gen_range(0.0..1.0);
            prop_assert_eq!(drawn_position(&values, 1.0, &mut rng), walked(&values, 1.0, u));
        }
    }

    #[test]
    fn a_state_never_updated_draws_as_one_of_no_valued_action() {
        for n in 1..=64 {
            let mut uniform = ChaCha8Rng::seed_from_u64(n as u64);
            let mut drawing = uniform.clone();
            for _ in 0..200 {
                let none: &[(usize, f64)] = &[];
                let drawn = draw(n, none, |&v| v, 0.0, 0.3, &mut Vec::new(), &mut drawing);
                assert_eq!(
                    Drawn::Unvalued(sample_uniform(n, &mut uniform)),
                    drawn,
                    "{n} actions"
                );
            }
        }
    }

    #[test]
    fn a_draw_without_weights_to_go_by_lands_on_the_last_action() {
        // τ = 0 or NaN makes every weight NaN, and no cumulative weight exceeds the draw:
        // the last action, valued or not, as the walk gave it; no panic.
        for tau in [0.0, f64::NAN] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let valued = [(0usize, -1.0), (2, -0.5)];
            let last_valued = draw(3, &valued, |&v| v, 0.0, tau, &mut Vec::new(), &mut rng);
            assert_eq!(last_valued, Drawn::Valued(1), "τ = {tau}");
            let last_unvalued = draw(4, &valued, |&v| v, 0.0, tau, &mut Vec::new(), &mut rng);
            assert_eq!(last_unvalued, Drawn::Unvalued(3), "τ = {tau}");
        }
    }

    #[test]
    fn a_draw_over_positive_values_weighs_the_unvalued_below_them() {
        // Q = 30 at τ = 0.5: an unvalued action weighs e⁻⁶⁰ against 1, so the valued one
        // is drawn nearly always, and an unvalued one still sometimes at τ = 50.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let valued = [(1usize, 30.0)];
        for _ in 0..1000 {
            let drawn = draw(3, &valued, |&v| v, 30.0, 0.5, &mut Vec::new(), &mut rng);
            assert_eq!(drawn, Drawn::Valued(0));
        }
        let hot = (0..1000).filter(|_| {
            let drawn = draw(3, &valued, |&v| v, 30.0, 50.0, &mut Vec::new(), &mut rng);
            matches!(drawn, Drawn::Unvalued(_))
        });
        assert!(hot.count() > 300, "e^(-0.6) each, against 1");
    }

    #[test]
    fn a_draw_favours_the_best_action_and_spares_none() {
        // Three actions, the middle one valued −1 at τ = 0.5: weights 1, e⁻², 1.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut counts = [0usize; 3];
        for _ in 0..20_000 {
            let valued = [(1usize, -1.0)];
            let at = match draw(3, &valued, |&v| v, 0.0, 0.5, &mut Vec::new(), &mut rng) {
                Drawn::Valued(_) => 1,
                Drawn::Unvalued(at) => at,
            };
            counts[at] += 1;
        }
        let p_middle = (-2.0f64).exp() / (2.0 + (-2.0f64).exp());
        let seen = counts[1] as f64 / 20_000.0;
        assert!((seen - p_middle).abs() < 0.01, "{seen} against {p_middle}");
        assert!(counts[0] > 8_000 && counts[2] > 8_000, "{counts:?}");
    }
}
