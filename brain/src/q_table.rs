//! The Q table of DP (section II, eq. 1): Q(s, a) and the visit count n(s, a) of every
//! pair updated so far; every other pair has Q = 0 and no visit (Table I).
//!
//! A state's row keeps only the actions it was updated on. A learning run updates one
//! pair a step, so the table grows by at most one entry a step, however many actions a
//! state offers (up to 45 on the default field, more at scale), and a state first met
//! costs nothing until it is updated. The entries of every row live in one arena, each
//! row a chain through it in the order of its actions' places in the state's list, so
//! that a new pair costs no allocation of its own and a row is read in list order. The rows'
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
//! did not offer before is 0. Within one learning run a state offers the same list every
//! time (`q_learning::Environment`), so an entry also keeps its action's place in that
//! list: the learner reads a row's values off those places, without listing the state's
//! actions, once [`QTable::reslot`] has placed a warm row's entries in the run's lists.

use std::hash::{BuildHasher, Hash};

use hashbrown::HashTable;
use rustc_hash::FxBuildHasher;

/// The end of a row's chain.
const END: u32 = u32::MAX;

/// The place of an entry whose action the state does not offer in the current run.
const NOT_OFFERED: u32 = u32::MAX;

/// An action a row holds a value for, which the state offers in the current learning
/// run: its place in the state's list, its Q, and the action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Offered<A> {
    pub slot: u32,
    pub q: f64,
    pub action: A,
}

#[derive(Clone, Copy)]
struct Entry<A> {
    action: A,
    q: f64,
    visits: u32,
    /// Where `action` stands in the state's action list in the learning run that last
    /// entered the row ([`QTable::reslot`], [`QTable::update`]), or [`NOT_OFFERED`] if
    /// that run's state does not offer it. A list read with another run's places finds
    /// the action in one comparison where it did not move, and searches for it where it
    /// did.
    slot: u32,
    /// The row's next entry, or [`END`].
    next: u32,
}

impl<A: Copy + Eq> Entry<A> {
    /// The position of this entry's action in `actions`, if the state offers it (for
    /// reading a row against a list: reports, tests, V(s) of a list).
    #[inline]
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

impl RowId {
    /// The row's number: rows are numbered from 0 in the order they were made.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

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

/// The entries of one row, in the order of their places, with their arena positions.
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

    /// The entries of `row` that the current run's state offers, into `offered` (cleared
    /// first), in the order of the state's list; returns V(s) (eq. 2) of the state, which
    /// offers `count` actions: the largest of their values, or 0 if it offers an action
    /// the row has no value for (Q = 0), −∞ if it offers none (a property test checks it
    /// against [`QTable::value_of`]).
    pub(crate) fn offered(&self, row: RowId, count: usize, offered: &mut Vec<Offered<A>>) -> f64 {
        offered.clear();
        let mut largest = f64::NEG_INFINITY;
        for (_, entry) in self.chain(row) {
            if entry.slot == NOT_OFFERED {
                break; // the rest are not offered either
            }
            offered.push(Offered {
                slot: entry.slot,
                q: entry.q,
                action: entry.action,
            });
            largest = largest.max(entry.q);
        }
        match offered.len() < count {
            true => largest.max(0.0),
            false => largest,
        }
    }

    /// Places every entry of `row` in `actions`, the state's list in a new learning run:
    /// its action's position, or [`NOT_OFFERED`]; and links them again in place order,
    /// the entries not offered last. A run does this once for each row it enters that an
    /// earlier run updated (a warm start); its own entries are placed as they are made.
    pub(crate) fn reslot(&mut self, row: RowId, actions: &[A]) {
        let mut at = std::mem::replace(&mut self.heads[row.0 as usize], END);
        while let Some(entry) = self.entries.get_mut(at as usize) {
            let position = actions.iter().position(|&a| a == entry.action);
            entry.slot = position.map_or(NOT_OFFERED, slot_of);
            let (slot, next) = (entry.slot, entry.next);
            self.link_in_order(row, at, slot);
            at = next;
        }
    }

    /// Links the entry at `at`, placed at `slot`, into `row` in place order (after any
    /// entry of the same place: only entries not offered share one).
    fn link_in_order(&mut self, row: RowId, at: u32, slot: u32) {
        let (before, next) = self.seek(row, |place| place > slot);
        self.entries[at as usize].next = next;
        self.link_after(row, before, at);
    }

    /// The first entry of `row` whose place is `past` (or [`END`]), and the entry before
    /// it (or [`END`], if it is the row's first).
    #[inline]
    fn seek(&self, row: RowId, past: impl Fn(u32) -> bool) -> (u32, u32) {
        let (mut before, mut at) = (END, self.heads[row.0 as usize]);
        while let Some(entry) = self.entries.get(at as usize) {
            if past(entry.slot) {
                break;
            }
            (before, at) = (at, entry.next);
        }
        (before, at)
    }

