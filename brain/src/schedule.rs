//! Progressive Reschedule: sharing a role's tasks among that role's robots (section IV).
//!
//! The team finishes when its slowest member does, so the goal is min over allocations of
//! the largest robot workload (makespan, `min_j max_i T_ij`): the NP-hard P||Cmax problem.
//! Three allocators:
//! - [`least_workload`]: the paper's algorithm (LPT): sort tasks by cost, descending, and
//!   give each to the robot with the least workload so far. Within (4/3 − 1/(3m)) of the
//!   optimum (Graham's bound).
//! - [`brute_force`]: every allocation, up to robot symmetry (robots are interchangeable, so
//!   allocations are set partitions into at most m blocks). Only where those number at
//!   most [`BRUTE_FORCE_LIMIT`] (2^24): n ≤ 25, 16, 14 and 13 tasks on 2, 3, 4 and 5 robots.
//! - [`exact`]: a true optimum. Up to [`number_partition::MAX_ITEMS`] tasks it is
//!   sequential number partitioning with iterative weakening (see
//!   [`number_partition`]); beyond that, a depth-first branch and bound from LPT's
//!   makespan, which is exact but has no useful time bound.
//!
//! Solve times are measured by `cargo run --release -p brain --example exact_timing`
//! and reported in docs/BRAIN.md.

use crate::number_partition;

/// One allocation: which tasks each robot does, and the resulting makespan.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    pub makespan: f64,
    /// `assignment[robot]` lists task indices (into the input), in input order.
    pub assignment: Vec<Vec<usize>>,
}

/// Brute force runs only where the allocations up to robot symmetry (set partitions of
/// the tasks into at most m blocks, Σ_{k ≤ m} S(n, k)) number at most this: 2^24, about
/// 0.4 s on this machine.
pub const BRUTE_FORCE_LIMIT: u64 = 1 << 24;

/// The number of allocations brute force visits: set partitions of `tasks` into at most
/// `robots` blocks (saturating at `u64::MAX`).
pub fn brute_force_allocations(robots: usize, tasks: usize) -> u64 {
    // Stirling numbers of the second kind, row by row: S(n, k) = k·S(n−1, k) + S(n−1, k−1).
    let width = robots.min(tasks.max(1));
    let mut row = vec![0u64; width + 1];
    row[0] = 1; // S(0, 0)
    for _ in 0..tasks {
        for k in (1..=width).rev() {
            row[k] = (k as u64).saturating_mul(row[k]).saturating_add(row[k - 1]);
        }
        row[0] = 0;
    }
    row.iter().fold(0u64, |sum, s| sum.saturating_add(*s))
}

/// Whether brute force accepts this problem size (see [`BRUTE_FORCE_LIMIT`]).
pub fn brute_force_accepts(robots: usize, tasks: usize) -> bool {
    brute_force_allocations(robots, tasks) <= BRUTE_FORCE_LIMIT
}

/// Why an allocation problem was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ScheduleError {
    NoRobots,
    BadCost { task: usize, cost: f64 },
    TooManyTasksForBruteForce { tasks: usize, robots: usize },
}

impl std::fmt::Display for ScheduleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScheduleError::NoRobots => write!(f, "robots must be at least 1"),
            ScheduleError::BadCost { task, cost } => write!(
                f,
                "costs[{task}] is {cost}: costs must be finite and non-negative"
            ),
            ScheduleError::TooManyTasksForBruteForce { tasks, robots } => write!(
                f,
                "{tasks} tasks on {robots} robots have {} allocations, over the brute-force \
                 limit of {BRUTE_FORCE_LIMIT}",
                brute_force_allocations(*robots, *tasks)
            ),
        }
    }
}

impl std::error::Error for ScheduleError {}

/// Checks an allocation problem: at least one robot, costs finite and non-negative.
pub fn check(robots: usize, costs: &[f64]) -> Result<(), ScheduleError> {
    if robots == 0 {
        return Err(ScheduleError::NoRobots);
    }
    match costs
        .iter()
        .enumerate()
        .find(|(_, c)| !c.is_finite() || **c < 0.0)
    {
        Some((task, &cost)) => Err(ScheduleError::BadCost { task, cost }),
        None => Ok(()),
    }
}

