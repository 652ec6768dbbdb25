//! CBBA's bundle construction (Choi, Brunet & How 2009, section IV-A, Algorithm 3) and
//! the release of outbid tasks (section IV-B, eqs. 6–7), with a foraging score.
//!
//! A robot's bundle `b_i` holds the tasks (free objects) it bids on, in the order it added
//! them; its path `p_i` holds the same tasks in the order it will execute them. Phase 1
//! adds, one at a time, the task of largest marginal gain `c_ij` (its best insertion into
//! the path) among those it would win (`h_ij`: `c_ij` beats the winning bid `y_ij`), until
//! the bundle is full or no task is left to win. A task added later was scored with the
//! earlier ones in the path, so when the robot is outbid for one it releases that task and
//! every task added after it. Pure: no IO, no clock.

use protocol::WorldInfo;

use super::consensus::{outbids, Tables};

/// `L_t`, the most tasks a robot holds at once. Three trips are about a minute of work in
/// the default arena: enough to plan past the current trip, and few enough that a robot
/// does not sit on objects it would reach only much later, which a robot that frees up
/// could deliver sooner. (On the default scenario, seeds 1–5, lengths 1, 2 and 5 finish
/// within 1 % of 3; longer bundles send fewer rounds.)
pub const MAX_BUNDLE: usize = 3;

/// `λ`, the discount of a delivery's reward per second: a delivery at time τ is worth
/// `λ^τ`. 0.95 halves the reward in about 13.5 s, a trip or so, so that bids tell trips
/// apart while they stay far from f32's smallest numbers within the scenarios' 600 s.
pub const DISCOUNT_PER_S: f64 = 0.95;

/// Where the carry to the deposit ends, as a fraction of the deposit radius from its
/// centre: `task::step` ends it there (it heads for the halfway point on the robot's side).
const CARRY_ENDS_AT: f64 = 0.8;

/// A speed for a world that states none (a validated world always does), m/s.
const FALLBACK_SPEED: f64 = 0.5;

pub type Point = [f64; 2];

/// The robot's state that its next trips start from, as it perceives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    pub position: Point,
    /// Seconds before it can act: a pick, a drop or a role switch under way.
    pub busy_s: f64,
    /// It holds objects, and delivers them first.
    pub carrying: bool,
    /// It must switch to a picking role first (an S/P1 robot in role S).
    pub must_switch: bool,
}

/// Where and when the robot is free to start on its path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    pub position: Point,
    /// Simulated time, s.
    pub time_s: f64,
}

/// How long trips take: drive to the object at the top speed, pick, drive into the
/// deposit zone, drop. One object per trip: CBBA's tasks are single objects, although a
/// P2 robot could carry two. Acceleration and detours are left out; every robot estimates
/// alike, so bids still compare.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TripModel {
    speed: f64,
    pick_s: f64,
    drop_s: f64,
    switch_s: f64,
    deposit: Point,
    deposit_radius: f64,
}

impl TripModel {
    pub fn for_world(info: &WorldInfo) -> Self {
        let speed = info.max_speed as f64;
        Self {
            speed: if speed > 0.0 { speed } else { FALLBACK_SPEED },
            pick_s: info.pick_time_s as f64,
            drop_s: info.drop_time_s as f64,
            switch_s: info.switch_time_s as f64,
            deposit: [info.deposit_center[0] as f64, info.deposit_center[1] as f64],
            deposit_radius: info.deposit_radius as f64,
        }
    }

    /// Where and when a robot in `state` at time `now_s` starts on its path: once it is
    /// no longer busy, has delivered what it holds and has switched to picking.
    pub fn start(&self, state: &RobotState, now_s: f64) -> Start {
        let mut start = Start {
            position: state.position,
            time_s: now_s + state.busy_s,
        };
        if state.carrying {
            let drop = self.drop_point(start.position);
            start.time_s += self.drive_s(start.position, drop) + self.drop_s;
            start.position = drop;
        }
        if state.must_switch {
            start.time_s += self.switch_s;
        }
        start
    }

