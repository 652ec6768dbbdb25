//! DP: tabular Q-learning with Boltzmann exploration under a learning budget (section II,
//! eq. 1–4, Table I).
//!
//! `Q(s,a) ← (1 − α) Q(s,a) + α [r + γ V(s')]`, `V(s') = max_a' Q(s',a')` (eq. 1–2), with
//! `Q = 0` for unseen pairs (Table I). Actions are drawn with
//! `Pr(a) = e^{Q(s,a)/τ} / Σ_b e^{Q(s,b)/τ}`. The learning rate may be constant or
//! `α = 1 / (1 + n(s,a))^ω` with ω ∈ (0.5, 1], which satisfies eq. 3 (Σα = ∞, Σα² < ∞).
//! The budget T_b counts episodes (deterministic) or wall-clock time. Q-learning is
//! anytime: the best episode so far is kept and is what the budget's end returns.

use std::hash::Hash;
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use crate::boltzmann::boltzmann;
use crate::boltzmann::{self, sample_uniform, Drawn};
pub use crate::q_table::QTable;
use crate::q_table::{Offered, RowId};

/// A learning environment: the internal model pseudo-actions run in.
///
/// The actions are written into buffers the learner keeps, so that a step allocates
/// nothing; the key is read where the environment keeps it, and copied only into the
/// table, for a state met for the first time.
///
/// Within one learning run (one [`learn`] from one start), the actions a state offers
/// must be a function of its key: two states of one key offer the same list. So the
/// learner counts a state's actions once a run, and in a state it updated before it reads
/// the values off the places its table keeps, listing nothing. An environment that breaks
/// this would have the learner draw over a stale count and update another action's
/// value: debug builds check it at every step.
pub trait Environment: Clone {
    type Key: Clone + Eq + Hash;
    type Action: Copy + Eq;
    /// The current state's key.
    fn key(&self) -> &Self::Key;
    /// Writes the actions possible now into `actions` (cleared first): distinct, in a
    /// fixed order (ties between them go to the first).
    fn write_actions(&self, actions: &mut Vec<Self::Action>);
    /// How many actions [`Environment::write_actions`] would write now. The learner
    /// needs only this once a run for each state, and the action it drew
    /// ([`Environment::nth_action`]), listing only a state an earlier run updated, once:
    /// an environment that can tell them without listing overrides both. By default
    /// they list into `actions`.
    fn count_actions(&self, actions: &mut Vec<Self::Action>) -> usize {
        self.write_actions(actions);
        actions.len()
    }
    /// The action at position `n` (below the count) of the list
    /// [`Environment::write_actions`] would write now; `actions` is a buffer to list
    /// into.
    fn nth_action(&self, n: usize, actions: &mut Vec<Self::Action>) -> Self::Action {
        self.write_actions(actions);
        actions[n]
    }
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

impl Budget {
    /// This budget shared by `parts` learning passes: each keeps the episodes (they are
    /// a budget per pass) and gets its share of a wall-clock limit.
    pub fn shared_by(self, parts: usize) -> Budget {
        match self {
            Budget::Episodes(n) => Budget::Episodes(n),
            Budget::WallClock(limit) => Budget::WallClock(limit / parts.max(1) as u32),
        }
    }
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
    /// The most (state, action) pairs a run lets its table reach, whatever its budget:
    /// once the table holds this many, the run ends after the episode under way (which
    /// adds at most `max_steps`). The bound on every table's memory ([`MAX_PAIRS`]).
    pub max_pairs: usize,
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
            max_pairs: MAX_PAIRS,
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

/// The default [`LearningConfig::max_pairs`], 2²⁰ pairs: about 100 MB of table at most
/// (32 bytes a pair and, at worst, a row of about 70 for each; up to twice that while a
/// vector grows: docs/PERFORMANCE.md, "Memory: every table bounded"). The default
/// budget's runs make a few thousand pairs per region, and the largest episode budget
/// the flags accept stays well under it; a long wall-clock budget is what can reach it.
pub const MAX_PAIRS: usize = 1 << 20;

/// The most updates a learning run makes room for at once (about 7 MB of table): the
/// default budget's runs need a tenth of it (docs/PERFORMANCE.md, "The learner's third
/// pass"); a far larger budget grows its table as it goes. A wall-clock budget, whose
/// episodes are not counted ahead, always does.
const RESERVED_UPDATES: usize = 1 << 16;

/// The learning rate of the first [`RATES`] visits, computed once per run.
const RATES: usize = 64;

/// The buffers one learning run reuses from step to step.
struct Scratch<A> {
    actions: Vec<A>,
    /// The valued actions the current state offers, in list order, and the next
    /// state's.
    valued: Vec<Offered<A>>,
    next_valued: Vec<Offered<A>>,
    weights: Vec<f64>,
    /// The episode's actions so far: one buffer for every episode, copied out only when
    /// an episode is the best so far.
    taken: Vec<A>,
    /// `rates[n - 1]` = α at the n-th visit, for n ≤ [`RATES`].
    rates: Vec<f64>,
    /// How many actions each row's state offers in this run, by row ([`UNCOUNTED`] for
    /// a row the run has not entered).
    counts: Vec<u32>,
}

/// A row this run has not entered.
const UNCOUNTED: u32 = u32::MAX;

impl<A> Scratch<A> {
    fn new(alpha: LearningRate) -> Self {
        Self {
            actions: Vec::new(),
            valued: Vec::new(),
            next_valued: Vec::new(),
            weights: Vec::new(),
            taken: Vec::new(),
            rates: (1..=RATES as u32).map(|n| alpha.at(n)).collect(),
            counts: Vec::new(),
        }
    }