/// Task indices sorted by cost, descending; ties by index, so the order is deterministic.
fn by_cost_descending(costs: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    order
}

fn allocation(robots: usize, costs: &[f64], owner: &[usize]) -> Allocation {
    let mut assignment = vec![Vec::new(); robots];
    let mut loads = vec![0.0; robots];
    for (task, &robot) in owner.iter().enumerate() {
        assignment[robot].push(task);
        loads[robot] += costs[task];
    }
    Allocation {
        makespan: loads.iter().copied().fold(0.0, f64::max),
        assignment,
    }
}

/// The paper's Least Workload algorithm (LPT).
pub fn least_workload(robots: usize, costs: &[f64]) -> Result<Allocation, ScheduleError> {
    check(robots, costs)?;
    let mut loads = vec![0.0f64; robots];
    let mut owner = vec![0; costs.len()];
    for task in by_cost_descending(costs) {
        let least = (0..robots)
            .min_by(|&a, &b| loads[a].total_cmp(&loads[b]).then(a.cmp(&b)))
            .expect("at least one robot");
        loads[least] += costs[task];
        owner[task] = least;
    }
    Ok(allocation(robots, costs, &owner))
}

/// Every allocation up to robot symmetry; the best one found first wins ties.
pub fn brute_force(robots: usize, costs: &[f64]) -> Result<Allocation, ScheduleError> {
    check(robots, costs)?;
    if !brute_force_accepts(robots, costs.len()) {
        return Err(ScheduleError::TooManyTasksForBruteForce {
            tasks: costs.len(),
            robots,
        });
    }
    let mut search = Brute {
        costs,
        loads: vec![0.0; robots],
        owner: vec![0; costs.len()],
        best: f64::INFINITY,
        best_owner: vec![0; costs.len()],
    };
    search.visit(0, 0);
    Ok(allocation(robots, costs, &search.best_owner))
}

struct Brute<'a> {
    costs: &'a [f64],
    loads: Vec<f64>,
    owner: Vec<usize>,
    best: f64,
    best_owner: Vec<usize>,
}

impl Brute<'_> {
    /// Task `task` goes to a robot already used, or to the first unused one (`used`).
    fn visit(&mut self, task: usize, used: usize) {
        if task == self.costs.len() {
            let makespan = self.loads.iter().copied().fold(0.0, f64::max);
            if makespan < self.best {
                self.best = makespan;
                self.best_owner.clone_from(&self.owner);
            }
            return;
        }
        let open = (used + 1).min(self.loads.len());
        for robot in 0..open {
            self.loads[robot] += self.costs[task];
            self.owner[task] = robot;
            self.visit(task + 1, used.max(robot + 1));
            self.loads[robot] -= self.costs[task];
        }
    }
}

/// A true optimum (to within [`number_partition::TOLERANCE`] of the total cost).
pub fn exact(robots: usize, costs: &[f64]) -> Result<Allocation, ScheduleError> {
    check(robots, costs)?;
    match number_partition::partition(robots, costs) {
        Some(bins) => {
            let mut owner = vec![0; costs.len()];
            for (robot, &bin) in bins.iter().enumerate() {
                for (task, slot) in owner.iter_mut().enumerate() {
                    if bin & (1u64 << task) != 0 {
                        *slot = robot;
                    }
                }
            }
            Ok(allocation(robots, costs, &owner))
        }
        None => branch_and_bound(robots, costs),
    }
}

