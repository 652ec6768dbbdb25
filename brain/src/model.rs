//! EX and RS at the planning stage (section IV): an internal model of the team in which
//! pseudo-actions are executed, and the reward that feeds Q-learning.
//!
//! Robot positions, roles and busy times are tracked here, outside the state key. An
//! action is taken by the robot of its role that is free first (ties by id); its cost
//! comes from distances, the speed, and the pick, drop and switch times. RS defines the
//! reward as the negative increase of the team objective: the team completion time (the
//! slowest member's) for [`TeamGoal::Time`], or the total distance driven for
//! [`TeamGoal::Energy`]. An episode's return is then −(completion time) or −(distance).

use geometry::{distance, Point};
use protocol::team::TeamGoal;
use protocol::{Capability, Role};

use crate::hybrid_state::{HybridState, StateKey};

#[derive(Debug, Clone, PartialEq)]
pub struct ModelRobot {
    /// The robot's id in the arena.
    pub id: usize,
    pub capability: Capability,
    pub role: Role,
    pub position: Point,
    /// When the robot finishes everything given to it so far, s from now.
    pub busy_until: f64,
    pub distance: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ModelEntity {
    pub position: Point,
    pub count: u32,
    /// A sweep into this entity ends at this time; collecting it waits for that.
    pub ready_at: f64,
}

/// Timing and geometry of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    pub deposit: Point,
    pub deposit_radius: f64,
    pub speed: f64,
    /// Pushing with the plow is slower than driving: speed × this factor.
    pub sweep_speed_factor: f64,
    /// The longest push a sweep may make, m: a pile pushed farther tends to slip off
    /// the plow.
    pub max_push: f64,
    /// Where sweeps start and stop (see [`SweepGeometry`]).
    pub sweep_geometry: SweepGeometry,
    pub pick_time: f64,
    pub drop_time: f64,
    pub switch_time: f64,
}

impl ModelParams {
    /// The default scenario's field and timing: a 1 m deposit zone at (5, 5), 0.5 m/s,
    /// 1 s picks, 0.5 s drops, 2 s role switches. For tests and synthetic instances.
    pub fn default_field() -> Self {
        Self {
            deposit: [5.0, 5.0],
            deposit_radius: 1.0,
            speed: 0.5,
            sweep_speed_factor: 1.0,
            max_push: f64::INFINITY,
            sweep_geometry: SweepGeometry::for_field(0.35, 0.15, 0.05),
            pick_time: 1.0,
            drop_time: 0.5,
            switch_time: 2.0,
        }
    }
}

/// Where a robot that collected an entity drops the load, and the way there from the
/// entity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropTrip {
    pub at: Point,
    pub back: f64,
}

impl ModelParams {
    /// The drop trip from an entity at `from`: to half the deposit zone's radius from its
    /// centre, towards the entity (or nowhere, if the entity lies that close already).
    pub fn drop_trip(&self, from: Point) -> DropTrip {
        let d = distance(from, self.deposit);
        let at = if d <= self.deposit_radius * 0.5 {
            from
        } else {
            let k = (d - self.deposit_radius * 0.5) / d;
            [
                from[0] + (self.deposit[0] - from[0]) * k,
                from[1] + (self.deposit[1] - from[1]) * k,
            ]
        };
        DropTrip {
            at,
            back: distance(from, at),
        }
    }
}

impl ModelRobot {
    /// A robot with nothing to do yet, at `position`.
    pub fn idle(id: usize, capability: Capability, role: Role, position: Point) -> Self {
        Self {
            id,
            capability,
            role,
            position,
            busy_until: 0.0,
            distance: 0.0,
        }
    }
}

/// What a step of the model may read computed beforehand instead of computing it
/// (`crate::plan_geometry`, and the learner's model): each answer is what the step would
/// compute, bit for bit.
pub trait Precomputed {
    /// The drop trip of entity `entity`, which lies at `at`: what `params`'
    /// [`ModelParams::drop_trip`] gives.
    fn drop_trip(&self, params: &ModelParams, entity: usize, at: Point) -> DropTrip;
    /// The way from where robot `robot` stands to entity `entity`, if known.
    fn way(&self, _robot: usize, _entity: usize) -> Option<f64> {
        None
    }
}

