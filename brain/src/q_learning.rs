//! DP: tabular Q-learning with Boltzmann exploration under a learning budget (section II,
//! eq. 1–4, Table I).
//!
//! `Q(s,a) ← (1 − α) Q(s,a) + α [r + γ V(s')]`, `V(s') = max_a' Q(s',a')` (eq. 1–2), with
//! `Q = 0` for unseen pairs (Table I). Actions are drawn with
//! `Pr(a) = e^{Q(s,a)/τ} / Σ_b e^{Q(s,b)/τ}`. The learning rate may be constant or
//! `α = 1 / (1 + n(s,a))^ω` with ω ∈ (0.5, 1], which satisfies eq. 3 (Σα = ∞, Σα² < ∞).
//! The budget T_b counts episodes (deterministic) or wall-clock time. Q-learning is
//! anytime: the best episode so far is kept and is what the budget's end returns.

use std::collections::HashMap;
use std::hash::Hash;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A learning environment: the internal model pseudo-actions run in.
pub trait Environment: Clone {
    type Key: Clone + Eq + Hash;
    type Action: Copy + Eq + Hash;
    fn key(&self) -> Self::Key;
    /// The actions possible now, in a fixed order (ties between them go to the first).
    fn actions(&self) -> Vec<Self::Action>;
    /// Takes `action`; returns its reward.
    fn step(&mut self, action: Self::Action) -> f64;
    fn is_terminal(&self) -> bool;
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearningRate {
    Constant(f64),
    /// α = 1 / (1 + visits)^ω; ω ∈ (0.5, 1] satisfies eq. 3.
    Visits {
        omega: f64,
    },
}

impl LearningRate {
    /// α at a pair's `n`-th update (n ≥ 1: the visits before it, plus this one).
    pub fn at(self, n: u32) -> f64 {
        match self {
            LearningRate::Constant(a) => a,
            LearningRate::Visits { omega } => 1.0 / (n as f64).powf(omega),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Budget {
    /// Deterministic: this many learning episodes.
    Episodes(u32),
    /// Anytime under a wall-clock limit (not reproducible run to run).
    WallClock(Duration),
}

/// Temperature τ_k = max(min, initial × decay^k) in episode k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Temperature {
    pub initial: f64,
    pub decay: f64,
    pub min: f64,
}

impl Temperature {
    pub fn at(&self, episode: u32) -> f64 {
        (self.initial * self.decay.powi(episode as i32)).max(self.min)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct LearningConfig {
    pub alpha: LearningRate,
    pub gamma: f64,
    pub temperature: Temperature,
    pub budget: Budget,
    /// Steps after which an episode is cut off (guards against endless role switching).
    pub max_steps: usize,
    pub seed: u64,
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self {
            alpha: LearningRate::Visits { omega: 0.8 },
            gamma: 1.0,
            temperature: Temperature {
                initial: 0.5,
                decay: 0.995,
                min: 0.01,
            },
            budget: Budget::Episodes(400),
            max_steps: 200,
            seed: 0,
        }
    }
}

/// The outcome of learning.
#[derive(Debug, Clone, PartialEq)]
pub struct Learned<A> {
    /// π*: the best episode's actions, in order.
    pub best_actions: Vec<A>,
    pub best_return: f64,
    pub episodes: u32,
    pub updates: u64,
    /// Distinct states in the Q table.
    pub q_states: usize,
}

/// Boltzmann probabilities of `values` at temperature `tau` (numerically stable).
pub fn boltzmann(values: &[f64], tau: f64) -> Vec<f64> {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = values.iter().map(|q| ((q - max) / tau).exp()).collect();
    let total: f64 = weights.iter().sum();
    weights.into_iter().map(|w| w / total).collect()
}

fn sample(probabilities: &[f64], rng: &mut ChaCha8Rng) -> usize {
    let mut draw = rng.gen_range(0.0..1.0);
    for (i, p) in probabilities.iter().enumerate() {
        if draw < *p {
            return i;
        }
        draw -= p;
    }
    probabilities.len() - 1
}

struct Entry<A> {
    action: A,
    q: f64,
    visits: u32,
}

/// A Q table, kept between plans so that relearning can warm-start.
pub struct QTable<K, A> {
    rows: HashMap<K, Vec<Entry<A>>>,
}

impl<K: Clone + Eq + Hash, A: Copy + Eq + Hash> Default for QTable<K, A> {
    fn default() -> Self {
        Self {
            rows: HashMap::new(),
        }
    }
}

impl<K: Clone + Eq + Hash, A: Copy + Eq + Hash> QTable<K, A> {
    pub fn states(&self) -> usize {
        self.rows.len()
    }

    /// The row of `key`, extended with any action not seen before (Q = 0).
    fn row(&mut self, key: &K, actions: &[A]) -> &mut Vec<Entry<A>> {
        let row = self.rows.entry(key.clone()).or_default();
        for &action in actions {
            if !row.iter().any(|e| e.action == action) {
                row.push(Entry {
                    action,
                    q: 0.0,
                    visits: 0,
                });
            }
        }
        row
    }

    fn value(&self, key: &K, actions: &[A]) -> f64 {
        let Some(row) = self.rows.get(key) else {
            return 0.0;
        };
        actions
            .iter()
            .map(|a| row.iter().find(|e| e.action == *a).map_or(0.0, |e| e.q))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Q(s, a) of every action in `actions`, in order.
    pub fn values(&self, key: &K, actions: &[A]) -> Vec<f64> {
        let row = self.rows.get(key);
        actions
            .iter()
            .map(|a| {
                row.and_then(|r| r.iter().find(|e| e.action == *a))
                    .map_or(0.0, |e| e.q)
            })
            .collect()
    }
}

/// Learns on copies of `start` until the budget ends (Table I's inner loop).
pub fn learn<E: Environment>(
    start: &E,
    config: &LearningConfig,
    table: &mut QTable<E::Key, E::Action>,
) -> Learned<E::Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let began = Instant::now();
    let mut best = Learned {
        best_actions: Vec::new(),
        best_return: f64::NEG_INFINITY,
        episodes: 0,
        updates: 0,
        q_states: 0,
    };
    loop {
        let more = match config.budget {
            Budget::Episodes(n) => best.episodes < n,
            Budget::WallClock(limit) => best.episodes == 0 || began.elapsed() < limit,
        };
        if !more {
            break;
        }
        let tau = config.temperature.at(best.episodes);
        let (actions, total, updates) = episode(start, config, table, tau, &mut rng);
        best.episodes += 1;
        best.updates += updates;
        if total > best.best_return {
            best.best_return = total;
            best.best_actions = actions;
        }
    }
    best.q_states = table.states();
    best
}

fn episode<E: Environment>(
    start: &E,
    config: &LearningConfig,
    table: &mut QTable<E::Key, E::Action>,
    tau: f64,
    rng: &mut ChaCha8Rng,
) -> (Vec<E::Action>, f64, u64) {
    let mut env = start.clone();
    let mut taken = Vec::new();
    let mut total = 0.0;
    while !env.is_terminal() && taken.len() < config.max_steps {
        let actions = env.actions();
        if actions.is_empty() {
            break;
        }
        let key = env.key();
        let probabilities = boltzmann(&table.values(&key, &actions), tau);
        let action = actions[sample(&probabilities, rng)];
        let reward = env.step(action);
        let next = if env.is_terminal() {
            0.0
        } else {
            table.value(&env.key(), &env.actions())
        };
        let entry = table
            .row(&key, &actions)
            .iter_mut()
            .find(|e| e.action == action)
            .expect("row holds every current action");
        entry.visits += 1;
        let alpha = config.alpha.at(entry.visits);
        entry.q = (1.0 - alpha) * entry.q + alpha * (reward + config.gamma * next);
        taken.push(action);
        total += reward;
    }
    if !env.is_terminal() {
        total = f64::NEG_INFINITY; // cut off: not a plan
    }
    let updates = taken.len() as u64;
    (taken, total, updates)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A corridor of `length` cells: "step" moves one cell for −1, "leap" jumps to the end
    /// for −(length + 2). The optimum is to step all the way: return −length.
    #[derive(Clone)]
    struct Corridor {
        at: u32,
        length: u32,
    }

    impl Environment for Corridor {
        type Key = u32;
        type Action = u8;
        fn key(&self) -> u32 {
            self.at
        }
        fn actions(&self) -> Vec<u8> {
            vec![0, 1]
        }
        fn step(&mut self, action: u8) -> f64 {
            if action == 0 {
                self.at += 1;
                -1.0
            } else {
                let cost = (self.length + 2) as f64;
                self.at = self.length;
                -cost
            }
        }
        fn is_terminal(&self) -> bool {
            self.at >= self.length
        }
    }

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
    fn q_learning_finds_the_corridors_optimum_and_q_converges() {
        let start = Corridor { at: 0, length: 6 };
        let config = LearningConfig {
            budget: Budget::Episodes(300),
            temperature: Temperature {
                initial: 2.0,
                decay: 0.98,
                min: 0.05,
            },
            ..LearningConfig::default()
        };
        let mut table = QTable::default();
        let learned = learn(&start, &config, &mut table);
        assert_eq!(learned.best_return, -6.0);
        assert_eq!(learned.best_actions, vec![0; 6]);
        let q = table.values(&0, &[0, 1]);
        assert!((q[0] + 6.0).abs() < 0.5, "Q(0, step) → −6, got {}", q[0]);
        assert!(q[0] > q[1]);
    }

    #[test]
    fn learning_is_deterministic_for_a_seed() {
        let start = Corridor { at: 0, length: 5 };
        let config = LearningConfig {
            budget: Budget::Episodes(50),
            seed: 4,
            ..LearningConfig::default()
        };
        let a = learn(&start, &config, &mut QTable::default());
        let b = learn(&start, &config, &mut QTable::default());
        assert_eq!(a, b);
    }

    #[test]
    fn a_visit_count_learning_rate_satisfies_eq_3() {
        // Σα diverges and Σα² converges for ω ∈ (0.5, 1]: the partial sums of the
        // learner's own α grow without bound, and their squares' tail stays small.
        let alpha = LearningRate::Visits { omega: 0.8 };
        let partial = |square: bool, n: u32| {
            (1..=n)
                .map(|k| {
                    if square {
                        alpha.at(k).powi(2)
                    } else {
                        alpha.at(k)
                    }
                })
                .sum::<f64>()
        };
        assert_eq!(alpha.at(1), 1.0, "the first update takes the target whole");
        assert!(partial(false, 100_000) > 2.0 * partial(false, 1_000));
        assert!(partial(true, 100_000) - partial(true, 1_000) < 0.03);
    }

    /// One step to the end, rewarded by how often it was taken before: episode k (from
    /// 1) earns k, so the Q-value shows which α each update used.
    #[derive(Clone)]
    struct Counting(std::rc::Rc<std::cell::Cell<u32>>, bool);

    impl Environment for Counting {
        type Key = ();
        type Action = ();
        fn key(&self) {}
        fn actions(&self) -> Vec<()> {
            vec![()]
        }
        fn step(&mut self, _: ()) -> f64 {
            self.1 = true;
            self.0.set(self.0.get() + 1);
            self.0.get() as f64
        }
        fn is_terminal(&self) -> bool {
            self.1
        }
    }

    #[test]
    fn the_learner_updates_q_with_the_visit_count_rate() {
        let alpha = LearningRate::Visits { omega: 0.8 };
        let config = LearningConfig {
            alpha,
            budget: Budget::Episodes(3),
            ..LearningConfig::default()
        };
        let mut table = QTable::default();
        learn(&Counting(Default::default(), false), &config, &mut table);
        // Q₁ = 1 (α = 1), then Q ← (1 − αₙ) Q + αₙ n for n = 2, 3.
        let mut expected = 1.0;
        for n in 2..=3u32 {
            expected = (1.0 - alpha.at(n)) * expected + alpha.at(n) * n as f64;
        }
        let q = table.values(&(), &[()])[0];
        assert!((q - expected).abs() < 1e-12, "Q = {q}, expected {expected}");
        assert!(q > 1.0 && q < 3.0);
    }
}