/// A true optimum by depth-first branch and bound: the fallback for many tasks.
///
/// Tasks are placed largest first. A branch is cut when a robot would reach the best
/// makespan so far (which starts at LPT's), or when a lower bound does: the average load
/// `total / m`, and "the next task must go somewhere": `min load + next cost`. Robots with
/// equal loads are interchangeable, so only one of them is tried.
fn branch_and_bound(robots: usize, costs: &[f64]) -> Result<Allocation, ScheduleError> {
    let lpt = least_workload(robots, costs)?;
    let order = by_cost_descending(costs);
    let sorted: Vec<f64> = order.iter().map(|&t| costs[t]).collect();
    let total: f64 = sorted.iter().sum();
    let floor = (total / robots as f64).max(sorted.first().copied().unwrap_or(0.0));
    let mut suffix = vec![0.0; sorted.len() + 1];
    for k in (0..sorted.len()).rev() {
        suffix[k] = suffix[k + 1] + sorted[k];
    }
    let mut search = BranchAndBound {
        sorted: &sorted,
        loads: vec![0.0; robots],
        owner: vec![0; sorted.len()],
        best: lpt.makespan,
        best_owner: None,
        floor,
        suffix,
    };
    if lpt.makespan > floor {
        search.visit(0);
    }
    match search.best_owner {
        None => Ok(lpt), // LPT was already optimal
        Some(sorted_owner) => {
            let mut owner = vec![0; costs.len()];
            for (position, &task) in order.iter().enumerate() {
                owner[task] = sorted_owner[position];
            }
            Ok(allocation(robots, costs, &owner))
        }
    }
}

struct BranchAndBound<'a> {
    sorted: &'a [f64],
    loads: Vec<f64>,
    owner: Vec<usize>,
    best: f64,
    best_owner: Option<Vec<usize>>,
    /// A lower bound on any makespan: nothing can beat it.
    floor: f64,
    /// `suffix[k]`: the total cost of tasks k.. (sorted order).
    suffix: Vec<f64>,
}