    fn alpha(&self, alpha: LearningRate, n: u32) -> f64 {
        match self.rates.get(n as usize - 1) {
            Some(&rate) => rate,
            None => alpha.at(n),
        }
    }
}

/// Learns on copies of `start` until the budget ends (Table I's inner loop).
pub fn learn<E: Environment>(
    start: &E,
    config: &LearningConfig,
    table: &mut QTable<E::Key, E::Action>,
) -> Learned<E::Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut scratch = Scratch::new(config.alpha);
    let mut env = start.clone();
    let began = Instant::now();
    let mut best = Learned {
        best_actions: Vec::new(),
        best_return: f64::NEG_INFINITY,
        episodes: 0,
        updates: 0,
        q_states: 0,
    };
    loop {
        let within_budget = match config.budget {
            Budget::Episodes(n) => best.episodes < n,
            Budget::WallClock(limit) => best.episodes == 0 || began.elapsed() < limit,
        };
        let room = best.episodes == 0 || table.pairs() < config.max_pairs;
        let more = within_budget && room;
        if !more {
            break;
        }
        let tau = config.temperature.at(best.episodes);
        env.clone_from(start);
        let total = episode(&mut env, config, table, tau, &mut rng, &mut scratch);
        best.episodes += 1;
        best.updates += scratch.taken.len() as u64;
        if let (1, Budget::Episodes(n)) = (best.episodes, config.budget) {
            // Room for the rest of the budget, if its episodes are as long as the first;
            // past `RESERVED_UPDATES` the table grows as it goes.
            let rest = (n as usize - 1).saturating_mul(scratch.taken.len());
            table.reserve(rest.min(RESERVED_UPDATES));
        }
        if total > best.best_return {
            best.best_return = total;
            best.best_actions.clone_from(&scratch.taken);
        }
    }
    best.q_states = table.states();
    best
}

/// What the learner knows of the state it is in: its row, how many actions it offers,
/// and whether `s.valued` holds the row's valued actions (found for V(s') a step
/// before, and not changed since: a step back into the same state has updated them).
#[derive(Clone, Copy)]
struct Here {
    row: RowId,
    count: usize,
    /// V(s), the largest Q (0 included if an action is unvalued), if `s.valued` holds
    /// the row's valued actions.
    valued: Option<f64>,
}

/// How many actions the state of `row` (the environment's now) offers: counted once a
/// run. A row an earlier run updated has its entries placed in this run's list first.
fn count_of<E: Environment>(
    env: &E,
    table: &mut QTable<E::Key, E::Action>,
    row: RowId,
    s: &mut Scratch<E::Action>,
) -> usize {
    match s.counts.get(row.index()) {
        Some(&count) if count != UNCOUNTED => {
            debug_assert_eq!(
                count as usize,
                env.count_actions(&mut s.actions),
                "a state's actions are a function of its key within a run"
            );
            count as usize
        }
        _ => first_count(env, table, row, s),
    }
}

/// [`count_of`] for a row the run enters for the first time (most rows are entered
/// once: a new state).
fn first_count<E: Environment>(
    env: &E,
    table: &mut QTable<E::Key, E::Action>,
    row: RowId,
    s: &mut Scratch<E::Action>,
) -> usize {
    let count = match table.is_updated(row) {
        true => {
            env.write_actions(&mut s.actions);
            table.reslot(row, &s.actions);
            s.actions.len()
        }
        false => env.count_actions(&mut s.actions),
    };
    if s.counts.len() <= row.index() {
        s.counts.resize(row.index() + 1, UNCOUNTED);
    }
    s.counts[row.index()] = u32::try_from(count).expect("fewer than 2^32 - 1 actions");
    count
}

/// The action the learner takes in the current state (Boltzmann over its values, or
/// uniform in a state never updated), and its position in the state's list; None if the
/// state offers none.
fn choose<E: Environment>(
    env: &E,
    table: &QTable<E::Key, E::Action>,
    here: Here,
    tau: f64,
    rng: &mut ChaCha8Rng,
    s: &mut Scratch<E::Action>,
) -> Option<(usize, E::Action)> {
    if here.count == 0 {
        return None;
    }
    if !table.is_updated(here.row) {
        let chosen = sample_uniform(here.count, rng);
        return Some((chosen, env.nth_action(chosen, &mut s.actions)));
    }
    let largest = here
        .valued
        .unwrap_or_else(|| table.offered(here.row, here.count, &mut s.valued));
    let place = |o: &Offered<E::Action>| (o.slot as usize, o.q);
    let drawn = boltzmann::draw(
        here.count,
        &s.valued,
        place,
        largest,
        tau,
        &mut s.weights,
        rng,
    );
    Some(match drawn {
        Drawn::Valued(index) => (s.valued[index].slot as usize, s.valued[index].action),
        Drawn::Unvalued(at) => (at, env.nth_action(at, &mut s.actions)),
    })
}

/// V(s') of the next state, whose row is `next` (eq. 2), if the table updated it, with
/// its valued actions now in `s.next_valued` (Boltzmann needs them, and V(s'), when the
/// learner moves on into the state); None for a state never updated, whose V(s') is 0.
fn value_of_next<K: Clone + Eq + Hash, A: Copy + Eq>(
    table: &QTable<K, A>,
    next: RowId,
    count: usize,
    s: &mut Scratch<A>,
) -> Option<f64> {
    table
        .is_updated(next)
        .then(|| table.offered(next, count, &mut s.next_valued))
}

/// One episode from `env`, a copy of the start; returns its return (−∞ if cut off) and
/// leaves its actions, one update each, in `scratch.taken`.
fn episode<E: Environment>(
    env: &mut E,
    config: &LearningConfig,
    table: &mut QTable<E::Key, E::Action>,
    tau: f64,
    rng: &mut ChaCha8Rng,
    scratch: &mut Scratch<E::Action>,
) -> f64 {
    let mut total = 0.0;
    let s = scratch;
    s.taken.clear();
    let row = table.row_of(env.key());
    let mut here = Here {
        row,
        count: count_of(env, table, row, s),
        valued: None,
    };
    while !env.is_terminal() && s.taken.len() < config.max_steps {
        let Some((chosen, action)) = choose(env, table, here, tau, rng, s) else {
            break;
        };
        let reward = env.step(action);
        let next_row = match env.is_terminal() {
            true => None,
            false => {
                let row = table.row_of(env.key());
                Some((row, count_of(env, table, row, s)))
            }
        };
        let next = next_row.and_then(|(row, count)| value_of_next(table, row, count, s));
        let target = reward + config.gamma * next.unwrap_or(0.0);
        let alpha = |n| s.alpha(config.alpha, n);
        // A step back into the same state finds the row it updates here: its next turn
        // sees the update, in values read again.
        table.update(here.row, (action, chosen), target, alpha);
        s.taken.push(action);
        total += reward;
        let Some((next_row, count)) = next_row else {
            break; // the end
        };
        std::mem::swap(&mut s.valued, &mut s.next_valued);
        here = Here {
            row: next_row,
            count,
            valued: next.filter(|_| next_row != here.row),
        };
    }
    if !env.is_terminal() {
        total = f64::NEG_INFINITY; // cut off: not a plan
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::strategy::Strategy;
    use std::collections::{HashMap, HashSet};
    use std::rc::Rc;

    /// A small decision process with `next[s][a]` and `reward[s][a]` (state s offers the
    /// actions 0..next[s].len()), whose steps often lead back into the same state.
    #[derive(Clone, Debug)]
    struct Process {
        at: u8,
        next: Rc<Vec<Vec<u8>>>,
        reward: Rc<Vec<Vec<f64>>>,
        terminal: Rc<Vec<bool>>,
        /// Lists a state's actions last first.
        reversed: bool,
    }

    impl Environment for Process {
        type Key = u8;
        type Action = u8;
        fn key(&self) -> &u8 {
            &self.at
        }
        fn write_actions(&self, actions: &mut Vec<u8>) {
            actions.clear();
            let offered = 0..self.next[usize::from(self.at)].len() as u8;
            match self.reversed {
                true => actions.extend(offered.rev()),
                false => actions.extend(offered),
            }
        }
        fn step(&mut self, action: u8) -> f64 {
            let (at, action) = (usize::from(self.at), usize::from(action));
            self.at = self.next[at][action];
            self.reward[at][action]
        }
        fn is_terminal(&self) -> bool {
            self.terminal[usize::from(self.at)]
        }
    }

    /// What a learning run leaves: π*, its return and the updates.
    type Outcome = (Vec<u8>, f64, u64);

    /// What a plain learner knows: Q and the visits of every pair updated, and the
    /// states updated.
    #[derive(Default)]
    struct Known {
        q: HashMap<(u8, u8), (f64, u32)>,
        updated: HashSet<u8>,
    }

    /// Table I's learner written plainly, a map of pairs and nothing kept from step to
    /// step but what `known` holds (from an earlier run, for a warm start), with the same
    /// draws: what `learn` must compute, bit for bit.
    fn plainly(start: &Process, config: &LearningConfig, known: &mut Known) -> Outcome {
        let Budget::Episodes(episodes) = config.budget else {
            unreachable!("an episode budget")
        };
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let Known { q, updated } = known;
        let (mut best, mut best_return, mut updates) = (Vec::new(), f64::NEG_INFINITY, 0);
        let list = |env: &Process| {
            let mut actions = Vec::new();
            env.write_actions(&mut actions);
            actions
        };
        // The valued actions of state `s`, in list order, and the largest Q (0 included
        // for an action without a value).
        let valued = |q: &HashMap<(u8, u8), (f64, u32)>, s: u8, actions: &[u8]| {
            let value = |(i, a): (usize, &u8)| q.get(&(s, *a)).map(|&(v, _)| (i, v));
            let valued: Vec<(usize, f64)> = actions.iter().enumerate().filter_map(value).collect();
            let unvalued = valued.len() < actions.len();
            let largest = valued
                .iter()
                .map(|&(_, v)| v)
                .fold(f64::NEG_INFINITY, f64::max);
            let largest = if unvalued { largest.max(0.0) } else { largest };
            (valued, largest)
        };
        for episode in 0..episodes {
            let tau = config.temperature.at(episode);
            let mut env = start.clone();
            let (mut taken, mut total) = (Vec::new(), 0.0);
            while !env.is_terminal() && taken.len() < config.max_steps {
                let (s, actions) = (env.at, list(&env));
                if actions.is_empty() {
                    break;
                }
                let chosen = match updated.contains(&s) {
                    false => sample_uniform(actions.len(), &mut rng),
                    true => {
                        let (valued, largest) = valued(q, s, &actions);
                        let n = actions.len();
                        let place = |&v: &(usize, f64)| v;
                        let scratch = &mut Vec::new();
                        match boltzmann::draw(n, &valued, place, largest, tau, scratch, &mut rng) {
                            Drawn::Valued(index) => valued[index].0,
                            Drawn::Unvalued(at) => at,
                        }
                    }
                };
                let reward = env.step(actions[chosen]);
                let next = match env.is_terminal() || !updated.contains(&env.at) {
                    true => 0.0,
                    false => valued(q, env.at, &list(&env)).1,
                };
                let entry = q.entry((s, actions[chosen])).or_insert((0.0, 0));
                entry.1 += 1;
                let alpha = config.alpha.at(entry.1);
                entry.0 = (1.0 - alpha) * entry.0 + alpha * (reward + config.gamma * next);
                updated.insert(s);
                taken.push(actions[chosen]);
                total += reward;
            }
            updates += taken.len() as u64;
            if !env.is_terminal() {
                total = f64::NEG_INFINITY;
            }
            if total > best_return {
                (best, best_return) = (taken, total);
            }
        }
        (best, best_return, updates)
    }

    /// A process of up to five states from proptest's description of each: its actions
    /// (where each leads, and its reward) and whether it is terminal.
    fn process(states: &[(Vec<(u8, f64)>, bool)], reversed: bool) -> Process {
        let n = states.len() as u8;
        let next = states
            .iter()
            .map(|(acts, _)| acts.iter().map(|&(to, _)| to % n).collect());
        let reward = states
            .iter()
            .map(|(acts, _)| acts.iter().map(|&(_, r)| r).collect());
        let terminal = states.iter().map(|&(_, terminal)| terminal).collect();
        Process {
            at: 0,
            next: Rc::new(next.collect()),
            reward: Rc::new(reward.collect()),
            terminal: Rc::new(terminal),
            reversed,
        }
    }

    fn states() -> impl Strategy<Value = Vec<(Vec<(u8, f64)>, bool)>> {
        proptest::collection::vec(
            (
                proptest::collection::vec((0u8..5, -2.0f64..0.0), 0..4),
                proptest::bool::weighted(0.2),
            ),
            1..6,
        )
    }

    proptest::proptest! {
        /// The learner, with what it keeps from step to step (a state's row, its count
        /// of actions, its valued actions found a step before), learns what the plain
        /// learner learns, on processes that return into the state they leave, dead ends
        /// included; and so does a second run on the same table over another process,
        /// whose states offer other actions, listed the other way round (a warm start).
        #[test]
        fn the_learner_is_table_i_written_plainly(
            first in states(),
            second in states(),
            seed in 0u64..1000,
            initial in 0.05f64..2.0,
        ) {
            let config = LearningConfig {
                budget: Budget::Episodes(40),
                max_steps: 12,
                seed,
                temperature: Temperature { initial, decay: 0.95, min: 0.01 },
                ..LearningConfig::default()
            };
            let (mut table, mut known) = (QTable::default(), Known::default());
            for start in [process(&first, false), process(&second, true)] {
                let learned = learn(&start, &config, &mut table);
                let (best, best_return, updates) = plainly(&start, &config, &mut known);
                proptest::prop_assert_eq!(&learned.best_actions, &best);
                proptest::prop_assert_eq!(learned.best_return.to_bits(), best_return.to_bits());
                proptest::prop_assert_eq!(learned.updates, updates);
                proptest::prop_assert_eq!(learned.q_states, known.updated.len());
                for (&(s, a), &(v, _)) in &known.q {
                    let learned = table.values(&s, &[a])[0];
                    proptest::prop_assert_eq!(learned.to_bits(), v.to_bits(), "Q({}, {})", s, a);
                }
            }
        }
    }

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
        fn key(&self) -> &u32 {
            &self.at
        }
        fn write_actions(&self, actions: &mut Vec<u8>) {
            actions.clear();
            actions.extend([0, 1]);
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

    /// A binary tree as deep as an episode goes: every node is a state, numbered as in
    /// a heap (the root 1, a node n's children 2n and 2n + 1), so that a random walk of
    /// 50 steps reaches states no earlier episode did, and a run's table grows by about
    /// an episode's steps each episode.
    #[derive(Clone)]
    struct Tree {
        node: u64,
    }

    impl Environment for Tree {
        type Key = u64;
        type Action = u8;
        fn key(&self) -> &u64 {
            &self.node
        }
        fn write_actions(&self, actions: &mut Vec<u8>) {
            actions.clear();
            actions.extend([0, 1]);
        }
        fn step(&mut self, branch: u8) -> f64 {
            self.node = 2 * self.node + branch as u64;
            -1.0
        }
        fn is_terminal(&self) -> bool {
            false
        }
    }

    #[test]
    fn a_run_ends_once_its_table_holds_max_pairs_whatever_its_budget() {
        let episodes = LearningConfig {
            budget: Budget::Episodes(10_000),
            max_steps: 50,
            max_pairs: 500,
            ..LearningConfig::default()
        };
        // A wall-clock budget is not counted ahead: the cap is all that bounds its
        // table. Were it not kept, this run would learn for a minute, and fail below.
        let wall_clock = LearningConfig {
            budget: Budget::WallClock(Duration::from_secs(60)),
            ..episodes.clone()
        };
        for config in [episodes, wall_clock] {
            let mut table = QTable::default();
            let learned = learn(&Tree { node: 1 }, &config, &mut table);
            let budget = config.budget;
            assert!(table.pairs() >= config.max_pairs, "{budget:?}");
            // The episode under way when the cap is reached is finished, no other.
            assert!(
                table.pairs() < config.max_pairs + config.max_steps,
                "{budget:?}: {} pairs",
                table.pairs()
            );
            assert!(learned.episodes < 100, "{budget:?}: {}", learned.episodes);
        }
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
        fn key(&self) -> &() {
            &()
        }
        fn write_actions(&self, actions: &mut Vec<()>) {
            actions.clear();
            actions.push(());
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
