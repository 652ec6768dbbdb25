//! ES → NP → DP in one call: from a robot's view to the team plan.
//!
//! Every robot runs this same function; with the same view and seed, every robot gets the
//! same plan (its digest shows it), which is the think-alike assumption.

use geometry::distance;
use protocol::team::TeamGoal;
use protocol::Role;

use crate::hybrid_state::StateKey;
use crate::model::{
    ModelEntity, ModelParams, ModelRobot, PlanAction, SweepGeometry, SweepModel, TeamModel,
};
use crate::perception::{competitive_entities, Entity, PerceptionConfig};
use crate::plan::{plan, Plan};
use crate::q_learning::{LearningConfig, QTable};
use crate::sensation::{NoiseModel, View};

#[derive(Debug, Clone, PartialEq)]
pub struct BrainConfig {
    pub learning: LearningConfig,
    pub goal: TeamGoal,
    /// NP's cluster size: objects within this distance of a centre are taken together.
    /// By default 0.8 × the pick reach, so that a robot stopped at the centre reaches all.
    pub pick_radius_factor: f64,
    /// Pushing with the plow runs at this fraction of the top speed (model only). The
    /// sweep controller pushes at full speed; with 1.0 the model's sweep times are
    /// within 10 % of the physical ones (`forage-lab sweep`).
    pub sweep_speed_factor: f64,
    /// The model's sweeps push an entity at most this far, m.
    pub max_push_m: f64,
    pub noise: NoiseModel,
    /// Relearn when an object moved more than this, m, without being carried.
    pub relearn_tolerance: f64,
    /// A free object missed this many ticks in a row is taken as gone (object memory).
    pub miss_memory_ticks: u64,
    /// Relearning warm-starts from the previous Q table while it holds at most this many
    /// states; a larger table is dropped and learning starts afresh. Without the bound,
    /// a noisy run that relearns thousands of times grows the table by gigabytes.
    pub max_warm_states: usize,
}

/// The default longest push, m: `forage-lab sweep` lands every isolated push up to 8 m,
/// but in a field longer pushes sweep up other objects and shed parts of the pile.
pub const MAX_PUSH_M: f64 = 2.5;

impl Default for BrainConfig {
    fn default() -> Self {
        Self {
            learning: LearningConfig::default(),
            goal: TeamGoal::Time,
            pick_radius_factor: 0.8,
            sweep_speed_factor: 1.0,
            max_push_m: MAX_PUSH_M,
            noise: NoiseModel::default(),
            relearn_tolerance: 0.05,
            miss_memory_ticks: 20,
            max_warm_states: 50_000,
        }
    }
}

/// A plan, with the entities it refers to (entity index → object ids).
#[derive(Debug, Clone, PartialEq)]
pub struct TeamPlan {
    pub entities: Vec<Entity>,
    /// `object_ids[e]`: the arena's ids of entity e's members.
    pub object_ids: Vec<Vec<usize>>,
    /// Arena robot id of each model robot (dead robots are not planned for).
    pub robot_ids: Vec<usize>,
    pub plan: Plan,
}

impl TeamPlan {
    /// Where arena robot `robot` stands among the plan's robots (its list in
    /// `plan.tasks`, its role in `plan.roles`), if it is in the plan.
    pub fn slot_of(&self, robot: usize) -> Option<usize> {
        self.robot_ids.iter().position(|&r| r == robot)
    }

    /// The tasks of arena robot `robot`, or none if it is not in the plan.
    pub fn tasks_of(&self, robot: usize) -> &[PlanAction] {
        self.slot_of(robot)
            .map_or(&[], |i| self.plan.tasks[i].as_slice())
    }

    /// The role arena robot `robot`'s list leaves it in, if it is in the plan.
    pub fn role_of(&self, robot: usize) -> Option<Role> {
        self.slot_of(robot).map(|i| self.plan.roles[i])
    }

    /// The plan's sweeps, as (from, to) entity pairs: robot by robot, each robot's in
    /// its list's order.
    pub fn sweeps(&self) -> Vec<(usize, usize)> {
        self.plan
            .tasks
            .iter()
            .flatten()
            .filter_map(|a| match *a {
                PlanAction::Sweep { from, to } => Some((from as usize, to as usize)),
                _ => None,
            })
            .collect()
    }

    /// The objects a sweep of the plan moves, while the sweeps run: those pushed, and
    /// those of the entity they are pushed onto, which the arriving pile nudges. Sweep by
    /// sweep, the pushed entity's then the target's (an object may appear twice).
    pub fn swept_objects(&self) -> Vec<usize> {
        self.sweeps()
            .into_iter()
            .flat_map(|(from, to)| self.object_ids[from].iter().chain(&self.object_ids[to]))
            .copied()
            .collect()
    }

    /// The entity whose members include arena object `object`, if any.
    pub fn entity_of(&self, object: usize) -> Option<usize> {
        self.object_ids.iter().position(|ids| ids.contains(&object))
    }

