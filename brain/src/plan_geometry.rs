//! What follows from the entities' positions in the planning model (section IV's EX),
//! computed once per plan. Entities do not move in the model (a sweep empties one and
//! grows another in place), so neither does any of this, and a learning run that takes
//! thousands of steps on copies of one model need not compute it again at every step.
//!
//! - Each entity's candidate sweep targets: every other entity within the longest push,
//!   nearest first (ties by index). A sweep may target the first few of them that still
//!   hold objects.
//! - Each entity's drop trip: where a robot that collected it drops the load (on the
//!   deposit zone's edge towards the entity) and how far that is from the entity.

use geometry::{distance, Point};

use crate::model::{ModelParams, TeamModel};

/// Where a collect of one entity drops its load, and the way there from the entity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropTrip {
    pub at: Point,
    pub back: f64,
}

impl DropTrip {
    /// The trip from an entity at `from`: to the deposit zone's edge, half its radius in.
    pub fn from(from: Point, params: &ModelParams) -> Self {
        let d = distance(from, params.deposit);
        let at = if d <= params.deposit_radius * 0.5 {
            from
        } else {
            let k = (d - params.deposit_radius * 0.5) / d;
            [
                from[0] + (params.deposit[0] - from[0]) * k,
                from[1] + (params.deposit[1] - from[1]) * k,
            ]
        };
        Self {
            at,
            back: distance(from, at),
        }
    }
}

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
            .map(|e| DropTrip::from(e.position, &model.params))
            .collect();
        Self { nearest, drops }
    }

    /// The entities `from` may be swept onto, nearest first.
    pub fn sweep_targets(&self, from: usize) -> &[usize] {
        &self.nearest[from]
    }

    pub fn drop_trip(&self, entity: usize) -> DropTrip {
        self.drops[entity]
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
        let trip = DropTrip::from([9.0, 5.0], &params);
        assert!(
            (trip.at[0] - 5.5).abs() < 1e-12 && trip.at[1] == 5.0,
            "{trip:?}"
        );
        assert!((trip.back - 3.5).abs() < 1e-12);
        let inside = DropTrip::from([5.2, 5.0], &params);
        assert_eq!((inside.at, inside.back), ([5.2, 5.0], 0.0), "already there");
    }
}
