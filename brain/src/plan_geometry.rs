//! What follows from the entities' positions in the planning model (section IV's EX),
//! computed once per plan. Entities do not move in the model (a sweep empties one and
//! grows another in place), so neither does any of this, and a learning run that takes
//! thousands of steps on copies of one model need not compute it again at every step.
//!
//! - Each entity's candidate sweep targets: every other entity within the longest push,
//!   nearest first (ties by index). A sweep may target the first few of them that still
//!   hold objects.
//! - Each entity's drop trip ([`crate::model::ModelParams::drop_trip`]): where a robot
//!   that collected it drops the load and how far that is from the entity.

use geometry::distance;

use crate::model::{DropTrip, TeamModel};

/// The fixed geometry of one model's entities.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanGeometry {
    nearest: Vec<Vec<usize>>,
    drops: Vec<DropTrip>,
}

impl PlanGeometry {
    pub fn of(model: &TeamModel) -> Self {
        let entities = &model.entities;
        let nearest = entities
            .iter()
            .enumerate()
            .map(|(from, here)| {
                let mut others: Vec<(f64, usize)> = (0..entities.len())
                    .filter(|&e| e != from)
                    .map(|e| (distance(here.position, entities[e].position), e))
                    .filter(|&(d, _)| d <= model.params.max_push)
                    .collect();
                others.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                others.into_iter().map(|(_, e)| e).collect()
            })
            .collect();
        let drops = entities
            .iter()
            .map(|e| model.params.drop_trip(e.position))
            .collect();
        Self { nearest, drops }
    }

    /// The entities `from` may be swept onto, nearest first.
    pub fn sweep_targets(&self, from: usize) -> &[usize] {
        &self.nearest[from]
    }

    /// Every entity's drop trip, in entity order (for [`TeamModel::apply_with_drops`]).
    pub fn drop_trips(&self) -> &[DropTrip] {
        &self.drops
    }

    /// The entities it describes.
    pub fn entities(&self) -> usize {
        self.drops.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::model;
    use crate::model::{ModelParams, PlanAction};
    use protocol::{Capability, Role};

    #[test]
    fn sweep_targets_are_the_others_within_a_push_nearest_first() {
        let mut m = model(
            &[(Capability::S, Role::S)],
            &[
                ([2.0, 5.0], 1),
                ([5.0, 5.0], 1),
                ([3.0, 5.0], 1),
                ([9.0, 5.0], 1),
            ],
        );
        m.params.max_push = 4.0;
        let geometry = PlanGeometry::of(&m);
        assert_eq!(geometry.sweep_targets(0), &[2, 1]);
        assert_eq!(geometry.sweep_targets(1), &[2, 0, 3]);
        assert_eq!(geometry.sweep_targets(3), &[1]);
    }

    #[test]
    fn a_drop_trip_ends_half_the_zones_radius_in() {
        let params = ModelParams::default_field(); // a 1 m zone at (5, 5)
        let trip = params.drop_trip([9.0, 5.0]);
        assert!(
            (trip.at[0] - 5.5).abs() < 1e-12 && trip.at[1] == 5.0,
            "{trip:?}"
        );
        assert!((trip.back - 3.5).abs() < 1e-12);
        let inside = params.drop_trip([5.2, 5.0]);
        assert_eq!((inside.at, inside.back), ([5.2, 5.0], 0.0), "already there");
    }

    proptest::proptest! {
        #[test]
        fn a_model_stepped_with_its_drop_trips_is_the_model_stepped_without(
            entities in proptest::collection::vec(((0.0f64..12.0, 0.0f64..12.0), 1u32..4), 1..20),
            picks in proptest::collection::vec((0u8..4, 0usize..64, 0usize..64), 1..40),
        ) {
            let entities: Vec<([f64; 2], u32)> =
                entities.into_iter().map(|((x, y), count)| ([x, y], count)).collect();
            let robots = [
                (Capability::P2, Role::P2),
                (Capability::SweepOrPick1, Role::S),
                (Capability::P1, Role::P1),
            ];
            let mut with = model(&robots, &entities);
            let mut without = with.clone();
            let geometry = PlanGeometry::of(&with);
            let n = entities.len();
            // Any action, possible or not: both ways must refuse the same ones.
            for (kind, a, b) in picks {
                let action = match kind {
                    0 => PlanAction::Collect { entity: a % n, role: Role::P2 },
                    1 => PlanAction::Collect { entity: a % n, role: Role::P1 },
                    2 => PlanAction::Sweep { from: a % n, to: b % n },
                    _ => PlanAction::Switch { to: [Role::P1, Role::S][a % 2] },
                };
                let a = with.apply_with_drops(geometry.drop_trips(), &action);
                let b = without.apply(&action);
                proptest::prop_assert_eq!(a, b);
                proptest::prop_assert_eq!(&with, &without);
            }
        }
    }
}
