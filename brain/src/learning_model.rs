//! The team model as DP's learning environment (Table I): the hybrid state's key (eq. 5),
//! the model's pseudo-actions, and RS's rewards scaled to about −1 per episode, so that
//! one temperature schedule suits every arena and every size.

use std::rc::Rc;

use protocol::Role;

use crate::hybrid_state::StateKey;
use crate::model::{PlanAction, SweepTargets, TeamModel};
use crate::q_learning::Environment;

/// The team model with its reward scale and its sweep targets (computed once).
#[derive(Clone)]
pub struct ScaledModel {
    model: TeamModel,
    scale: f64,
    targets: Rc<SweepTargets>,
}

impl ScaledModel {
    /// The model of a whole plan: rewards divided by the objective of a naive plan (each
    /// object collected alone by the first robot able to), an upper estimate of any
    /// sensible plan's objective.
    pub fn whole(model: &TeamModel) -> Self {
        let targets = SweepTargets::of(model);
        let scale = naive(model, &targets).objective().max(1.0);
        Self {
            model: model.clone(),
            scale,
            targets: Rc::new(targets),
        }
    }
}

/// `model` after the naive plan: every entity collected by whoever can, switching
/// flexible sweepers to pickers.
fn naive(model: &TeamModel, targets: &SweepTargets) -> TeamModel {
    let mut naive = model.clone();
    complete_naively(&mut naive, targets);
    naive
}

/// Completes `model` the naive way: the first collect possible, or else a flexible
/// sweeper's switch to picking, until nothing is left or nothing is possible. Returns the
/// actions taken.
pub fn complete_naively(model: &mut TeamModel, targets: &SweepTargets) -> Vec<PlanAction> {
    let mut taken = Vec::new();
    let mut actions = Vec::new();
    while !model.is_complete() {
        model.write_actions(targets, &mut actions);
        let Some(action) = actions.iter().copied().find(|a| {
            matches!(
                a,
                PlanAction::Collect { .. } | PlanAction::Switch { to: Role::P1 }
            )
        }) else {
            break;
        };
        model.apply(&action);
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
        self.model.write_actions(&self.targets, actions);
    }
    fn step(&mut self, action: PlanAction) -> f64 {
        self.model
            .apply(&action)
            .map_or(-1e3, |outcome| outcome.reward / self.scale)
    }
    fn is_terminal(&self) -> bool {
        self.model.is_complete()
    }
}
