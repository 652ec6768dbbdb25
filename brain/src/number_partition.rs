//! Optimal multi-way number partitioning: the exact solver behind
//! [`schedule::exact`](crate::schedule::exact) (the P||Cmax problem of section IV's
//! Progressive Reschedule, solved to optimality for comparison with Least Workload).
//!
//! The method is sequential number partitioning with iterative weakening (after Korf,
//! Schreiber and Moffitt, "Optimal Multi-Way Number Partitioning", JACM 2018):
//! - Candidates for the **largest** bin are produced in ascending order of their sum, from
//!   the lower bound `max(total / m, largest cost)` upward. The first candidate whose
//!   remaining items fit into `m − 1` bins, none larger than it, is an optimum: every
//!   smaller candidate was ruled out before it.
//! - "Do these items fit into k bins of capacity c?" is decided recursively: the bin that
//!   holds the largest remaining item must have a sum in `[rest − (k − 1)·c, c]`; its
//!   candidates are tried fullest first.
//! - Subsets in a sum window are generated in sorted order by meet in the middle
//!   (Horowitz–Sahni): the two halves' subset sums are sorted, and a heap merges them, so
//!   only the subsets actually tried are produced.
//!
//! Why this is fast where plain branch and bound is not: with real-valued costs no
//! partition is perfect, and the optimum lies a hair above `total / m`. Branch and bound
//! has to rule out every near-perfect partition one task at a time; here only the few
//! subsets whose sums fall in that hair-thin window are ever looked at.
//!
//! Sums are compared with a relative tolerance of [`TOLERANCE`], so an optimum found is
//! optimal to within `TOLERANCE · total` (rounding in the last bits of a sum cannot
//! hide a tie).

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// The most items [`partition`] accepts: each half of the meet in the middle holds up to
/// 2^20 subset sums (16 MiB).
pub const MAX_ITEMS: usize = 40;

/// Relative tolerance in sum comparisons (times the total of all costs).
pub const TOLERANCE: f64 = 1e-12;

/// An optimal partition of `costs` into `bins` bins, as one bitmask of item indices per
/// bin, or `None` when there are more than [`MAX_ITEMS`] items or no bins. Costs must be
/// finite and non-negative (the caller checks).
pub fn partition(bins: usize, costs: &[f64]) -> Option<Vec<u64>> {
    if bins == 0 || costs.len() > MAX_ITEMS {
        return None;
    }
    let all = full_mask(costs.len());
    let total: f64 = costs.iter().sum();
    let solver = Solver {
        costs,
        eps: TOLERANCE * total.max(1.0),
    };
    if bins == 1 || costs.len() <= 1 {
        let mut found = vec![all];
        found.resize(bins, 0);
        return Some(found);
    }
    solver.largest_bin_first(bins, all, total)
}

fn full_mask(items: usize) -> u64 {
    if items == 64 {
        u64::MAX
    } else {
        (1u64 << items) - 1
    }
}

fn members(mask: u64) -> impl Iterator<Item = usize> {
    (0..64).filter(move |bit| mask & (1u64 << bit) != 0)
}

struct Solver<'a> {
    costs: &'a [f64],
    eps: f64,
}

