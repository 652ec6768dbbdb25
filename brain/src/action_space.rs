//! The pseudo-actions possible in a state of the team model (section IV's EX), in one
//! fixed order: a collect of every live entity by a P2 robot, then by a P1 robot
//! (entities in increasing order, each role only if some robot holds it); a sweep of
//! every live entity onto each of its first [`SWEEP_TARGETS`] live sweep targets, if a
//! robot sweeps; then S → P1 for a flexible sweeper, and P1 → S for a flexible picker
//! while two entities are left.
//!
//! The learner lists a state's actions at every step (docs/PERFORMANCE.md, "The brain at
//! scale", has what that costs), so they are listed without a branch per entity.

use protocol::{Capability, Role};

use crate::model::{ModelEntity, PlanAction, TeamModel};
use crate::plan_geometry::PlanGeometry;

/// How many nearest entities a sweep may target; more would only slow learning down.
pub const SWEEP_TARGETS: usize = 3;

/// Every action possible in `model`'s current state, in order, into `actions` (cleared
/// first), with the model's geometry computed beforehand.
pub fn write(model: &TeamModel, geometry: &PlanGeometry, actions: &mut Vec<PlanAction>) {
    debug_assert_eq!(geometry.entities(), model.entities.len(), "another model's");
    let mut has = [false; 3];
    let mut flexible = [false; 3];
    for robot in &model.robots {
        has[robot.role.index()] = true;
        flexible[robot.role.index()] |= robot.capability == Capability::SweepOrPick1;
    }
    let live = LiveEntities::of(&model.entities);
    actions.clear();
    // Sized once: the pushes below then never reallocate.
    actions.reserve(live.count * (2 + SWEEP_TARGETS) + 2);
    for role in [Role::P2, Role::P1] {
        if has[role.index()] {
            for entity in live.iter() {
                actions.push(PlanAction::Collect { entity, role });
            }
        }
    }
    if has[Role::S.index()] {
        for from in live.iter() {
            let mut to = [0; SWEEP_TARGETS];
            let found = live.first_live(geometry.sweep_targets(from), &mut to);
            actions.extend(to[..found].iter().map(|&to| PlanAction::Sweep { from, to }));
        }
    }
    if flexible[Role::S.index()] {
        actions.push(PlanAction::Switch { to: Role::P1 });
    }
    if flexible[Role::P1.index()] && live.count >= 2 {
        actions.push(PlanAction::Switch { to: Role::S });
    }
}

/// The entities that still hold objects, as bit masks of 64 entities each. Built and
/// read without a branch per entity: which entities are left is what a learner's step
/// cannot predict, and the learner asks it of every entity at every step.
struct LiveEntities {
    /// Entities 0..64 (every model a learner steps through), then 64 at a time.
    masks: (u64, Vec<u64>),
    count: usize,
}

impl LiveEntities {
    fn of(entities: &[ModelEntity]) -> Self {
        let mask = |chunk: &[ModelEntity]| {
            let bit = |(i, e): (usize, &ModelEntity)| u64::from(e.count > 0) << i;
            let bits = chunk.iter().enumerate().map(bit);
            bits.fold(0, |mask, bit| mask | bit)
        };
        let mut chunks = entities.chunks(64);
        let low = chunks.next().map_or(0, mask);
        let high: Vec<u64> = match entities.len() {
            0..=64 => Vec::new(),
            _ => chunks.map(mask).collect(),
        };
        let count = low.count_ones() + high.iter().map(|m| m.count_ones()).sum::<u32>();
        Self {
            masks: (low, high),
            count: count as usize,
        }
    }

    fn mask(&self, chunk: usize) -> u64 {
        match chunk {
            0 => self.masks.0,
            _ => self.masks.1[chunk - 1],
        }
    }

    fn is_live(&self, entity: usize) -> bool {
        self.mask(entity / 64) >> (entity % 64) & 1 == 1
    }

    /// The live entities in increasing order.
    fn iter(&self) -> LiveIter<'_> {
        LiveIter {
            live: self,
            chunk: 0,
            rest: self.masks.0,
        }
    }

    /// The first live entities of `candidates`, in their order, into `out`; returns how
    /// many. Each candidate is written and kept only if live, rather than tested first.
    fn first_live(&self, candidates: &[usize], out: &mut [usize]) -> usize {
        let mut found = 0;
        for &candidate in candidates {
            out[found] = candidate;
            found += usize::from(self.is_live(candidate));
            if found == out.len() {
                break;
            }
        }
        found
    }
}

struct LiveIter<'l> {
    live: &'l LiveEntities,
    chunk: usize,
    rest: u64,
}

impl Iterator for LiveIter<'_> {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        while self.rest == 0 {
            self.chunk += 1;
            if self.chunk > self.live.masks.1.len() {
                return None;
            }
            self.rest = self.live.mask(self.chunk);
        }
        let bit = self.rest.trailing_zeros() as usize;
        self.rest &= self.rest - 1;
        Some(self.chunk * 64 + bit)
    }
}
