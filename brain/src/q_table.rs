//! The Q table of DP (section II, eq. 1): Q(s, a) and the visit count n(s, a) of every
//! pair seen, with `Q = 0` for unseen pairs (Table I).
//!
//! A row holds one state's actions in the order they were first offered. Rows live one
//! after another in a single arena, so that a new state costs no allocation of its own,
//! and a hash index (Fx: a planning model is not an adversary) finds them by key.
//!
//! Within one learning run a state's actions follow from its key (the entity counts
//! and the roles: see [`crate::q_learning::Environment`]), so a row made or checked in
//! the current run *is* the state's action list: its actions need not be computed
//! again, nor compared. A row from an earlier run (a warm start over a different model)
//! is compared with what the state offers now the first time it is met; if it differs it
//! is extended with what it lacks and looked up action by action from then on.

use std::collections::HashMap;
use std::hash::Hash;

use rustc_hash::FxBuildHasher;

#[derive(Clone, Copy)]
struct Entry<A> {
    action: A,
    q: f64,
    visits: u32,
}

/// Where a row's entries lie in the arena, and the run it was last checked in.
#[derive(Clone, Copy)]
struct Span {
    start: usize,
    len: usize,
    run: u64,
    /// The row lists the state's current actions exactly, in order.
    exact: bool,
}

/// A row of the table, as [`QTable::find`] returns it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowId(usize);

/// A Q table, kept between plans so that relearning can warm-start.
pub struct QTable<K, A> {
    index: HashMap<K, RowId, FxBuildHasher>,
    spans: Vec<Span>,
    entries: Vec<Entry<A>>,
    /// The learning run under way: rows checked in it are exact.
    run: u64,
}

impl<K: Clone + Eq + Hash, A: Copy + Eq> Default for QTable<K, A> {
    fn default() -> Self {
        Self {
            index: HashMap::default(),
            spans: Vec::new(),
            entries: Vec::new(),
            run: 0,
        }
    }
}

fn fresh<A>(action: A) -> Entry<A> {
    Entry {
        action,
        q: 0.0,
        visits: 0,
    }
}

impl<K: Clone + Eq + Hash, A: Copy + Eq> QTable<K, A> {
    pub fn states(&self) -> usize {
        self.index.len()
    }

    /// Forgets every row, keeping the memory for the next rows (a plan at scale learns
    /// its regions one after another in one table).
    pub fn clear(&mut self) {
        self.index.clear();
        self.spans.clear();
        self.entries.clear();
    }

    /// Starts a learning run: rows of earlier runs are checked again before they are
    /// trusted. An arena that rows extended after warm starts left mostly behind is
    /// compacted first.
    pub fn begin_run(&mut self) {
        self.run += 1;
        let live: usize = self.spans.iter().map(|s| s.len).sum();
        if self.entries.len() > 2 * live {
            let mut entries = Vec::with_capacity(live);
            for span in &mut self.spans {
                let start = entries.len();
                entries.extend_from_slice(&self.entries[span.start..span.start + span.len]);
                span.start = start;
            }
            self.entries = entries;
        }
    }

    fn row(&self, id: RowId) -> &[Entry<A>] {
        let span = self.spans[id.0];
        &self.entries[span.start..span.start + span.len]
    }

    /// The row of `key`, and the actions the state offers, into `actions`. A row checked
    /// in this run gives them itself; otherwise `offered` writes them, and an earlier
    /// run's row is checked against them.
    pub fn find(
        &mut self,
        key: &K,
        actions: &mut Vec<A>,
        offered: impl FnOnce(&mut Vec<A>),
    ) -> Option<RowId> {
        let Some(&id) = self.index.get(key) else {
            offered(actions);
            return None;
        };
        let span = self.spans[id.0];
        if span.run == self.run && span.exact {
            actions.clear();
            actions.extend(self.row(id).iter().map(|e| e.action));
            return Some(id);
        }
        offered(actions);
        if span.run != self.run {
            let row = self.row(id);
            let exact = row.len() == actions.len()
                && row.iter().zip(actions.iter()).all(|(e, a)| e.action == *a);
            self.spans[id.0] = Span {
                run: self.run,
                exact,
                ..span
            };
        }
        Some(id)
    }