impl Solver<'_> {
    fn sum(&self, mask: u64) -> f64 {
        members(mask).map(|i| self.costs[i]).sum()
    }

    /// Iterative weakening on the largest bin's sum.
    fn largest_bin_first(&self, bins: usize, all: u64, total: f64) -> Option<Vec<u64>> {
        let largest = members(all).map(|i| self.costs[i]).fold(0.0, f64::max);
        let floor = (total / bins as f64).max(largest) - self.eps;
        let mut candidates = WindowSubsets::new(self.costs, all, floor, total, Order::Ascending);
        while let Some((sum, bin)) = candidates.next() {
            let mut rest_bins = Vec::with_capacity(bins);
            if self.fits(all & !bin, bins - 1, sum, &mut rest_bins) {
                rest_bins.push(bin);
                rest_bins.reverse();
                return Some(rest_bins);
            }
        }
        None // unreachable for valid input: the whole set fits into one bin of its sum
    }

    /// Whether `items` fit into `bins` bins of capacity `cap`; the bins found are pushed
    /// onto `found` (in reverse order of discovery).
    fn fits(&self, items: u64, bins: usize, cap: f64, found: &mut Vec<u64>) -> bool {
        let rest = self.sum(items);
        if rest > bins as f64 * cap + self.eps {
            return false;
        }
        if bins == 1 {
            found.push(items);
            return true;
        }
        if items == 0 {
            found.resize(found.len() + bins, 0);
            return true;
        }
        let anchor = self.largest_member(items);
        let anchor_cost = self.costs[anchor];
        if anchor_cost > cap + self.eps {
            return false;
        }
        let others = items & !(1u64 << anchor);
        let low = rest - (bins - 1) as f64 * cap - anchor_cost - self.eps;
        let high = cap - anchor_cost + self.eps;
        let mut candidates = WindowSubsets::new(self.costs, others, low, high, Order::Descending);
        while let Some((_, companions)) = candidates.next() {
            let bin = companions | (1u64 << anchor);
            if self.fits(items & !bin, bins - 1, cap, found) {
                found.push(bin);
                return true;
            }
        }
        false
    }

    /// The member with the largest cost; ties go to the lowest index.
    fn largest_member(&self, items: u64) -> usize {
        members(items)
            .max_by(|&a, &b| self.costs[a].total_cmp(&self.costs[b]).then(b.cmp(&a)))
            .expect("a non-empty set")
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Order {
    Ascending,
    Descending,
}

/// A subset sum and its bitmask, ordered by sum (then mask) for the heap.
#[derive(Clone, Copy)]
struct Entry {
    /// The sum, negated for descending order, so the merge always ascends.
    key: f64,
    mask: u64,
}

/// The subsets of a set whose sums lie in `[low, high]`, in sorted order of sum, by a
/// heap-merged meet in the middle.
struct WindowSubsets {
    left: Vec<Entry>,
    right: Vec<Entry>,
    /// `(key of left[i] + right[j], i, j)`; the smallest key is next.
    heap: BinaryHeap<Reverse<(OrderedSum, usize, usize)>>,
    limit: f64,
    order: Order,
}

#[derive(Clone, Copy, PartialEq)]
struct OrderedSum(f64);

impl Eq for OrderedSum {}

impl PartialOrd for OrderedSum {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedSum {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl WindowSubsets {
    fn new(costs: &[f64], set: u64, low: f64, high: f64, order: Order) -> Self {
        let items: Vec<usize> = members(set).collect();
        let (left_items, right_items) = items.split_at(items.len() / 2);
        let sign = if order == Order::Ascending { 1.0 } else { -1.0 };
        let (from, limit) = match order {
            Order::Ascending => (low, high),
            Order::Descending => (-high, -low),
        };
        let left = subset_sums(costs, left_items, sign);
        let right = subset_sums(costs, right_items, sign);
        let mut heap = BinaryHeap::with_capacity(left.len());
        for (i, l) in left.iter().enumerate() {
            let j = right.partition_point(|r| l.key + r.key < from);
            if let Some(r) = right.get(j) {
                let key = l.key + r.key;
                if key <= limit {
                    heap.push(Reverse((OrderedSum(key), i, j)));
                }
            }
        }
        WindowSubsets {
            left,
            right,
            heap,
            limit,
            order,
        }
    }

    /// The next subset: its sum (with its true sign) and its bitmask.
    fn next(&mut self) -> Option<(f64, u64)> {
        let Reverse((OrderedSum(key), i, j)) = self.heap.pop()?;
        if let Some(r) = self.right.get(j + 1) {
            let next_key = self.left[i].key + r.key;
            if next_key <= self.limit {
                self.heap.push(Reverse((OrderedSum(next_key), i, j + 1)));
            }
        }
        let sum = if self.order == Order::Ascending {
            key
        } else {
            -key
        };
        Some((sum, self.left[i].mask | self.right[j].mask))
    }
}

/// All subset sums of `items` (times `sign`), sorted ascending by key, ties by mask.
fn subset_sums(costs: &[f64], items: &[usize], sign: f64) -> Vec<Entry> {
    let mut sums = Vec::with_capacity(1 << items.len());
    sums.push(Entry { key: 0.0, mask: 0 });
    for &item in items {
        let cost = sign * costs[item];
        for k in 0..sums.len() {
            let Entry { key, mask } = sums[k];
            sums.push(Entry {
                key: key + cost,
                mask: mask | (1u64 << item),
            });
        }
    }
    sums.sort_unstable_by(|a, b| a.key.total_cmp(&b.key).then(a.mask.cmp(&b.mask)));
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loads(costs: &[f64], bins: &[u64]) -> Vec<f64> {
        bins.iter()
            .map(|&b| members(b).map(|i| costs[i]).sum())
            .collect()
    }

    #[test]
    fn window_subsets_come_in_sorted_order_and_cover_the_window() {
        let costs = [5.0, 1.0, 3.0, 2.0, 8.0];
        for order in [Order::Ascending, Order::Descending] {
            let mut window = WindowSubsets::new(&costs, 0b11111, 4.0, 9.0, order);
            let mut seen = Vec::new();
            while let Some((sum, mask)) = window.next() {
                let true_sum: f64 = members(mask).map(|i| costs[i]).sum();
                assert_eq!(sum, true_sum);
                seen.push(sum);
            }
            let expected = (0u64..32)
                .map(|m| members(m).map(|i| costs[i]).sum::<f64>())
                .filter(|s| (4.0..=9.0).contains(s))
                .count();
            assert_eq!(seen.len(), expected);
            let sorted = seen.windows(2).all(|w| match order {
                Order::Ascending => w[0] <= w[1],
                Order::Descending => w[0] >= w[1],
            });
            assert!(sorted, "{seen:?}");
        }
    }

    #[test]
    fn finds_a_perfect_partition_when_there_is_one() {
        let costs = [4.0, 5.0, 6.0, 7.0, 8.0];
        let bins = partition(2, &costs).unwrap();
        let mut l = loads(&costs, &bins);
        l.sort_by(f64::total_cmp);
        assert_eq!(l, vec![15.0, 15.0]);
    }

    #[test]
    fn many_equal_costs_are_quick() {
        // C(30, 8) subsets share the optimum's sum; the first one must suffice.
        let costs = [10.0; 30];
        let bins = partition(4, &costs).unwrap();
        let max = loads(&costs, &bins).into_iter().fold(0.0, f64::max);
        assert_eq!(max, 80.0);
    }

    #[test]
    fn refuses_too_many_items() {
        assert!(partition(3, &[1.0; MAX_ITEMS + 1]).is_none());
        assert!(partition(0, &[1.0]).is_none());
    }
}