    /// Where the plan's sweeps leave the objects of `entity`: the last entity along its
    /// chain of sweeps (itself if it is not swept). The model sweeps an entity away at
    /// most once and never onto an emptied one, so a chain has no cycle; the bound on
    /// its length only guards a plan made some other way.
    pub fn swept_to(&self, entity: usize) -> usize {
        let sweeps = self.sweeps();
        let mut at = entity;
        for _ in 0..sweeps.len() {
            match sweeps.iter().find(|(from, _)| *from == at) {
                Some(&(_, to)) => at = to,
                None => break,
            }
        }
        at
    }

    /// Every object the plan's sweeps bring onto `entity`, directly or along a chain of
    /// sweeps (a pile swept onto a pile that is swept on), each with the centre of the
    /// entity it was planned in. Each entity's objects appear once, however many sweeps
    /// or cycles lead from it.
    pub fn swept_into(&self, entity: usize) -> Vec<(usize, geometry::Point)> {
        let sweeps = self.sweeps();
        let mut found = Vec::new();
        let mut frontier = vec![entity];
        let mut seen = vec![entity];
        while let Some(onto) = frontier.pop() {
            for &(from, _) in sweeps.iter().filter(|&&(_, to)| to == onto) {
                if seen.contains(&from) {
                    continue;
                }
                seen.push(from);
                frontier.push(from);
                let origin = self.entities[from].center;
                found.extend(self.object_ids[from].iter().map(|&o| (o, origin)));
            }
        }
        found
    }
}

impl TeamModel {
    /// The model of a view whose free objects NP grouped into `entities`. Dead robots are
    /// left out; a robot that carries objects first delivers them.
    pub fn from_view(view: &View, entities: &[Entity], goal: TeamGoal, sweep: SweepModel) -> Self {
        let info = &view.info;
        let params = ModelParams {
            deposit: [info.deposit_center[0] as f64, info.deposit_center[1] as f64],
            deposit_radius: info.deposit_radius as f64,
            speed: info.max_speed as f64,
            sweep_speed_factor: sweep.speed_factor,
            max_push: sweep.max_push,
            sweep_geometry: SweepGeometry::for_world(info),
            pick_time: info.pick_time_s as f64,
            drop_time: info.drop_time_s as f64,
            switch_time: info.switch_time_s as f64,
        };
        let robots = view
            .robots
            .iter()
            .filter(|r| r.alive)
            .map(|r| {
                let mut busy_until = r.busy_s;
                let mut position = r.position;
                if r.carrying > 0 {
                    let d = (distance(r.position, params.deposit) - params.deposit_radius * 0.5)
                        .max(0.0);
                    busy_until += d / params.speed + params.drop_time;
                    position = params.deposit;
                }
                ModelRobot {
                    id: r.id,
                    capability: r.capability,
                    role: r.role,
                    position,
                    busy_until,
                    distance: 0.0,
                }
            })
            .collect();
        let entities = entities
            .iter()
            .map(|e| ModelEntity {
                position: e.center,
                count: e.members.len() as u32,
                ready_at: 0.0,
            })
            .collect();
        Self {
            robots,
            entities,
            params,
            goal,
        }
    }
}

/// NP for `view`: its free objects grouped into entities.
pub fn perceive(view: &View, config: &BrainConfig) -> Vec<Entity> {
    let points: Vec<[f64; 2]> = view.objects.iter().map(|o| o.position).collect();
    let perception = PerceptionConfig::new(
        view.info.reach as f64 * config.pick_radius_factor,
        [view.info.arena[0] as f64, view.info.arena[1] as f64],
        config.learning.seed,
    );
    let _span = tracing::trace_span!(target: "profile", "np").entered();
    competitive_entities(&points, &perception)
}

/// The team model DP learns in for `view`, whose free objects NP grouped into `entities`.
pub fn model_for(view: &View, entities: &[Entity], config: &BrainConfig) -> TeamModel {
    let sweep = SweepModel {
        speed_factor: config.sweep_speed_factor,
        max_push: config.max_push_m,
    };
    TeamModel::from_view(view, entities, config.goal, sweep)
}