    /// Q(s, a) of every action in `actions` (the state's, as [`QTable::find`] gave them
    /// with `row`), in order, into `values`.
    pub fn values_of(&self, row: Option<RowId>, actions: &[A], values: &mut Vec<f64>) {
        values.clear();
        let Some(id) = row else {
            values.resize(actions.len(), 0.0);
            return;
        };
        let entries = self.row(id);
        if self.spans[id.0].exact {
            values.extend(entries.iter().map(|e| e.q));
        } else {
            values.extend(actions.iter().map(|&a| q_of(entries, a)));
        }
    }

    /// V(s) = max over `actions` of Q(s, a) (eq. 2): 0 for a state never seen, −∞ for a
    /// seen state offered no action.
    pub fn value_of(&self, row: Option<RowId>, actions: &[A]) -> f64 {
        let Some(id) = row else {
            return 0.0;
        };
        let entries = self.row(id);
        if self.spans[id.0].exact {
            entries
                .iter()
                .map(|e| e.q)
                .fold(f64::NEG_INFINITY, f64::max)
        } else {
            let values = actions.iter().map(|&a| q_of(entries, a));
            values.fold(f64::NEG_INFINITY, f64::max)
        }
    }

    /// Updates Q(s, actions[chosen]) towards `target` at the learning rate `alpha(n)` of
    /// its n-th visit (eq. 1). A state without a row gets one; a row lacking some of
    /// `actions` gets them (Q = 0) first. Returns the state's row.
    pub fn update(
        &mut self,
        key: &K,
        row: Option<RowId>,
        actions: &[A],
        chosen: usize,
        target: f64,
        alpha: impl FnOnce(u32) -> f64,
    ) -> RowId {
        let id = match row {
            Some(id) => id,
            None => self.insert(key, actions),
        };
        let span = self.spans[id.0];
        let at = if span.exact {
            span.start + chosen
        } else {
            self.extend(id, actions);
            let span = self.spans[id.0];
            let action = actions[chosen];
            let found = self.row(id).iter().position(|e| e.action == action);
            span.start + found.expect("the row was extended with every current action")
        };
        let entry = &mut self.entries[at];
        entry.visits += 1;
        let alpha = alpha(entry.visits);
        entry.q = (1.0 - alpha) * entry.q + alpha * target;
        id
    }

    fn insert(&mut self, key: &K, actions: &[A]) -> RowId {
        let id = RowId(self.spans.len());
        self.spans.push(Span {
            start: self.entries.len(),
            len: actions.len(),
            run: self.run,
            exact: true,
        });
        self.entries.extend(actions.iter().map(|&a| fresh(a)));
        self.index.insert(key.clone(), id);
        id
    }

    /// Gives row `id` every action of `actions` it lacks, with Q = 0: the row moves to
    /// the arena's end, its old entries left behind until the next run compacts them
    /// (this happens only after a warm start over a different model).
    fn extend(&mut self, id: RowId, actions: &[A]) {
        let lacking: Vec<A> = {
            let row = self.row(id);
            let lacks = |a: &&A| !row.iter().any(|e| e.action == **a);
            actions.iter().filter(lacks).copied().collect()
        };
        if lacking.is_empty() {
            return;
        }
        let span = self.spans[id.0];
        let start = self.entries.len();
        self.entries
            .extend_from_within(span.start..span.start + span.len);
        self.entries.extend(lacking.into_iter().map(fresh));
        self.spans[id.0] = Span {
            start,
            len: self.entries.len() - start,
            ..span
        };
    }

    /// Q(s, a) of every action in `actions`, in order (for reports and tests).
    pub fn values(&self, key: &K, actions: &[A]) -> Vec<f64> {
        let row = self.index.get(key).map(|&id| self.row(id));
        actions
            .iter()
            .map(|&a| row.map_or(0.0, |entries| q_of(entries, a)))
            .collect()
    }
}

