//! The Q table of DP (section II, eq. 1): Q(s, a) and the visit count n(s, a) of every
//! pair updated so far; every other pair has Q = 0 and no visit (Table I).
//!
//! A state's row keeps only the actions it was updated on. A learning run updates one
//! pair a step, so the table grows by at most one entry a step, however many actions a
//! state offers (up to 45 on the default field, more at scale), and a state first met
//! costs nothing until it is updated. The entries of every row live in one arena, each
//! row a chain through it, so that a new pair costs no allocation of its own. The rows'
//! keys, with their hashes, are kept in the order the rows were made, and a hash index of
//! row numbers (Fx: a planning model is not an adversary) finds them: a new row writes
//! four bytes into the index and its key at the end of a list, rather than the key into a
//! slot of an index sixteen times larger, whose every new slot is a cache miss
//! (docs/PERFORMANCE.md, "The learner's fifth pass"). Growing hashes no key again.
//!
//! The learner asks for a state's row as it enters the state ([`QTable::row_of`]): a
//! state met for the first time gets its row then, empty, in the same probe of the index
//! that found none, and its key is copied once, into the table. A row that holds no
//! entry is a state never updated, like a state without a row: Q = 0 everywhere, and it
//! does not count among the table's states.
//!
//! An entry names its action, so a row learned over one model serves a warm start over
//! another (relearning): each action the state still offers keeps its value, and one it
//! did not offer before is 0.

use std::hash::{BuildHasher, Hash};

use hashbrown::HashTable;
use rustc_hash::FxBuildHasher;

/// The end of a row's chain.
const END: u32 = u32::MAX;

#[derive(Clone, Copy)]
struct Entry<A> {
    action: A,
    q: f64,
    visits: u32,
    /// Where `action` stood in the state's action list when the entry was made. Within
    /// a learning run a state offers the same list every time, so this finds the action
    /// in one comparison; after a warm start over another model it may not, and the
    /// action is then searched for.
    slot: u32,
    /// The row's next entry, or [`END`].
    next: u32,
}

impl<A: Copy + Eq> Entry<A> {
    /// The position of this entry's action in `actions`, if the state offers it.
    /// Inlined into every walk of a row, which calls it for each of the row's entries.
    #[inline(always)]
    fn position_in(&self, actions: &[A]) -> Option<usize> {
        let slot = self.slot as usize;
        if actions.get(slot) == Some(&self.action) {
            return Some(slot);
        }
        actions.iter().position(|&a| a == self.action)
    }
}

/// A row of the table, as [`QTable::row_of`] and [`QTable::row`] return it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowId(u32);

/// A Q table, kept between plans so that relearning can warm-start.
pub struct QTable<K, A> {
    /// The rows, by their keys' hashes.
    index: HashTable<RowId>,
    /// Each row's key and its hash, by row.
    keys: Vec<(K, u64)>,
    /// The first entry of each row, or [`END`].
    heads: Vec<u32>,
    entries: Vec<Entry<A>>,
    /// The rows that hold an entry: the states updated at least once.
    updated: usize,
}

impl<K: Clone + Eq + Hash, A: Copy + Eq> Default for QTable<K, A> {
    fn default() -> Self {
        Self {
            index: HashTable::new(),
            keys: Vec::new(),
            heads: Vec::new(),
            entries: Vec::new(),
            updated: 0,
        }
    }
}

/// The entries of one row, newest first, with their arena positions.
struct Chain<'t, A> {
    entries: &'t [Entry<A>],
    at: u32,
}

impl<'t, A> Iterator for Chain<'t, A> {
    type Item = (usize, &'t Entry<A>);
    fn next(&mut self) -> Option<(usize, &'t Entry<A>)> {
        let at = self.at as usize;
        let entry = self.entries.get(at)?;
        self.at = entry.next;
        Some((at, entry))
    }
}

impl<K: Clone + Eq + Hash, A: Copy + Eq> QTable<K, A> {
    /// The states updated at least once.
    pub fn states(&self) -> usize {
        self.updated
    }

