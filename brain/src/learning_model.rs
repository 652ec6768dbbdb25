//! The team model as DP's learning environment (Table I): the hybrid state's key (eq. 5),
//! the model's pseudo-actions, and RS's rewards scaled to about −1 per episode, so that
//! one temperature schedule suits every arena and every size.

use std::rc::Rc;

use geometry::Point;
use protocol::Role;

use crate::action_space::{self, Listing};
use crate::hybrid_state::StateKey;
use crate::model::{DropTrip, ModelParams, PlanAction, Precomputed, TeamModel};
use crate::plan_geometry::PlanGeometry;
use crate::q_learning::Environment;

/// The team model with its reward scale and its geometry (computed once).
pub struct ScaledModel {
    model: TeamModel,
    scale: f64,
    geometry: Rc<PlanGeometry>,
    /// The model's state key and what its actions depend on (which also says whether it
    /// is complete), kept up to date a step at a time: a step changes one or two
    /// entities' counts, or the roles.
    key: StateKey,
    listing: Listing,
    /// Each robot's last collect, if it stands where that collect's load was dropped: its
    /// way to the next collect is then in the geometry.
    dropped_at: Vec<Option<usize>>,
}

/// By field, so that [`Clone::clone_from`] (the learner's reset to its start at every
/// episode) reuses the model's lists and the robots' places.
impl Clone for ScaledModel {
    fn clone(&self) -> Self {
        Self {
            model: self.model.clone(),
            scale: self.scale,
            geometry: Rc::clone(&self.geometry),
            key: self.key.clone(),
            listing: self.listing.clone(),
            dropped_at: self.dropped_at.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.model.clone_from(&source.model);
        self.scale = source.scale;
        self.geometry.clone_from(&source.geometry);
        self.key.copy_from(&source.key);
        self.listing.clone_from(&source.listing);
        self.dropped_at.clone_from(&source.dropped_at);
    }
}

/// The geometry, and where each robot stands if it dropped a load last.
struct Placed<'m> {
    geometry: &'m PlanGeometry,
    dropped_at: &'m [Option<usize>],
}

impl Precomputed for Placed<'_> {
    #[inline]
    fn drop_trip(&self, params: &ModelParams, entity: usize, at: Point) -> DropTrip {
        self.geometry.drop_trip(params, entity, at)
    }

    #[inline]
    fn way(&self, robot: usize, entity: usize) -> Option<f64> {
        let dropped = self.dropped_at[robot]?;
        self.geometry.way_from_drop(dropped, entity)
    }
}

impl ScaledModel {
    /// The model of a whole plan: rewards divided by the objective of a naive plan (each
    /// object collected alone by the first robot able to), an upper estimate of any
    /// sensible plan's objective.
    pub fn whole(model: &TeamModel) -> Self {
        let geometry = PlanGeometry::of(model);
        let scale = naive(model, &geometry).objective().max(1.0);
        let mut key = StateKey::default();
        model.write_key(&mut key);
        Self {
            model: model.clone(),
            scale,
            geometry: Rc::new(geometry),
            key,
            listing: Listing::of(model),
            dropped_at: vec![None; model.robots.len()],
        }
    }
}

/// `model` after the naive plan: every entity collected by whoever can, switching
/// flexible sweepers to pickers.
fn naive(model: &TeamModel, geometry: &PlanGeometry) -> TeamModel {
    let mut naive = model.clone();
    complete_naively(&mut naive, geometry);
    naive
}

/// Completes `model` the naive way: the first collect possible, or else a flexible
/// sweeper's switch to picking, until nothing is left or nothing is possible. Returns the
/// actions taken.
pub fn complete_naively(model: &mut TeamModel, geometry: &PlanGeometry) -> Vec<PlanAction> {
    let mut taken = Vec::new();
    let mut actions = Vec::new();
    while !model.is_complete() {
        action_space::write(model, geometry, &mut actions);
        let Some(action) = actions.iter().copied().find(|a| {
            matches!(
                a,
                PlanAction::Collect { .. } | PlanAction::Switch { to: Role::P1 }
            )
        }) else {
            break;
        };
        model.apply_with(geometry, &action);
        taken.push(action);
    }
    taken
}

impl ScaledModel {
    /// Writes what `action`, just taken, changed into the key.
    fn follow_in_key(&mut self, action: PlanAction) {
        let count = |model: &TeamModel, entity: u32| model.entities[entity as usize].count;
        match action {
            PlanAction::Collect { entity, .. } => {
                self.key
                    .set_count(entity as usize, count(&self.model, entity));
            }
            PlanAction::Sweep { from, to } => {
                self.key.set_count(from as usize, count(&self.model, from));
                self.key.set_count(to as usize, count(&self.model, to));
            }
            PlanAction::Switch { .. } => self.key.set_roles(self.model.role_counts()),
        }
    }
}