/// Nothing computed beforehand.
struct Computed;

impl Precomputed for Computed {
    fn drop_trip(&self, params: &ModelParams, _: usize, at: Point) -> DropTrip {
        params.drop_trip(at)
    }
}

/// A pseudo-action of the team.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PlanAction {
    /// A robot in `role` collects up to its capacity from `entity` and deposits it.
    Collect { entity: u32, role: Role },
    /// A sweeper pushes entity `from` onto entity `to`, merging them.
    Sweep { from: u32, to: u32 },
    /// A flexible (S/P1) robot switches to `to`.
    Switch { to: Role },
}

impl PlanAction {
    /// A collect of entity number `entity` by a robot in `role`.
    pub fn collect(entity: usize, role: Role) -> Self {
        PlanAction::Collect {
            entity: entity_number(entity),
            role,
        }
    }

    /// A sweep of entity number `from` onto entity number `to`.
    pub fn sweep(from: usize, to: usize) -> Self {
        PlanAction::Sweep {
            from: entity_number(from),
            to: entity_number(to),
        }
    }
}

/// An entity's number as an action holds it: 32 bits, so that an action takes 12 bytes
/// rather than 24 (the learner lists a state's actions and keeps one in every entry of
/// its table: docs/PERFORMANCE.md, "The learner's fifth pass"). A model holds at most
/// `protocol::limits::MAX_OBJECTS` entities, so the cast is exact (a checked conversion
/// cost the learner 1.7 %: it lists actions at every step).
fn entity_number(entity: usize) -> u32 {
    debug_assert!(u32::try_from(entity).is_ok(), "entity {entity}");
    entity as u32
}

/// A collect's trip ([`TeamModel::collect_trip`]): when it starts and ends, the way
/// driven, and where the robot stands once it has dropped the load.
struct CollectTrip {
    start: f64,
    end: f64,
    travelled: f64,
    drop_at: Point,
}

/// What one action did in the model: who did it, from when to when, and the reward.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub robot: usize,
    pub start: f64,
    pub end: f64,
    /// The action's own duration: its cost for rescheduling.
    pub cost: f64,
    pub reward: f64,
}

#[derive(Debug, PartialEq)]
pub struct TeamModel {
    pub robots: Vec<ModelRobot>,
    pub entities: Vec<ModelEntity>,
    pub params: ModelParams,
    pub goal: TeamGoal,
}

/// By field, so that [`Clone::clone_from`] reuses the lists: a learner starts every
/// episode from a copy of one model.
impl Clone for TeamModel {
    fn clone(&self) -> Self {
        Self {
            robots: self.robots.clone(),
            entities: self.entities.clone(),
            params: self.params.clone(),
            goal: self.goal,
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.robots.clone_from(&source.robots);
        self.entities.clone_from(&source.entities);
        self.params.clone_from(&source.params);
        self.goal = source.goal;
    }
}

/// Where a sweep starts and stops, as the robot's sweep controller runs it
/// (`robot_agent::task`): the sweeper lines up `line_up` behind the pile (the plow is
/// about a reach wide to each side, a pile up to 0.8 reach), pushes through it, and
/// stops `stop_short` before the target, so that the pile ahead of its plow lands on
/// the target; then it backs `back_off` straight away from the pile, so that its plow
/// does not drag the pile along when it turns to go on. The model charges the drive to
/// the line-up point, the whole push and the back-off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepGeometry {
    pub line_up: f64,
    pub stop_short: f64,
    pub back_off: f64,
}

impl SweepGeometry {
    pub fn for_field(reach: f64, robot_radius: f64, object_radius: f64) -> Self {
        Self {
            line_up: 2.0 * reach,
            stop_short: robot_radius + 2.0 * object_radius,
            // A robot radius and a pile object's width frees the plow's corners.
            back_off: robot_radius + 2.0 * object_radius,
        }
    }