/// NP then DP for `view`, warm-starting from `table`.
pub fn perceive_and_plan(
    view: &View,
    config: &BrainConfig,
    table: &mut QTable<StateKey, PlanAction>,
) -> TeamPlan {
    let entities = perceive(view, config);
    let object_ids = entities
        .iter()
        .map(|e| e.members.iter().map(|&m| view.objects[m].id).collect())
        .collect();
    let model = model_for(view, &entities, config);
    let robot_ids = model.robots.iter().map(|r| r.id).collect();
    let plan = {
        let _span = tracing::trace_span!(target: "profile", "dp").entered();
        plan(&model, &config.learning, table)
    };
    TeamPlan {
        entities,
        object_ids,
        robot_ids,
        plan,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plan over entities with these centres and member ids, whose robots' lists are
    /// `tasks`.
    fn team(entities: &[([f64; 2], &[usize])], tasks: Vec<Vec<PlanAction>>) -> TeamPlan {
        let robots = tasks.len();
        TeamPlan {
            entities: entities
                .iter()
                .map(|&(center, ids)| Entity {
                    members: (0..ids.len()).collect(),
                    center,
                })
                .collect(),
            object_ids: entities.iter().map(|&(_, ids)| ids.to_vec()).collect(),
            robot_ids: (0..robots).collect(),
            plan: Plan {
                digest: 0,
                predicted_completion_s: 0.0,
                tasks,
                roles: vec![Role::S; robots],
                sweeps_done_s: vec![0.0; entities.len()],
                learning_episodes: 0,
                q_updates: 0,
                q_states: 0,
                best_actions: Vec::new(),
            },
        }
    }

    fn sweep(from: usize, to: usize) -> PlanAction {
        PlanAction::sweep(from, to)
    }

    fn collect(entity: usize) -> PlanAction {
        PlanAction::collect(entity, Role::P2)
    }

    /// Entities a (objects 10, 11), b (12), c (13) and d (14, 15), at known centres.
    const FIELD: [([f64; 2], &[usize]); 4] = [
        ([1.0, 1.0], &[10, 11]),
        ([2.0, 1.5], &[12]),
        ([3.0, 2.25], &[13]),
        ([8.0, 8.0], &[14, 15]),
    ];

    /// The sweeper's list a → b → c, then a collect of c by a second robot.
    fn a_chain() -> TeamPlan {
        team(
            &FIELD,
            vec![
                vec![PlanAction::Switch { to: Role::S }, sweep(0, 1), sweep(1, 2)],
                vec![collect(3), collect(2)],
            ],
        )
    }

    #[test]
    fn the_sweeps_are_every_robots_sweeps_in_list_order() {
        assert_eq!(a_chain().sweeps(), vec![(0, 1), (1, 2)]);
        let two_sweepers = team(
            &FIELD,
            vec![vec![sweep(1, 2), collect(0)], vec![sweep(3, 0)]],
        );
        assert_eq!(two_sweepers.sweeps(), vec![(1, 2), (3, 0)]);
        assert!(team(&FIELD, vec![vec![collect(0)]]).sweeps().is_empty());
    }

    #[test]
    fn the_swept_objects_are_each_sweeps_pile_and_target() {
        assert_eq!(a_chain().swept_objects(), vec![10, 11, 12, 12, 13]);
        assert!(team(&FIELD, vec![vec![collect(0)]])
            .swept_objects()
            .is_empty());
    }

    #[test]
    fn swept_to_follows_the_chain_to_its_end() {
        let chain = a_chain();
        assert_eq!(chain.swept_to(0), 2);
        assert_eq!(chain.swept_to(1), 2);
        assert_eq!(chain.swept_to(2), 2, "the chain's end is not swept");
        assert_eq!(chain.swept_to(3), 3, "d is not swept");
        let two_onto_c = team(&FIELD, vec![vec![sweep(0, 2)], vec![sweep(1, 2)]]);
        assert_eq!((two_onto_c.swept_to(0), two_onto_c.swept_to(1)), (2, 2));
        assert_eq!(chain.entity_of(11), Some(0));
        assert_eq!(chain.entity_of(99), None);
    }

    #[test]
    fn swept_into_follows_the_chain_with_the_planned_centres() {
        let team = a_chain();
        let b = FIELD[1].0;
        let a = FIELD[0].0;
        assert_eq!(team.swept_into(2), vec![(12, b), (10, a), (11, a)]);
        assert_eq!(team.swept_into(1), vec![(10, a), (11, a)]);
        assert!(team.swept_into(0).is_empty(), "nothing is swept onto a");
        assert!(team.swept_into(3).is_empty(), "d is only collected");
    }

    #[test]
    fn swept_into_repeats_no_pile_for_duplicate_sweeps_or_cycles() {
        let (a, b, c) = (FIELD[0].0, FIELD[1].0, FIELD[2].0);
        let twice = team(
            &FIELD,
            vec![vec![sweep(0, 1), sweep(0, 1)], vec![sweep(0, 1)]],
        );
        assert_eq!(twice.swept_into(1), vec![(10, a), (11, a)]);
        let cycle = team(&FIELD, vec![vec![sweep(0, 1), sweep(1, 2), sweep(2, 0)]]);
        assert_eq!(cycle.swept_into(0), vec![(13, c), (12, b)]);
        assert_eq!(cycle.swept_into(2), vec![(12, b), (10, a), (11, a)]);
        let onto_itself = team(&FIELD, vec![vec![sweep(3, 3)]]);
        assert!(onto_itself.swept_into(3).is_empty());
    }
}