    /// Makes the entry at `at` follow the entry at `before` in `row` (or lead the row,
    /// if `before` is [`END`]); returns the link it replaced.
    #[inline]
    fn link_after(&mut self, row: RowId, before: u32, at: u32) -> u32 {
        let link = match self.entries.get_mut(before as usize) {
            Some(entry) => &mut entry.next,
            None => &mut self.heads[row.0 as usize],
        };
        std::mem::replace(link, at)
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
    /// action's position in the state's action list, in which the row is placed (a row
    /// made in this run's lists, or [`QTable::reslot`] to them).
    pub(crate) fn update(
        &mut self,
        row: RowId,
        (action, chosen): (A, usize),
        target: f64,
        alpha: impl FnOnce(u32) -> f64,
    ) {
        let slot = slot_of(chosen);
        // The row is in place order: the action's entry is the first at or past its
        // place, if it has one; a new entry goes before that one.
        let (before, at) = self.seek(row, |place| place >= slot);
        let found = self.entries.get(at as usize).filter(|e| e.slot == slot);
        // An environment whose lists are not a function of its key
        // (`q_learning::Environment`) would update another action's value. Checked in
        // debug builds (every test): one comparison here cost 1.5 % of the learner's rate.
        debug_assert!(
            found.is_none_or(|e| e.action == action),
            "a row placed in another list than its update's"
        );
        let at = match found {
            Some(_) => at as usize,
            None => self.insert(row, before, action, slot),
        };
        let entry = &mut self.entries[at];
        entry.visits += 1;
        let alpha = alpha(entry.visits);
        entry.q = (1.0 - alpha) * entry.q + alpha * target;
    }

    /// A new entry (Q = 0, no visit) for `action`, at place `slot` of its state's list,
    /// into `row` after the entry at `before` (or first, if [`END`]).
    fn insert(&mut self, row: RowId, before: u32, action: A, slot: u32) -> usize {
        let at = self.entries.len();
        let next = self.link_after(row, before, arena_index(at));
        self.updated += usize::from(before == END && next == END);
        self.entries.push(Entry {
            action,
            q: 0.0,
            visits: 0,
            slot,
            next,
        });
        at
    }

    /// Q(s, a) of every action in `actions`, in order (for reports and tests).
    pub fn values(&self, key: &K, actions: &[A]) -> Vec<f64> {
        let mut values = Vec::new();
        self.values_of(self.row(key), actions, &mut values);
        values
    }
}

/// A position in an action list as an entry keeps it. A list of 2³² − 1 actions or more
/// is far beyond any model's (a few thousand at 1 024 objects), and is refused.
fn slot_of(position: usize) -> u32 {
    u32::try_from(position)
        .ok()
        .filter(|&slot| slot != NOT_OFFERED)
        .expect("an action list of fewer than 2^32 - 1 actions")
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
        /// A row placed in a list ([`QTable::reslot`]) offers the values that list's
        /// actions have, in list order, and their largest (0 included if an action is
        /// unvalued) is eq. 2's V(s), whatever the table holds and the state offers; and
        /// it is updated where it was placed.
        #[test]
        fn a_placed_rows_values_are_the_lists(
            updates in proptest::collection::vec((0u8..4, 0u8..12, -3.0f64..3.0), 1..60),
            offered in proptest::collection::vec(0u8..12, 0..12),
            chosen in 0usize..12,
        ) {
            let mut table: QTable<u8, u8> = QTable::default();
            for (key, action, target) in updates {
                let row = table.row_of(&key);
                table.update(row, (action, usize::from(action)), target, |_| 0.5);
            }
            let mut offered = offered;
            offered.sort_unstable();
            offered.dedup();
            offered.reverse(); // places other than the actions' numbers
            let (mut values, mut read) = (Vec::new(), Vec::new());
            for key in 0..4 {
                let Some(row) = table.row(&key) else {
                    continue;
                };
                table.reslot(row, &offered);
                let v = table.offered(row, offered.len(), &mut read);
                table.values_of(Some(row), &offered, &mut values);
                let places: Vec<usize> = read.iter().map(|o| o.slot as usize).collect();
                proptest::prop_assert!(places.is_sorted(), "in list order: {:?}", places);
                for o in &read {
                    proptest::prop_assert_eq!(offered[o.slot as usize], o.action);
                    proptest::prop_assert_eq!(values[o.slot as usize].to_bits(), o.q.to_bits());
                }
                proptest::prop_assert_eq!(v, table.value_of(Some(row), &offered), "V(s)");
                if chosen < offered.len() {
                    let (pairs, states) = (table.pairs(), table.states());
                    table.update(row, (offered[chosen], chosen), 1.0, |_| 1.0);
                    table.values_of(Some(row), &offered, &mut values);
                    proptest::prop_assert_eq!(values[chosen], 1.0);
                    let new = read.iter().all(|o| o.slot as usize != chosen);
                    proptest::prop_assert_eq!(table.pairs(), pairs + usize::from(new));
                    proptest::prop_assert_eq!(table.states(), states, "the row was updated before");
                    table.offered(row, offered.len(), &mut read);
                    let places: Vec<usize> = read.iter().map(|o| o.slot as usize).collect();
                    proptest::prop_assert!(places.is_sorted(), "still in list order: {:?}", places);
                }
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
        table.reslot(table.row(&0).expect("updated"), &['b', 'c', 'a']);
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