impl Environment for ScaledModel {
    type Key = StateKey;
    type Action = PlanAction;
    fn key(&self) -> &StateKey {
        &self.key
    }
    fn write_actions(&self, actions: &mut Vec<PlanAction>) {
        self.listing.write(&self.geometry, actions);
    }
    fn count_actions(&self, _: &mut Vec<PlanAction>) -> usize {
        self.listing.count(&self.geometry)
    }
    fn nth_action(&self, n: usize, _: &mut Vec<PlanAction>) -> PlanAction {
        self.listing
            .nth(&self.geometry, n)
            .expect("n is below the count")
    }
    fn step(&mut self, action: PlanAction) -> f64 {
        let known = Placed {
            geometry: &self.geometry,
            dropped_at: &self.dropped_at,
        };
        let outcome = self.model.apply_with(&known, &action);
        if let Some(outcome) = &outcome {
            self.follow_in_key(action);
            self.listing.follow(&self.model, action);
            self.dropped_at[outcome.robot] = match action {
                PlanAction::Collect { entity, .. } => Some(entity as usize),
                PlanAction::Sweep { .. } => None,
                PlanAction::Switch { .. } => self.dropped_at[outcome.robot],
            };
        }
        outcome.map_or(-1e3, |outcome| outcome.reward / self.scale)
    }
    fn is_terminal(&self) -> bool {
        self.listing.nothing_left()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action_space::tests::capability_and_role;
    use crate::model::tests::{model, piles};
    use proptest::prelude::*;
    use protocol::team::TeamGoal;

    proptest! {
        /// What the learner's model keeps up to date step by step (the key, the listing,
        /// whether it is complete, which robots stand where they dropped a load) is what
        /// reading the whole model again gives, along any episode; and the actions it
        /// counts and names are the ones it lists.
        #[test]
        fn what_a_step_keeps_up_to_date_is_what_the_model_says(
            robots in proptest::collection::vec(capability_and_role(), 1..5),
            entities in piles(20.0, 0..4, 1..40),
            picks in proptest::collection::vec(0usize..1000, 1..60),
            max_push in 0.5f64..30.0,
            energy in proptest::bool::ANY,
        ) {
            let mut m = model(&robots, &entities);
            m.params.max_push = max_push;
            if energy {
                m.goal = TeamGoal::Energy;
            }
            let mut env = ScaledModel::whole(&m);
            // The same steps, every one computed in full.
            let mut plain = m.clone();
            let mut actions = Vec::new();
            for pick in picks {
                env.write_actions(&mut actions);
                prop_assert_eq!(env.count_actions(&mut Vec::new()), actions.len());
                if actions.is_empty() || env.is_terminal() {
                    break;
                }
                let n = pick % actions.len();
                prop_assert_eq!(env.nth_action(n, &mut Vec::new()), actions[n]);
                let reward = env.step(actions[n]);
                let before = plain.objective();
                let outcome = plain.apply(&actions[n]).expect("a listed action is possible");
                prop_assert_eq!(&env.model, &plain, "the model as computed in full");
                prop_assert_eq!(reward, outcome.reward / env.scale);
                prop_assert_eq!(outcome.reward, -(plain.objective() - before), "RS's reward");
                prop_assert_eq!(&env.key, &env.model.state().key());
                prop_assert_eq!(&env.listing, &Listing::of(&env.model));
                prop_assert_eq!(env.is_terminal(), env.model.is_complete());
                for (robot, dropped) in env.model.robots.iter().zip(&env.dropped_at) {
                    if let Some(entity) = *dropped {
                        let drop = env.geometry.drop_trips()[entity].at;
                        prop_assert_eq!(robot.position, drop, "the robot stands where it dropped");
                    }
                }
            }
            // The learner's reset for its next episode leaves nothing of this one.
            let start = ScaledModel::whole(&m);
            env.clone_from(&start);
            prop_assert_eq!(&env.model, &start.model);
            prop_assert_eq!(&env.key, &start.key);
            prop_assert_eq!(&env.listing, &start.listing);
            prop_assert_eq!(&env.dropped_at, &start.dropped_at);
            prop_assert_eq!(env.scale, start.scale);
            prop_assert_eq!(&*env.geometry, &*start.geometry);
        }

        /// The learner's contract (`q_learning::Environment`): within a run, states of
        /// one key offer one list of actions, however they were reached (flexible robots
        /// in other roles, entities emptied in another order), over many episodes from
        /// one start.
        #[test]
        fn states_of_one_key_offer_one_list(
            robots in proptest::collection::vec(capability_and_role(), 1..5),
            entities in piles(20.0, 0..4, 1..12),
            episodes in proptest::collection::vec(proptest::collection::vec(0usize..1000, 1..30), 1..12),
        ) {
            let start = ScaledModel::whole(&model(&robots, &entities));
            let mut lists: std::collections::HashMap<StateKey, Vec<PlanAction>> = Default::default();
            for picks in episodes {
                let mut env = start.clone();
                for pick in picks {
                    let mut actions = Vec::new();
                    env.write_actions(&mut actions);
                    let listed = lists.entry(env.key().clone()).or_insert_with(|| actions.clone());
                    prop_assert_eq!(&*listed, &actions, "{:?}", env.key());
                    if actions.is_empty() || env.is_terminal() {
                        break;
                    }
                    env.step(actions[pick % actions.len()]);
                }
            }
        }
    }
}