    /// The geometry of the field a world describes.
    pub fn for_world(info: &protocol::WorldInfo) -> Self {
        Self::for_field(
            info.reach as f64,
            info.robot_radius as f64,
            info.object_radius as f64,
        )
    }

    /// The sweeper's way when it pushes `pile` onto `target`: where it lines up, where it
    /// stops, and where it is once it has backed off.
    pub fn way(&self, pile: Point, target: Point) -> SweepWay {
        let d = distance(pile, target).max(1e-6);
        let dir = [(target[0] - pile[0]) / d, (target[1] - pile[1]) / d];
        let along = |p: Point, k: f64| [p[0] + dir[0] * k, p[1] + dir[1] * k];
        let back = self.stop_short + self.back_off;
        SweepWay {
            line_up: along(pile, -self.line_up),
            stop: along(target, -self.stop_short),
            left_at: [target[0] - dir[0] * back, target[1] - dir[1] * back],
        }
    }
}

/// A sweep's way ([`SweepGeometry::way`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepWay {
    pub line_up: Point,
    pub stop: Point,
    pub left_at: Point,
}

/// How the model sees sweeping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepModel {
    /// Pushing runs at the top speed × this factor.
    pub speed_factor: f64,
    /// The longest push, m.
    pub max_push: f64,
}

impl TeamModel {
    /// This model with no push allowed, so that no sweep is ever listed: every entity is
    /// collected where it lies. (Not 0 m: two entities at one centre would be 0 m apart.)
    pub fn without_sweeps(&self) -> TeamModel {
        let mut model = self.clone();
        model.params.max_push = f64::NEG_INFINITY;
        model
    }

    pub fn state(&self) -> HybridState {
        HybridState {
            objects: self.entities.iter().map(|e| e.count).collect(),
            roles: self.role_counts(),
        }
    }

    pub fn is_complete(&self) -> bool {
        self.entities.iter().all(|e| e.count == 0)
    }

    /// The team objective so far.
    pub fn objective(&self) -> f64 {
        match self.goal {
            TeamGoal::Time => self.makespan(),
            TeamGoal::Energy => self.robots.iter().map(|r| r.distance).sum(),
        }
    }

    pub fn makespan(&self) -> f64 {
        self.robots.iter().map(|r| r.busy_until).fold(0.0, f64::max)
    }

    /// The robots in each role, in [`crate::hybrid_state::ROLES`] order.
    pub(crate) fn role_counts(&self) -> [u32; 3] {
        let mut roles = [0; 3];
        for robot in &self.robots {
            roles[robot.role.index()] += 1;
        }
        roles
    }

    /// Writes the hybrid state's key (the key of [`TeamModel::state`]) into `key`.
    pub fn write_key(&self, key: &mut StateKey) {
        key.write(self.entities.iter().map(|e| e.count), self.role_counts());
    }

    /// The robot that takes an action of `role`: the one free first, ties by id. For a
    /// switch, the flexible robot in the other role.
    fn performer(&self, action: &PlanAction) -> Option<usize> {
        let wanted = |r: &ModelRobot| match action {
            PlanAction::Collect { role, .. } => r.role == *role,
            PlanAction::Sweep { .. } => r.role == Role::S,
            PlanAction::Switch { to } => {
                r.capability == Capability::SweepOrPick1
                    && r.role != *to
                    && r.capability.allows(*to)
            }
        };
        let mut first: Option<(usize, f64)> = None;
        for (i, r) in self.robots.iter().enumerate() {
            let sooner = |&(_, busy): &(usize, f64)| r.busy_until.total_cmp(&busy).is_lt();
            if wanted(r) && first.as_ref().is_none_or(sooner) {
                first = Some((i, r.busy_until));
            }
        }
        first.map(|(i, _)| i)
    }

    /// Executes `action` (EX) and returns what it did, with its reward (RS), or None if
    /// the action is not possible now.
    pub fn apply(&mut self, action: &PlanAction) -> Option<Outcome> {
        let robot = self.performer(action)?;
        self.apply_by(robot, action)
    }