fn q_of<A: Copy + Eq>(entries: &[Entry<A>], action: A) -> f64 {
    entries
        .iter()
        .find(|e| e.action == action)
        .map_or(0.0, |e| e.q)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A state offering `offered`, found and updated in `table`.
    fn learn(table: &mut QTable<u8, char>, key: u8, offered: &[char], chosen: usize, target: f64) {
        let mut actions = Vec::new();
        let row = table.find(&key, &mut actions, |a| {
            a.clear();
            a.extend_from_slice(offered);
        });
        table.update(&key, row, &actions, chosen, target, |_| 1.0);
    }

    fn values(table: &mut QTable<u8, char>, key: u8, offered: &[char]) -> Vec<f64> {
        let mut actions = Vec::new();
        let row = table.find(&key, &mut actions, |a| {
            a.clear();
            a.extend_from_slice(offered);
        });
        let mut values = Vec::new();
        table.values_of(row, &actions, &mut values);
        values
    }

    #[test]
    fn unseen_pairs_are_zero_and_updates_follow_eq_1() {
        let mut table: QTable<u8, char> = QTable::default();
        table.begin_run();
        assert_eq!(values(&mut table, 0, &['a', 'b']), vec![0.0, 0.0]);
        assert_eq!(table.value_of(None, &['a', 'b']), 0.0);
        let mut actions = Vec::new();
        let row = table.find(&0, &mut actions, |a| a.extend(['a', 'b']));
        let id = table.update(&0, row, &actions, 1, -4.0, |_| 0.5);
        assert_eq!(table.values(&0, &['a', 'b']), vec![0.0, -2.0]);
        assert_eq!(table.value_of(Some(id), &['a', 'b']), 0.0);
        assert_eq!(table.states(), 1);
    }

    #[test]
    fn a_row_checked_in_this_run_gives_the_actions_itself() {
        let mut table: QTable<u8, char> = QTable::default();
        table.begin_run();
        learn(&mut table, 0, &['a', 'b'], 0, 1.0);
        let mut actions = Vec::new();
        let row = table.find(&0, &mut actions, |_| panic!("not asked again"));
        assert!(row.is_some());
        assert_eq!(actions, vec!['a', 'b']);
    }

    #[test]
    fn a_warm_row_offered_other_actions_keeps_each_actions_value() {
        let mut table: QTable<u8, char> = QTable::default();
        table.begin_run();
        learn(&mut table, 0, &['a', 'b'], 0, 1.0);
        // The next run's model offers b, c, a in this state: a keeps its Q, c is new.
        table.begin_run();
        assert_eq!(values(&mut table, 0, &['b', 'c', 'a']), vec![0.0, 0.0, 1.0]);
        learn(&mut table, 0, &['b', 'c', 'a'], 1, 3.0);
        assert_eq!(values(&mut table, 0, &['c', 'a', 'b']), vec![3.0, 1.0, 0.0]);
        assert_eq!(table.values(&0, &['a', 'b', 'c']), vec![1.0, 0.0, 3.0]);
        let mut actions = Vec::new();
        let row = table.find(&0, &mut actions, |a| a.extend(['b', 'c', 'a']));
        assert_eq!(table.value_of(row, &actions), 3.0);
        // A run whose model offers the old list again trusts the row again.
        table.begin_run();
        assert_eq!(values(&mut table, 1, &['x']), vec![0.0]);
        assert_eq!(values(&mut table, 0, &['a', 'b']), vec![1.0, 0.0]);
    }

    #[test]
    fn extended_rows_keep_their_values_when_the_arena_is_compacted() {
        let mut table: QTable<u16, u16> = QTable::default();
        // Three runs over models that offer one more action each time: every row moves
        // twice, and the arena holds more dead entries than live ones.
        for (offered, chosen, target) in [
            (&[0, 1][..], 1, None),
            (&[2, 0, 1], 0, Some(1.0)),
            (&[3, 2, 0, 1], 0, Some(1.0)),
        ] {
            table.begin_run();
            for key in 0..600 {
                let mut actions = Vec::new();
                let row = table.find(&key, &mut actions, |a| a.extend_from_slice(offered));
                let target = target.unwrap_or(f64::from(key));
                table.update(&key, row, &actions, chosen, target, |_| 1.0);
            }
        }
        assert_eq!(table.entries.len(), 600 * (2 + 3 + 4));
        table.begin_run();
        assert_eq!(table.entries.len(), 600 * 4, "compacted");
        for key in [0, 299, 599] {
            let values = table.values(&key, &[0, 1, 2, 3]);
            assert_eq!(values, vec![0.0, f64::from(key), 1.0, 1.0]);
        }
    }

    #[test]
    fn the_learning_rate_sees_each_pairs_visit_count() {
        let mut table: QTable<u8, char> = QTable::default();
        table.begin_run();
        let mut seen = Vec::new();
        for _ in 0..3 {
            let mut actions = Vec::new();
            let row = table.find(&0, &mut actions, |a| a.push('a'));
            table.update(&0, row, &actions, 0, 0.0, |n| {
                seen.push(n);
                1.0
            });
        }
        assert_eq!(seen, vec![1, 2, 3]);
    }
}
