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
//! - The way from each entity's drop point to every entity: where a robot stands after
//!   a collect, and so where its next collect most often starts (for a model of at most
//!   64 entities).

use geometry::distance;

use crate::model::{DropTrip, ModelParams, Precomputed, TeamModel};

/// The fixed geometry of one model's entities.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanGeometry {
    nearest: Vec<Vec<usize>>,
    /// `nearest` as bit masks (bit e: entity e is a target), for a model of at most 64
    /// entities: every model a learner steps through, at the paper's sizes and in each
    /// region at scale.
    nearest_masks: Option<Vec<u64>>,
    drops: Vec<DropTrip>,
    /// `ways_from_drops[j * entities + e]`: from entity j's drop point to entity e, for a
    /// model of at most 64 entities.
    ways_from_drops: Option<Vec<f64>>,
}

impl PlanGeometry {
    pub fn of(model: &TeamModel) -> Self {
        let entities = &model.entities;
        let nearest: Vec<Vec<usize>> = entities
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
        let drops: Vec<DropTrip> = entities
            .iter()
            .map(|e| model.params.drop_trip(e.position))
            .collect();
        let small = entities.len() <= 64;
        let nearest_masks = small.then(|| masks_of(&nearest));
        let ways_from_drops = small.then(|| {
            let from = |drop: &DropTrip| {
                let at = drop.at;
                entities.iter().map(move |e| distance(at, e.position))
            };
            drops.iter().flat_map(from).collect()
        });
        Self {
            nearest,
            nearest_masks,
            drops,
            ways_from_drops,
        }
    }

    /// The way from entity `dropped`'s drop point to entity `to`, if the model has at
    /// most 64 entities: what `distance(drop point, entity)` gives.
    #[inline]
    pub fn way_from_drop(&self, dropped: usize, to: usize) -> Option<f64> {
        let ways = self.ways_from_drops.as_ref()?;
        ways.get(dropped * self.drops.len() + to).copied()
    }

    /// The entities `from` may be swept onto, as a bit mask (bit e: entity e), if the
    /// model has at most 64 entities.
    #[inline]
    pub fn sweep_target_mask(&self, from: usize) -> Option<u64> {
        Some(self.nearest_masks.as_ref()?[from])
    }

    /// The entities `from` may be swept onto, nearest first.
    pub fn sweep_targets(&self, from: usize) -> &[usize] {
        &self.nearest[from]
    }

    /// Every entity's drop trip, in entity order.
    pub fn drop_trips(&self) -> &[DropTrip] {
        &self.drops
    }

    /// The entities it describes.
    pub fn entities(&self) -> usize {
        self.drops.len()
    }
}

/// The drop trips, for [`TeamModel::apply_with`]; a robot's way is not known here.
impl Precomputed for PlanGeometry {
    #[inline]
    fn drop_trip(&self, _: &ModelParams, entity: usize, _: geometry::Point) -> DropTrip {
        self.drops[entity]
    }
}

/// Each list of entities (all below 64) as a bit mask.
fn masks_of(lists: &[Vec<usize>]) -> Vec<u64> {
    let mask = |list: &Vec<usize>| list.iter().fold(0, |mask, &e| mask | 1 << e);
    lists.iter().map(mask).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::{model, piles};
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
        assert_eq!(geometry.sweep_target_mask(1), Some(0b1101));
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
        let m = model(
            &[(Capability::P2, Role::P2)],
            &[([9.0, 5.0], 1), ([5.0, 8.0], 1)],
        );
        let geometry = PlanGeometry::of(&m);
        let from_drop = distance(geometry.drop_trips()[0].at, [5.0, 8.0]);
        assert_eq!(geometry.way_from_drop(0, 1), Some(from_drop));
        let inside = params.drop_trip([5.2, 5.0]);
        assert_eq!((inside.at, inside.back), ([5.2, 5.0], 0.0), "already there");
    }

    proptest::proptest! {
        #[test]
        fn a_model_stepped_with_its_drop_trips_is_the_model_stepped_without(
            entities in piles(12.0, 1..4, 1..20),
            picks in proptest::collection::vec((0u8..4, 0usize..64, 0usize..64), 1..40),
        ) {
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
                    0 => PlanAction::collect(a % n, Role::P2),
                    1 => PlanAction::collect(a % n, Role::P1),
                    2 => PlanAction::sweep(a % n, b % n),
                    _ => PlanAction::Switch { to: [Role::P1, Role::S][a % 2] },
                };
                let a = with.apply_with(&geometry, &action);
                let b = without.apply(&action);
                proptest::prop_assert_eq!(a, b);
                proptest::prop_assert_eq!(&with, &without);
            }
        }
    }
}