    fn drive_s(&self, a: Point, b: Point) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1]) / self.speed
    }

    /// Where a carry from `from` ends, on the deposit's side facing `from`.
    fn drop_point(&self, from: Point) -> Point {
        let [cx, cy] = self.deposit;
        let d = (from[0] - cx).hypot(from[1] - cy);
        let at = CARRY_ENDS_AT * self.deposit_radius;
        if d <= at {
            return from;
        }
        let k = at / d;
        [cx + (from[0] - cx) * k, cy + (from[1] - cy) * k]
    }

    /// The trip from `from` to `object`, picked, carried and dropped: how long it takes
    /// and where it ends.
    fn trip(&self, from: Point, object: Point) -> (f64, Point) {
        let drop = self.drop_point(object);
        let duration =
            self.drive_s(from, object) + self.pick_s + self.drive_s(object, drop) + self.drop_s;
        (duration, drop)
    }

    /// The path's score: the sum over its tasks of `λ^τ_k`, τ_k the simulated time at
    /// which task k is delivered when the robot executes the path in order from `start`.
    /// Times are absolute (from the episode's start), so that bids made at different
    /// ticks compare: a bid is a promised delivery time.
    pub fn score(&self, start: Start, path: &[Point]) -> f64 {
        let (mut time_s, mut here) = (start.time_s, start.position);
        let mut score = 0.0;
        for &object in path {
            let (duration, end) = self.trip(here, object);
            time_s += duration;
            here = end;
            score += DISCOUNT_PER_S.powf(time_s);
        }
        score
    }

    /// The best insertion of `candidate` into `path`: the path's score with it, and where
    /// it goes (the first of equally good places).
    pub fn best_insertion(&self, start: Start, path: &[Point], candidate: Point) -> (f64, usize) {
        let mut trial = path.to_vec();
        let mut best = (f64::NEG_INFINITY, 0);
        for index in 0..=path.len() {
            trial.insert(index, candidate);
            let score = self.score(start, &trial);
            if score > best.0 {
                best = (score, index);
            }
            trial.remove(index);
        }
        best
    }
}

/// A marginal gain as a bid: positive gains only, never rounded to 0 (a bid of 0 is no
/// bid), in the f32 the round is sent in.
fn as_bid(gain: f64) -> Option<f32> {
    (gain > 0.0).then(|| (gain as f32).max(f32::MIN_POSITIVE))
}

/// A robot's bundle and path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bundle {
    /// `b_i`: the tasks in the order they were added.
    pub added: Vec<usize>,
    /// `p_i`: the same tasks in the order they will be executed.
    pub path: Vec<usize>,
}

impl Bundle {
    pub fn holds(&self, task: usize) -> bool {
        self.added.contains(&task)
    }

    /// Takes out a task that left the auction (picked or deposited): the bids of the
    /// tasks added after it only grow better without it, so they stand.
    pub fn forget(&mut self, task: usize) {
        self.added.retain(|&j| j != task);
        self.path.retain(|&j| j != task);
    }

    /// Releases the first task the robot no longer wins (someone outbid it) and every
    /// task added after it, whose bids counted on it: those it still wins are reset in
    /// its tables (eqs. 6–7). Returns whether anything was released.
    pub fn release_outbid(&mut self, tables: &mut Tables, me: usize) -> bool {
        let Some(first) = self
            .added
            .iter()
            .position(|&j| tables.winner(j) != Some(me))
        else {
            return false;
        };
        let released = self.added.split_off(first);
        for &j in &released {
            if tables.winner(j) == Some(me) {
                tables.reset(j);
            }
        }
        self.path.retain(|j| !released.contains(j));
        true
    }

    /// Phase 1: adds the task of largest marginal gain that the robot would win, one at
    /// a time, until the bundle is full or none is left; each added task is won in
    /// `tables` with its gain as the bid. `candidates` are the tasks on offer (ascending
    /// ids: a tie goes to the lower id) and `positions` where the robot believes each
    /// task lies (every task of the bundle has one). Returns whether it added any.
    ///
    /// The score has diminishing marginal gains, as CBBA's convergence needs: inserting a
    /// task into a longer path delays it or the tasks after it, and every delay lowers a
    /// discounted reward, so no task gains from the bundle growing.
    pub fn build(
        &mut self,
        tables: &mut Tables,
        me: usize,
        model: &TripModel,
        start: Start,
        candidates: &[usize],
        positions: &[Option<Point>],
    ) -> bool {
        let mut added = false;
        while self.added.len() < MAX_BUNDLE {
            let path: Vec<Point> = self.path.iter().map(|&j| located(positions, j)).collect();
            let base = model.score(start, &path);
            let mut best: Option<(f32, usize, usize)> = None;
            for &j in candidates.iter().filter(|&&j| !self.holds(j)) {
                let Some(position) = positions[j] else {
                    continue;
                };
                let (with, index) = model.best_insertion(start, &path, position);
                let Some(bid) = as_bid(with - base) else {
                    continue;
                };
                let wins = outbids(bid, me, tables.winning_bids[j], tables.winner(j));
                if wins && best.is_none_or(|(b, _, _)| bid > b) {
                    best = Some((bid, j, index));
                }
            }
            let Some((bid, j, index)) = best else {
                break;
            };
            self.added.push(j);
            self.path.insert(index, j);
            tables.set(j, me, bid);
            added = true;
        }
        added
    }
}