    /// [`TeamModel::apply`] with what `known` holds computed beforehand (see
    /// `crate::plan_geometry`): the same outcome, bit for bit.
    pub fn apply_with(&mut self, known: &impl Precomputed, action: &PlanAction) -> Option<Outcome> {
        let robot = self.performer(action)?;
        self.execute(robot, action, known)
    }

    /// Executes `action` by robot `robot`, whatever its load (for a rescheduled plan).
    pub fn apply_by(&mut self, robot: usize, action: &PlanAction) -> Option<Outcome> {
        self.execute(robot, action, &Computed)
    }

    fn execute(
        &mut self,
        robot: usize,
        action: &PlanAction,
        known: &impl Precomputed,
    ) -> Option<Outcome> {
        let before = self.objective();
        let (start, end, cost, travelled) = match *action {
            PlanAction::Collect { entity, role } => {
                self.collect(robot, entity as usize, role, known)?
            }
            PlanAction::Sweep { from, to } => self.sweep(robot, from as usize, to as usize)?,
            PlanAction::Switch { to } => {
                let r = &mut self.robots[robot];
                r.role = to;
                let start = r.busy_until;
                (
                    start,
                    start + self.params.switch_time,
                    self.params.switch_time,
                    0.0,
                )
            }
        };
        let r = &mut self.robots[robot];
        r.busy_until = end;
        r.distance += travelled;
        let after = match self.goal {
            // Only this robot's time moved, and not back (`start` was its busy time): the
            // team's completion time is the larger of the two, exactly as the fold over
            // every robot gives it, for two fewer folds a learner's step.
            TeamGoal::Time if end >= start => before.max(end),
            _ => self.objective(),
        };
        Some(Outcome {
            robot,
            start,
            end,
            cost,
            reward: -(after - before),
        })
    }

    fn collect(
        &mut self,
        robot: usize,
        entity: usize,
        role: Role,
        known: &impl Precomputed,
    ) -> Option<(f64, f64, f64, f64)> {
        let count = self.entities.get(entity).filter(|e| e.count > 0)?.count;
        let trip = self.collect_trip(robot, entity, known);
        self.entities[entity].count -= (role.capacity() as u32).min(count);
        self.robots[robot].position = trip.drop_at;
        Some((trip.start, trip.end, trip.end - trip.start, trip.travelled))
    }

    /// When `robot` would end a collect of `entity` (whatever it holds now) taken next,
    /// in the model as it is: what [`TeamModel::apply_by`] would make its busy time.
    pub(crate) fn collect_ends(&self, robot: usize, entity: usize) -> f64 {
        self.collect_trip(robot, entity, &Computed).end
    }

    /// A collect of `entity` by `robot` taken next, without taking it (its entity's count
    /// aside, a collect's trip is the same whatever the entity holds).
    #[inline]
    fn collect_trip(&self, robot: usize, entity: usize, known: &impl Precomputed) -> CollectTrip {
        let target = &self.entities[entity];
        let (position, ready_at) = (target.position, target.ready_at);
        let trip = known.drop_trip(&self.params, entity, position);
        let p = &self.params;
        let r = &self.robots[robot];
        let to_entity = known
            .way(robot, entity)
            .unwrap_or_else(|| distance(r.position, position));
        let arrive = (r.busy_until + to_entity / p.speed).max(ready_at);
        CollectTrip {
            start: r.busy_until,
            end: arrive + p.pick_time + trip.back / p.speed + p.drop_time,
            travelled: to_entity + trip.back,
            drop_at: trip.at,
        }
    }