    /// The (state, action) pairs updated at least once: the table's size.
    pub fn pairs(&self) -> usize {
        self.entries.len()
    }

    /// Forgets every row, keeping the memory for the next rows (a pass of a plan at scale
    /// learns its regions one after another in one table).
    pub fn clear(&mut self) {
        self.index.clear();
        self.keys.clear();
        self.heads.clear();
        self.entries.clear();
        self.updated = 0;
    }

    /// Room for `updates` more updates: as many new pairs at most, and as many new rows
    /// (a state entered but never updated, an episode's last, has a row too: a few more).
    /// A table grown a step at a time is copied about a dozen times over a learning run
    /// (and its index rehashed as often), which cost the learner a third of its time on
    /// the default scenario (docs/PERFORMANCE.md, "The learner's third pass").
    pub fn reserve(&mut self, updates: usize) {
        let keys = &self.keys;
        self.index.reserve(updates, |row| keys[row.0 as usize].1);
        self.keys.reserve(updates);
        self.heads.reserve(updates);
        self.entries.reserve(updates);
    }

    /// The row of state `key`, if it was ever updated.
    pub fn row(&self, key: &K) -> Option<RowId> {
        let hash = FxBuildHasher.hash_one(key);
        let found = self
            .index
            .find(hash, |row| self.keys[row.0 as usize].0 == *key);
        found.copied().filter(|&row| self.is_updated(row))
    }

    /// The row of state `key`, made (empty) if the state has none: what the learner asks
    /// as it enters a state.
    pub fn row_of(&mut self, key: &K) -> RowId {
        let hash = FxBuildHasher.hash_one(key);
        let keys = &self.keys;
        let next = RowId(arena_index(self.heads.len()));
        let same = |row: &RowId| keys[row.0 as usize].0 == *key;
        let entry = self.index.entry(hash, same, |row| keys[row.0 as usize].1);
        match entry {
            hashbrown::hash_table::Entry::Occupied(row) => *row.get(),
            hashbrown::hash_table::Entry::Vacant(vacant) => {
                vacant.insert(next);
                self.keys.push((key.clone(), hash));
                self.heads.push(END);
                next
            }
        }
    }

    /// Whether `row` holds an entry: its state was updated at least once.
    #[inline]
    pub fn is_updated(&self, row: RowId) -> bool {
        self.heads[row.0 as usize] != END
    }

    fn chain(&self, row: RowId) -> Chain<'_, A> {
        Chain {
            entries: &self.entries,
            at: self.heads[row.0 as usize],
        }
    }

    /// Q(s, a) of every action in `actions` (the state's, in its order), into `values`.
    pub fn values_of(&self, row: Option<RowId>, actions: &[A], values: &mut Vec<f64>) {
        values.clear();
        values.resize(actions.len(), 0.0);
        let Some(row) = row else {
            return;
        };
        for (_, entry) in self.chain(row) {
            if let Some(at) = entry.position_in(actions) {
                values[at] = entry.q;
            }
        }
    }

    /// [`QTable::values_of`] of an updated row, and the largest of the values: V(s),
    /// what [`QTable::value_of`] gives, found as the values are (a property test checks).
    pub fn values_and_largest(&self, row: RowId, actions: &[A], values: &mut Vec<f64>) -> f64 {
        values.clear();
        values.resize(actions.len(), 0.0);
        let mut offered = 0;
        let mut largest = f64::NEG_INFINITY;
        for (_, entry) in self.chain(row) {
            if let Some(at) = entry.position_in(actions) {
                values[at] = entry.q;
                offered += 1;
                largest = largest.max(entry.q);
            }
        }
        if offered < actions.len() {
            largest = largest.max(0.0); // an action never updated: Q = 0
        }
        largest
    }

