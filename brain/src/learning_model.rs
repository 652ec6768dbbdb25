//! The team model as DP's learning environment (Table I): the hybrid state's key (eq. 5),
//! the model's pseudo-actions, and RS's rewards scaled to about −1 per episode, so that
//! one temperature schedule suits every arena and every size.

use std::rc::Rc;

use protocol::Role;

use crate::action_space;
use crate::hybrid_state::StateKey;
use crate::model::{PlanAction, TeamModel};
use crate::plan_geometry::PlanGeometry;
use crate::q_learning::Environment;

/// The team model with its reward scale and its geometry (computed once).
#[derive(Clone)]
pub struct ScaledModel {
    model: TeamModel,
    scale: f64,
    geometry: Rc<PlanGeometry>,
    /// The model is complete: known after each step, asked several times a step.
    complete: bool,
}

impl ScaledModel {
    /// The model of a whole plan: rewards divided by the objective of a naive plan (each
    /// object collected alone by the first robot able to), an upper estimate of any
    /// sensible plan's objective.
    pub fn whole(model: &TeamModel) -> Self {
        let geometry = PlanGeometry::of(model);
        let scale = naive(model, &geometry).objective().max(1.0);
        Self {
            model: model.clone(),
            scale,
            geometry: Rc::new(geometry),
            complete: model.is_complete(),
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
        model.apply_with_drops(geometry.drop_trips(), &action);
        taken.push(action);
    }
    taken
}

impl Environment for ScaledModel {
    type Key = StateKey;
    type Action = PlanAction;
    fn write_key(&self, key: &mut StateKey) {
        self.model.write_key(key);
    }
    fn write_actions(&self, actions: &mut Vec<PlanAction>) {
        action_space::write(&self.model, &self.geometry, actions);
    }
    fn step(&mut self, action: PlanAction) -> f64 {
        let outcome = self
            .model
            .apply_with_drops(self.geometry.drop_trips(), &action);
        self.complete = self.model.is_complete();
        outcome.map_or(-1e3, |outcome| outcome.reward / self.scale)
    }
    fn is_terminal(&self) -> bool {
        self.complete
    }
}