    fn sweep(&mut self, robot: usize, from: usize, to: usize) -> Option<(f64, f64, f64, f64)> {
        if from == to || self.entities.get(from)?.count == 0 || self.entities.get(to)?.count == 0 {
            return None;
        }
        let p = &self.params;
        let (a, b) = (self.entities[from].position, self.entities[to].position);
        let SweepWay {
            line_up,
            stop,
            left_at,
        } = p.sweep_geometry.way(a, b);
        let r = &self.robots[robot];
        let approach = distance(r.position, line_up);
        let push = distance(line_up, stop);
        let start = r.busy_until;
        let landed = start + approach / p.speed + push / (p.speed * p.sweep_speed_factor);
        let back_off = distance(stop, left_at);
        // From standstill to standstill over a short way: half the top speed on average.
        let end = landed + 2.0 * back_off / p.speed;
        let moved = self.entities[from].count;
        self.entities[from].count = 0;
        let target = &mut self.entities[to];
        target.count += moved;
        target.ready_at = target.ready_at.max(landed);
        self.robots[robot].position = left_at;
        Some((start, end, end - start, approach + push + back_off))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub fn params() -> ModelParams {
        ModelParams::default_field()
    }

    /// Entities as property tests draw them: `entities` of them, each of `counts`
    /// objects, at places on a `side` × `side` m field.
    pub fn piles(
        side: f64,
        counts: std::ops::Range<u32>,
        entities: std::ops::Range<usize>,
    ) -> impl proptest::strategy::Strategy<Value = Vec<(Point, u32)>> {
        use proptest::strategy::Strategy;
        let pile = ((0.0..side, 0.0..side), counts).prop_map(|((x, y), count)| ([x, y], count));
        proptest::collection::vec(pile, entities)
    }

    pub fn model(robots: &[(Capability, Role)], entities: &[(Point, u32)]) -> TeamModel {
        TeamModel {
            robots: robots
                .iter()
                .enumerate()
                .map(|(id, &(capability, role))| ModelRobot::idle(id, capability, role, [5.0, 5.0]))
                .collect(),
            entities: entities
                .iter()
                .map(|&(position, count)| ModelEntity {
                    position,
                    count,
                    ready_at: 0.0,
                })
                .collect(),
            params: params(),
            goal: TeamGoal::Time,
        }
    }

    #[test]
    fn a_collect_costs_the_trip_there_the_pick_and_the_trip_back() {
        let mut m = model(&[(Capability::P2, Role::P2)], &[([9.0, 5.0], 3)]);
        let outcome = m
            .apply(&PlanAction::Collect {
                entity: 0,
                role: Role::P2,
            })
            .unwrap();
        // 4 m out at 0.5 m/s, pick 1 s, 3.5 m back to the zone's half radius, drop 0.5 s.
        assert!(
            (outcome.end - (8.0 + 1.0 + 7.0 + 0.5)).abs() < 1e-9,
            "{outcome:?}"
        );
        assert!(
            (outcome.reward + outcome.end).abs() < 1e-9,
            "reward = −makespan increase"
        );
        assert_eq!(m.entities[0].count, 1, "P2 takes two");
    }

    #[test]
    fn sweeps_merge_entities_and_collects_wait_for_them() {
        let mut m = model(
            &[(Capability::P2, Role::P2), (Capability::S, Role::S)],
            &[([8.0, 5.0], 1), ([8.0, 6.0], 1)],
        );
        let sweep = m.apply(&PlanAction::Sweep { from: 1, to: 0 }).unwrap();
        assert_eq!(m.state().objects, vec![2, 0]);
        let collect = m
            .apply(&PlanAction::Collect {
                entity: 0,
                role: Role::P2,
            })
            .unwrap();
        let p = params();
        let arrive = collect.end - p.pick_time - p.drop_time - 2.5 / p.speed;
        // The pile is ready when it landed; the sweeper backs off after that.
        let landed = sweep.end - 2.0 * p.sweep_geometry.back_off / p.speed;
        assert!(arrive >= landed - 1e-9, "the collect waited for the sweep");
        assert!(m.is_complete());
    }

    #[test]
    fn the_energy_goal_rewards_distance_not_time() {
        let mut m = model(&[(Capability::P1, Role::P1)], &[([9.0, 5.0], 1)]);
        m.goal = TeamGoal::Energy;
        let outcome = m
            .apply(&PlanAction::Collect {
                entity: 0,
                role: Role::P1,
            })
            .unwrap();
        assert!(
            (outcome.reward + 7.5).abs() < 1e-9,
            "4 m out, 3.5 m back: {outcome:?}"
        );
    }
}