    /// V(s) = max over `actions` of Q(s, a) (eq. 2): 0 for a state never updated, −∞ for
    /// an updated state offered no action.
    pub fn value_of(&self, row: Option<RowId>, actions: &[A]) -> f64 {
        let Some(row) = row.filter(|&row| self.is_updated(row)) else {
            return 0.0;
        };
        let mut offered = 0;
        let mut best = f64::NEG_INFINITY;
        for (_, entry) in self.chain(row) {
            if entry.position_in(actions).is_some() {
                offered += 1;
                best = best.max(entry.q);
            }
        }
        if offered < actions.len() {
            best = best.max(0.0); // an action never updated: Q = 0
        }
        best
    }

    /// Updates Q(s, `action`) towards `target` at the learning rate `alpha(n)` of its
    /// n-th visit (eq. 1), in the state's row `row` ([`QTable::row_of`]); `chosen` is the
    /// action's position in the state's action list.
    pub fn update(
        &mut self,
        row: RowId,
        (action, chosen): (A, usize),
        target: f64,
        alpha: impl FnOnce(u32) -> f64,
    ) {
        let found = self.chain(row).find(|(_, e)| e.action == action);
        let at = match found.map(|(at, _)| at) {
            Some(at) => {
                self.entries[at].slot = slot_of(chosen); // a warm row's slot follows the model
                at
            }
            None => self.push(row, action, chosen),
        };
        let entry = &mut self.entries[at];
        entry.visits += 1;
        let alpha = alpha(entry.visits);
        entry.q = (1.0 - alpha) * entry.q + alpha * target;
    }

    /// A new entry (Q = 0, no visit) for `action`, at `slot` of its state's action
    /// list, at the head of `row`.
    fn push(&mut self, row: RowId, action: A, slot: usize) -> usize {
        let at = self.entries.len();
        let head = &mut self.heads[row.0 as usize];
        self.updated += usize::from(*head == END);
        self.entries.push(Entry {
            action,
            q: 0.0,
            visits: 0,
            slot: slot_of(slot),
            next: *head,
        });
        *head = arena_index(at);
        at
    }

    /// Q(s, a) of every action in `actions`, in order (for reports and tests).
    pub fn values(&self, key: &K, actions: &[A]) -> Vec<f64> {
        let mut values = Vec::new();
        self.values_of(self.row(key), actions, &mut values);
        values
    }
}

/// A position in an action list as an entry keeps it: one past any list there is, if
/// it does not fit (the entry's action is then searched for).
fn slot_of(position: usize) -> u32 {
    u32::try_from(position).unwrap_or(u32::MAX)
}

