//! The exact reference (for small instances): exhaustive search of the same planning model.
//!
//! Depth-first over every action sequence of the [`TeamModel`], cutting a branch as soon
//! as its objective reaches the best complete plan's, or as soon as a lower bound does:
//! every object still lying out must be fetched by some robot, so the team cannot finish
//! before the earliest any picker could bring back the farthest remaining entity. It is
//! exponential; use it up to about 8 objects ([`EXACT_OBJECT_LIMIT`]).

use geometry::distance;
use protocol::team::TeamGoal;
use protocol::Role;

use crate::action_space;
use crate::model::{PlanAction, TeamModel};
use crate::plan_geometry::PlanGeometry;

pub const EXACT_OBJECT_LIMIT: u32 = 8;

#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    pub objective: f64,
    pub actions: Vec<PlanAction>,
    pub nodes: u64,
}

/// The best plan of the model, or None beyond [`EXACT_OBJECT_LIMIT`] objects.
pub fn optimum(model: &TeamModel) -> Option<Optimum> {
    let objects: u32 = model.entities.iter().map(|e| e.count).sum();
    if objects > EXACT_OBJECT_LIMIT {
        return None;
    }
    let mut search = Search {
        geometry: PlanGeometry::of(model),
        best: f64::INFINITY,
        best_actions: Vec::new(),
        path: Vec::new(),
        nodes: 0,
        depth_limit: 3 * objects as usize + 4,
    };
    search.visit(model);
    Some(Optimum {
        objective: search.best,
        actions: search.best_actions,
        nodes: search.nodes,
    })
}

struct Search {
    /// The model's geometry: entities do not move, so one serves every node.
    geometry: PlanGeometry,
    best: f64,
    best_actions: Vec<PlanAction>,
    path: Vec<PlanAction>,
    nodes: u64,
    depth_limit: usize,
}

impl Search {
    fn visit(&mut self, model: &TeamModel) {
        self.nodes += 1;
        if model.is_complete() {
            let objective = model.objective();
            if objective < self.best {
                self.best = objective;
                self.best_actions.clone_from(&self.path);
            }
            return;
        }
        if self.path.len() >= self.depth_limit || lower_bound(model) >= self.best {
            return;
        }
        let mut actions = Vec::new();
        action_space::write(model, &self.geometry, &mut actions);
        for action in actions {
            // Switching back and forth only loses time; one switch per direction suffices.
            if self.path.contains(&action) && matches!(action, PlanAction::Switch { .. }) {
                continue;
            }
            let mut next = model.clone();
            if next.apply_with(&self.geometry, &action).is_none() {
                continue;
            }
            self.path.push(action);
            self.visit(&next);
            self.path.pop();
        }
    }
}

/// No plan from here can do better than this.
fn lower_bound(model: &TeamModel) -> f64 {
    match model.goal {
        TeamGoal::Energy => model.objective(),
        TeamGoal::Time => {
            let p = &model.params;
            let fetch = |at: [f64; 2]| {
                model
                    .robots
                    .iter()
                    .filter(|r| r.capability.allows(Role::P1) || r.capability.allows(Role::P2))
                    .map(|r| {
                        let out = distance(r.position, at) / p.speed;
                        let back =
                            (distance(at, p.deposit) - p.deposit_radius * 0.5).max(0.0) / p.speed;
                        r.busy_until + out + p.pick_time + back + p.drop_time
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let fetches = model
                .entities
                .iter()
                .filter(|e| e.count > 0)
                .map(|e| fetch(e.position));
            // Without sweeps every remaining entity is fetched where it lies. A sweeper
            // can move objects onto another entity, but only onto one that exists, so
            // at least the nearest fetch remains.
            let can_sweep = model.robots.iter().any(|r| r.capability.allows(Role::S));
            let bound = if can_sweep {
                fetches.fold(f64::INFINITY, f64::min)
            } else {
                fetches.fold(0.0, f64::max)
            };
            bound.max(model.makespan())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::model;
    use crate::plan::plan;
    use crate::q_learning::{Budget, LearningConfig, QTable};
    use protocol::Capability;

    #[test]
    fn the_optimum_of_a_tiny_instance_is_obvious() {
        // Two objects, one on each side, two P1 robots: one each, in parallel.
        let m = model(
            &[(Capability::P1, Role::P1), (Capability::P1, Role::P1)],
            &[([9.0, 5.0], 1), ([1.0, 5.0], 1)],
        );
        let best = optimum(&m).unwrap();
        // 4 m out, pick 1 s, 3.5 m back, drop 0.5 s, at 0.5 m/s: 16.5 s.
        assert!((best.objective - 16.5).abs() < 1e-9, "{best:?}");
    }

    #[test]
    fn q_learning_reaches_the_optimum_on_small_foraging_instances() {
        let m = model(
            &[
                (Capability::P2, Role::P2),
                (Capability::SweepOrPick1, Role::S),
            ],
            &[([2.0, 2.0], 2), ([8.0, 2.0], 1), ([8.0, 8.5], 1)],
        );
        let best = optimum(&m).unwrap();
        let config = LearningConfig {
            budget: Budget::Episodes(1500),
            seed: 2,
            ..LearningConfig::default()
        };
        let learned = plan(&m, &config, &mut QTable::default());
        let mut replay = m.clone();
        for action in &learned.best_actions {
            replay.apply(action);
        }
        let gap = replay.objective() / best.objective - 1.0;
        assert!(gap < 1e-9, "π* is optimal within 1500 episodes: gap {gap}");
    }

    #[test]
    fn large_instances_are_refused() {
        let m = model(&[(Capability::P2, Role::P2)], &[([2.0, 2.0], 9)]);
        assert!(optimum(&m).is_none());
    }
}