impl BranchAndBound<'_> {
    /// Returns true when the optimum is proven (the floor was reached).
    fn visit(&mut self, task: usize) -> bool {
        if task == self.sorted.len() {
            let makespan = self.loads.iter().copied().fold(0.0, f64::max);
            if makespan < self.best {
                self.best = makespan;
                self.best_owner = Some(self.owner.clone());
            }
            return self.best <= self.floor;
        }
        if self.cannot_improve(task) {
            return false;
        }
        let cost = self.sorted[task];
        for robot in 0..self.loads.len() {
            let load = self.loads[robot];
            if load + cost >= self.best || self.loads[..robot].contains(&load) {
                continue;
            }
            self.loads[robot] += cost;
            self.owner[task] = robot;
            let proven = self.visit(task + 1);
            self.loads[robot] = load;
            if proven {
                return true;
            }
        }
        false
    }

    /// The waste bound of bin completion: to beat `best`, tasks `task..` must fit into the
    /// robots' slack below `best`. Slack smaller than the smallest remaining task can hold
    /// none of them, so it is wasted; if the usable slack cannot hold the remaining work,
    /// no completion of this branch beats `best`.
    fn cannot_improve(&self, task: usize) -> bool {
        let smallest = *self.sorted.last().expect("a task remains");
        let next = self.sorted[task];
        let mut usable = 0.0;
        let mut fits_next = false;
        for &load in &self.loads {
            let slack = self.best - load;
            if slack > smallest {
                usable += slack;
            }
            fits_next |= slack > next;
        }
        !fits_next || usable <= self.suffix[task]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn loads(costs: &[f64], allocation: &Allocation) -> Vec<f64> {
        allocation
            .assignment
            .iter()
            .map(|tasks| tasks.iter().map(|&t| costs[t]).sum())
            .collect()
    }

    fn assert_is_partition(tasks: usize, allocation: &Allocation) {
        let mut seen: Vec<usize> = allocation.assignment.iter().flatten().copied().collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..tasks).collect::<Vec<_>>());
    }

    #[test]
    fn lpt_gives_the_textbook_answer() {
        // The classic LPT worst case for m = 2: 3,3,2,2,2 → LPT 7, optimum 6.
        let costs = [3.0, 3.0, 2.0, 2.0, 2.0];
        assert_eq!(least_workload(2, &costs).unwrap().makespan, 7.0);
        assert_eq!(exact(2, &costs).unwrap().makespan, 6.0);
        assert_eq!(brute_force(2, &costs).unwrap().makespan, 6.0);
    }

    #[test]
    fn brute_force_counts_set_partitions() {
        // Bell numbers when robots ≥ tasks; 2^(n−1) for two robots.
        assert_eq!(brute_force_allocations(12, 12), 4_213_597);
        assert_eq!(brute_force_allocations(2, 15), 1 << 14);
        assert_eq!(brute_force_allocations(3, 0), 1);
        assert_eq!(brute_force_allocations(1, 9), 1);
        // The largest accepted task counts: 25, 16, 14 and 13 on 2, 3, 4 and 5 robots.
        for (robots, largest) in [(2, 25), (3, 16), (4, 14), (5, 13)] {
            assert!(brute_force_accepts(robots, largest), "{robots} robots");
            assert!(!brute_force_accepts(robots, largest + 1), "{robots} robots");
        }
    }

    #[test]
    fn edge_cases() {
        assert_eq!(least_workload(3, &[]).unwrap().makespan, 0.0);
        assert_eq!(exact(3, &[]).unwrap().makespan, 0.0);
        assert_eq!(exact(1, &[1.0, 2.0]).unwrap().makespan, 3.0);
        assert_eq!(exact(5, &[4.0, 1.0]).unwrap().makespan, 4.0);
        assert_eq!(least_workload(0, &[1.0]), Err(ScheduleError::NoRobots));
        assert!(matches!(
            exact(2, &[1.0, f64::NAN]),
            Err(ScheduleError::BadCost { task: 1, .. })
        ));
        assert!(matches!(
            brute_force(5, &[1.0; 14]),
            Err(ScheduleError::TooManyTasksForBruteForce { .. })
        ));
    }

    #[test]
    fn exact_equals_branch_and_bound_on_random_and_integer_costs() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
        for case in 0..24 {
            let robots = 2 + case % 4;
            let costs: Vec<f64> = (0..16)
                .map(|_| match case % 2 {
                    0 => rng.gen_range(0.0..100.0),
                    _ => rng.gen_range(1..=20) as f64,
                })
                .collect();
            let fast = exact(robots, &costs).unwrap();
            let reference = branch_and_bound(robots, &costs).unwrap();
            assert_is_partition(costs.len(), &fast);
            assert!(
                (fast.makespan - reference.makespan).abs() < 1e-9,
                "{costs:?}"
            );
        }
    }

    #[test]
    fn exact_solves_thirty_tasks_on_three_to_five_robots() {
        // The bar. Timing is measured by the exact_timing example, not here.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
        for robots in 3..=5 {
            let costs: Vec<f64> = (0..30).map(|_| rng.gen_range(0.0..100.0)).collect();
            let best = exact(robots, &costs).unwrap();
            assert_is_partition(30, &best);
            let max = loads(&costs, &best).into_iter().fold(0.0, f64::max);
            assert!((max - best.makespan).abs() < 1e-9);
            assert!(best.makespan <= least_workload(robots, &costs).unwrap().makespan);
            assert!(best.makespan >= costs.iter().sum::<f64>() / robots as f64 - 1e-9);
        }
    }

    proptest! {
        #[test]
        fn exact_equals_brute_force_and_lpt_keeps_grahams_bound(
            robots in 1usize..=5,
            costs in proptest::collection::vec(
                prop_oneof![0.0f64..100.0, (0u8..=12).prop_map(f64::from)],
                0..=10,
            ),
        ) {
            let lpt = least_workload(robots, &costs).unwrap();
            let best = exact(robots, &costs).unwrap();
            let brute = brute_force(robots, &costs).unwrap();
            for a in [&lpt, &best, &brute] {
                assert_is_partition(costs.len(), a);
                let max = loads(&costs, a).into_iter().fold(0.0, f64::max);
                prop_assert!((max - a.makespan).abs() < 1e-9);
            }
            prop_assert!((best.makespan - brute.makespan).abs() < 1e-9);
            prop_assert!(best.makespan <= lpt.makespan + 1e-9);
            let graham = 4.0 / 3.0 - 1.0 / (3.0 * robots as f64);
            prop_assert!(lpt.makespan <= graham * best.makespan + 1e-9);
        }
    }
}