/// An arena position as a chain link. A table holds at most one entry per learning step,
/// far below 2³² − 1 under any budget the brain accepts.
#[inline]
fn arena_index(at: usize) -> u32 {
    u32::try_from(at)
        .ok()
        .filter(|&at| at != END)
        .expect("a Q table of fewer than 2^32 - 1 entries")
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The values and their largest, as the learner reads them in one walk of a row,
        /// are the values and eq. 2's V(s), whatever the table holds and the state offers.
        #[test]
        fn the_values_largest_is_v(
            updates in proptest::collection::vec((0u8..4, 0u8..12, -3.0f64..3.0), 1..60),
            offered in proptest::collection::vec(0u8..12, 0..12),
        ) {
            let mut table: QTable<u8, u8> = QTable::default();
            for (key, action, target) in updates {
                let row = table.row_of(&key);
                table.update(row, (action, usize::from(action)), target, |_| 0.5);
            }
            let mut offered = offered;
            offered.sort_unstable();
            offered.dedup();
            let (mut values, mut read) = (Vec::new(), Vec::new());
            for key in 0..4 {
                let Some(row) = table.row(&key) else {
                    continue;
                };
                let largest = table.values_and_largest(row, &offered, &mut read);
                table.values_of(Some(row), &offered, &mut values);
                proptest::prop_assert_eq!(&read, &values);
                proptest::prop_assert_eq!(largest, table.value_of(Some(row), &offered));
                let fold = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                proptest::prop_assert_eq!(largest, fold, "what Boltzmann took as the largest");
            }
        }
    }

    /// One update of (`key`, `offered[chosen]`) towards `target` at α = 1.
    fn learn(table: &mut QTable<u8, char>, key: u8, offered: &[char], chosen: usize, target: f64) {
        let row = table.row_of(&key);
        table.update(row, (offered[chosen], chosen), target, |_| 1.0);
    }

    #[test]
    fn unseen_pairs_are_zero_and_updates_follow_eq_1() {
        let mut table: QTable<u8, char> = QTable::default();
        assert_eq!(table.values(&0, &['a', 'b']), vec![0.0, 0.0]);
        assert_eq!(table.value_of(None, &['a', 'b']), 0.0);
        let id = table.row_of(&0);
        assert_eq!(
            table.row(&0),
            None,
            "a row of no entry is a state never updated"
        );
        assert_eq!(table.value_of(Some(id), &[]), 0.0);
        assert_eq!(table.states(), 0);
        table.update(id, ('b', 1), -4.0, |_| 0.5);
        assert_eq!(table.values(&0, &['a', 'b']), vec![0.0, -2.0]);
        assert_eq!(table.value_of(Some(id), &['a', 'b']), 0.0, "a is still 0");
        assert_eq!(table.value_of(Some(id), &['b']), -2.0);
        assert_eq!(table.value_of(Some(id), &[]), f64::NEG_INFINITY);
        assert_eq!((table.states(), table.pairs()), (1, 1));
    }

    #[test]
    fn a_row_keeps_only_the_pairs_it_was_updated_on() {
        let mut table: QTable<u16, u16> = QTable::default();
        let offered: Vec<u16> = (0..40).collect();
        for key in 0..100 {
            for chosen in [3, 7, 3] {
                let row = table.row_of(&key);
                table.update(row, (offered[chosen], chosen), 1.0, |_| 1.0);
            }
        }
        assert_eq!(table.states(), 100);
        assert_eq!(table.pairs(), 200, "two pairs a state, not forty");
        let mut values = Vec::new();
        table.values_of(table.row(&5), &offered, &mut values);
        assert_eq!(values.iter().filter(|&&q| q == 1.0).count(), 2);
        assert_eq!((values[3], values[7], values[0]), (1.0, 1.0, 0.0));
    }

    #[test]
    fn a_warm_row_offered_other_actions_keeps_each_actions_value() {
        let mut table: QTable<u8, char> = QTable::default();
        learn(&mut table, 0, &['a', 'b'], 0, 1.0);
        // The next run's model offers b, c, a in this state: a keeps its Q, c is new.
        assert_eq!(table.values(&0, &['b', 'c', 'a']), vec![0.0, 0.0, 1.0]);
        learn(&mut table, 0, &['b', 'c', 'a'], 1, 3.0);
        assert_eq!(table.values(&0, &['c', 'a', 'b']), vec![3.0, 1.0, 0.0]);
        assert_eq!(table.value_of(table.row(&0), &['b', 'c', 'a']), 3.0);
        // An action the state no longer offers does not count towards V.
        assert_eq!(table.value_of(table.row(&0), &['a', 'b']), 1.0);
        assert_eq!(table.values(&1, &['x']), vec![0.0]);
    }

    #[test]
    fn a_cleared_table_forgets_every_row() {
        let mut table: QTable<u8, char> = QTable::default();
        learn(&mut table, 0, &['a'], 0, 1.0);
        table.clear();
        assert_eq!((table.states(), table.pairs()), (0, 0));
        assert_eq!(table.row(&0), None);
        learn(&mut table, 1, &['a'], 0, 2.0);
        assert_eq!(table.values(&1, &['a']), vec![2.0]);
    }

    #[test]
    fn the_learning_rate_sees_each_pairs_visit_count() {
        let mut table: QTable<u8, char> = QTable::default();
        let mut seen = Vec::new();
        for chosen in [0, 0, 1, 0] {
            let row = table.row_of(&0);
            table.update(row, (['a', 'b'][chosen], chosen), 0.0, |n| {
                seen.push(n);
                1.0
            });
        }
        assert_eq!(seen, vec![1, 2, 1, 3]);
    }
}