fn located(positions: &[Option<Point>], task: usize) -> Point {
    positions[task].expect("a task is located when added, and locations are kept")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> TripModel {
        TripModel {
            speed: 0.5,
            pick_s: 1.0,
            drop_s: 0.5,
            switch_s: 2.0,
            deposit: [5.0, 5.0],
            deposit_radius: 1.0,
        }
    }

    const AT_REST: Start = Start {
        position: [5.0, 5.0],
        time_s: 0.0,
    };

    #[test]
    fn a_trip_is_the_drive_there_the_pick_the_drive_back_and_the_drop() {
        let m = model();
        // 3 m out along x, back to 0.8 m from the centre: 6 + 1 + 4.4 + 0.5 s.
        let score = m.score(AT_REST, &[[8.0, 5.0]]);
        assert!((score - DISCOUNT_PER_S.powf(11.9)).abs() < 1e-12, "{score}");
        let carrying = RobotState {
            position: [8.0, 5.0],
            busy_s: 1.0,
            carrying: true,
            must_switch: true,
        };
        let start = m.start(&carrying, 10.0);
        assert!((start.time_s - (10.0 + 1.0 + 4.4 + 0.5 + 2.0)).abs() < 1e-9);
        assert!((start.position[0] - 5.8).abs() < 1e-9);
    }

    #[test]
    fn marginal_gains_diminish_as_the_path_grows() {
        let m = model();
        let j = [2.0, 3.0];
        let (alone, _) = m.best_insertion(AT_REST, &[], j);
        for other in [[8.0, 8.0], [2.5, 3.0], [5.5, 5.5], [1.0, 9.0]] {
            let base = m.score(AT_REST, &[other]);
            let (with, _) = m.best_insertion(AT_REST, &[other], j);
            assert!(with - base <= alone + 1e-12, "{other:?}");
        }
    }

    #[test]
    fn a_bundle_takes_the_best_gains_it_would_win_up_to_its_length() {
        let m = model();
        let positions: Vec<Option<Point>> =
            [[6.0, 5.0], [9.0, 9.0], [5.0, 7.0], [1.0, 1.0], [8.0, 2.0]]
                .into_iter()
                .map(Some)
                .collect();
        let mut tables = Tables::new(5, 2);
        // Robot 1 holds task 0 with a bid robot 0 cannot beat.
        tables.set(0, 1, 1.0);
        let mut bundle = Bundle::default();
        let candidates = [0, 1, 2, 3, 4];
        assert!(bundle.build(&mut tables, 0, &m, AT_REST, &candidates, &positions));
        assert_eq!(bundle.added.len(), MAX_BUNDLE);
        assert_eq!(bundle.added[0], 2, "the nearest it can win goes first");
        assert!(!bundle.holds(0));
        let bids: Vec<f32> = bundle
            .added
            .iter()
            .map(|&j| tables.winning_bids[j])
            .collect();
        assert!(bids.windows(2).all(|w| w[0] >= w[1]), "{bids:?}");
        assert!(bundle.added.iter().all(|&j| tables.winner(j) == Some(0)));
    }

    #[test]
    fn an_outbid_task_is_released_with_every_task_added_after_it() {
        let mut tables = Tables::new(4, 2);
        let mut bundle = Bundle {
            added: vec![2, 0, 3],
            path: vec![0, 2, 3],
        };
        for j in [2, 0, 3] {
            tables.set(j, 0, 0.5);
        }
        tables.set(0, 1, 0.7); // robot 1 outbid robot 0 for task 0
        assert!(bundle.release_outbid(&mut tables, 0));
        assert_eq!(bundle.added, vec![2]);
        assert_eq!(bundle.path, vec![2]);
        assert_eq!(tables.winner(0), Some(1), "the outbidder keeps it");
        assert_eq!(tables.winner(3), None, "a later task is reset");
        assert_eq!(tables.winner(2), Some(0));
        assert!(!bundle.release_outbid(&mut tables, 0));
    }
}
