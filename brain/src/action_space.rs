//! The pseudo-actions possible in a state of the team model (section IV's EX), in one
//! fixed order: a collect of every live entity by a P2 robot, then by a P1 robot
//! (entities in increasing order, each role only if some robot holds it); a sweep of
//! every live entity onto each of its first [`SWEEP_TARGETS`] live sweep targets, if a
//! robot sweeps; then S → P1 for a flexible sweeper, and P1 → S for a flexible picker
//! while two entities are left.
//!
//! The learner asks how many actions a state offers once a run for each state, and the
//! one it drew at every step ([`Listing::count`], [`Listing::nth`]); the whole list only
//! of a state an earlier run updated (docs/PERFORMANCE.md, "The brain at scale", has what
//! that costs). So they are listed off bit masks, without a branch per entity, from a
//! [`Listing`] its model keeps up to date.

use protocol::{Capability, Role};

use crate::model::{ModelEntity, PlanAction, TeamModel};
use crate::plan_geometry::PlanGeometry;

/// How many nearest entities a sweep may target; more would only slow learning down.
pub const SWEEP_TARGETS: usize = 3;

/// Every action possible in `model`'s current state, in order, into `actions` (cleared
/// first), with the model's geometry computed beforehand.
pub fn write(model: &TeamModel, geometry: &PlanGeometry, actions: &mut Vec<PlanAction>) {
    Listing::of(model).write(geometry, actions);
}

/// What a state's list of actions depends on: which entities still hold objects, and
/// which roles the robots hold. A learner's model keeps it up to date step by step
/// ([`Listing::follow`]) rather than reading every entity and robot again.
#[derive(Debug, Clone, PartialEq)]
pub struct Listing {
    roles: RolesHeld,
    live: LiveEntities,
}

impl Listing {
    pub fn of(model: &TeamModel) -> Self {
        Self {
            roles: RolesHeld::of(model),
            live: LiveEntities::of(&model.entities),
        }
    }

    /// Follows `action`, just taken in `model`: a collect or a sweep may empty an entity,
    /// a switch changes the roles.
    pub fn follow(&mut self, model: &TeamModel, action: PlanAction) {
        match action {
            PlanAction::Collect { entity, .. } => {
                self.live.follow(&model.entities, entity as usize)
            }
            PlanAction::Sweep { from, .. } => self.live.follow(&model.entities, from as usize),
            PlanAction::Switch { .. } => self.roles = RolesHeld::of(model),
        }
    }

    /// No entity holds an object any more: the model is complete.
    pub fn nothing_left(&self) -> bool {
        self.live.count == 0
    }

    /// Every action possible, in order, into `actions` (cleared first).
    pub fn write(&self, geometry: &PlanGeometry, actions: &mut Vec<PlanAction>) {
        debug_assert_eq!(geometry.entities(), self.live.entities, "another model's");
        let (roles, live) = (&self.roles, &self.live);
        actions.clear();
        // Sized once: the pushes below then never reallocate.
        actions.reserve(live.count * (2 + SWEEP_TARGETS) + 2);
        for role in roles.picking() {
            for entity in live.iter() {
                actions.push(PlanAction::collect(entity, role));
            }
        }
        if roles.sweeping() {
            for from in live.iter() {
                let mut to = [0; SWEEP_TARGETS];
                let found = live.first_live(geometry.sweep_targets(from), &mut to);
                actions.extend(to[..found].iter().map(|&to| PlanAction::sweep(from, to)));
            }
        }
        actions.extend(roles.switches(live.count));
    }

    /// How many actions [`Listing::write`] lists, without listing them: with
    /// [`Listing::nth`], all a learner needs of a state's list.
    pub fn count(&self, geometry: &PlanGeometry) -> usize {
        let (roles, live) = (&self.roles, &self.live);
        let collects = roles.picking().count() * live.count;
        let sweeps = match roles.sweeping() {
            true => live.iter().map(|from| live.targets(geometry, from)).sum(),
            false => 0,
        };
        collects + sweeps + roles.switches(live.count).count()
    }

    /// The action at position `n` of [`Listing::write`]'s list, without listing the
    /// ones before it; None if the list is shorter.
    pub fn nth(&self, geometry: &PlanGeometry, mut n: usize) -> Option<PlanAction> {
        let (roles, live) = (&self.roles, &self.live);
        for role in roles.picking() {
            if n < live.count {
                let entity = live.iter().nth(n)?;
                return Some(PlanAction::collect(entity, role));
            }
            n -= live.count;
        }
        if roles.sweeping() {
            for from in live.iter() {
                let found = live.targets(geometry, from);
                if n < found {
                    let mut to = [0; SWEEP_TARGETS];
                    live.first_live(geometry.sweep_targets(from), &mut to);
                    return Some(PlanAction::sweep(from, to[n]));
                }
                n -= found;
            }
        }
        roles.switches(live.count).nth(n)
    }
}

/// Which roles some robot holds, and which a flexible (S/P1) robot holds. Both follow
/// from the state key's role counts within a learning run (`q_learning::Environment`):
/// only a flexible robot switches, so every other robot's role is the run's start's, and
/// the flexible robots in a role are its count less the others'.
#[derive(Debug, Clone, PartialEq)]
struct RolesHeld {
    has: [bool; 3],
    flexible: [bool; 3],
}

impl RolesHeld {
    fn of(model: &TeamModel) -> Self {
        let mut roles = RolesHeld {
            has: [false; 3],
            flexible: [false; 3],
        };
        for robot in &model.robots {
            roles.has[robot.role.index()] = true;
            roles.flexible[robot.role.index()] |= robot.capability == Capability::SweepOrPick1;
        }
        roles
    }

    /// The picking roles some robot holds, P2 first.
    fn picking(&self) -> impl Iterator<Item = Role> + '_ {
        [Role::P2, Role::P1]
            .into_iter()
            .filter(|role| self.has[role.index()])
    }

    fn sweeping(&self) -> bool {
        self.has[Role::S.index()]
    }

    /// S → P1 for a flexible sweeper, then P1 → S for a flexible picker while two
    /// entities are left.
    fn switches(&self, live: usize) -> impl Iterator<Item = PlanAction> {
        let to_p1 = self.flexible[Role::S.index()];
        let to_s = self.flexible[Role::P1.index()] && live >= 2;
        let switch = |wanted: bool, to: Role| wanted.then_some(PlanAction::Switch { to });
        switch(to_p1, Role::P1)
            .into_iter()
            .chain(switch(to_s, Role::S))
    }
}

/// The entities that still hold objects, as bit masks of 64 entities each. Built and
/// read without a branch per entity: which entities are left is what a learner's step
/// cannot predict, and the learner asks it of every entity at every step.
#[derive(Debug, Clone, PartialEq)]
struct LiveEntities {
    /// Entities 0..64 (every model a learner steps through), then 64 at a time.
    masks: (u64, Vec<u64>),
    /// How many are live.
    count: usize,
    /// How many entities there are, live or not.
    entities: usize,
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
            entities: entities.len(),
        }
    }

    /// Follows a step that may have emptied `entity`.
    fn follow(&mut self, entities: &[ModelEntity], entity: usize) {
        if entities[entity].count == 0 && self.is_live(entity) {
            let bit = 1 << (entity % 64);
            match entity / 64 {
                0 => self.masks.0 &= !bit,
                chunk => self.masks.1[chunk - 1] &= !bit,
            }
            self.count -= 1;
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

    /// How many of `from`'s sweep targets a sweep may take: its first
    /// [`SWEEP_TARGETS`] live ones, so as many as are live, up to that. Counted off the
    /// masks where the geometry has them (a learner asks this of every live entity in
    /// every state it never updated).
    #[inline]
    fn targets(&self, geometry: &PlanGeometry, from: usize) -> usize {
        if let Some(targets) = geometry.sweep_target_mask(from) {
            return up_to_three(self.masks.0 & targets);
        }
        let mut found = 0;
        for &candidate in geometry.sweep_targets(from) {
            found += usize::from(self.is_live(candidate));
            if found == SWEEP_TARGETS {
                break;
            }
        }
        found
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

/// The bits set in `mask`, up to [`SWEEP_TARGETS`] (three): without a population count,
/// which the baseline x86-64 the brain is built for lacks (it is a loop there).
fn up_to_three(mut mask: u64) -> usize {
    const _: () = assert!(SWEEP_TARGETS == 3);
    let mut found = 0;
    for _ in 0..SWEEP_TARGETS {
        found += usize::from(mask != 0);
        mask &= mask.wrapping_sub(1);
    }
    found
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::tests::{model, piles};
    use geometry::Point;
    use proptest::prelude::*;

    fn actions_of(m: &TeamModel) -> Vec<PlanAction> {
        let mut actions = Vec::new();
        write(m, &PlanGeometry::of(m), &mut actions);
        actions
    }

    #[test]
    fn actions_follow_roles_and_capabilities() {
        let m = model(
            &[
                (Capability::P2, Role::P2),
                (Capability::SweepOrPick1, Role::S),
            ],
            &[([8.0, 5.0], 1), ([2.0, 5.0], 2)],
        );
        let actions = actions_of(&m);
        assert!(actions.contains(&PlanAction::Collect {
            entity: 1,
            role: Role::P2
        }));
        assert!(!actions
            .iter()
            .any(|a| matches!(a, PlanAction::Collect { role: Role::P1, .. })));
        assert!(actions.contains(&PlanAction::Sweep { from: 0, to: 1 }));
        assert!(actions.contains(&PlanAction::Switch { to: Role::P1 }));
        let mut switched = m.clone();
        switched
            .apply(&PlanAction::Switch { to: Role::P1 })
            .unwrap();
        assert_eq!(switched.state().roles, [1, 1, 0]);
        assert!(actions_of(&switched).contains(&PlanAction::Collect {
            entity: 0,
            role: Role::P1
        }));
    }

    #[test]
    fn actions_list_the_live_entities_in_order_beyond_64_entities() {
        // 150 entities 1 m apart in a row, every third one empty: three masks of them.
        let entities: Vec<(Point, u32)> = (0..150)
            .map(|e| ([e as f64, 5.0], u32::from(e % 3 != 0)))
            .collect();
        let m = model(
            &[(Capability::P2, Role::P2), (Capability::S, Role::S)],
            &entities,
        );
        let live: Vec<usize> = (0..150).filter(|e| e % 3 != 0).collect();
        let actions = actions_of(&m);
        let collects: Vec<usize> = actions
            .iter()
            .filter_map(|a| match *a {
                PlanAction::Collect { entity, .. } => Some(entity as usize),
                _ => None,
            })
            .collect();
        assert_eq!(collects, live);
        // Each live entity is swept onto its nearest live neighbours, at most three.
        let onto = |from: usize| -> Vec<usize> {
            let sweeps = actions.iter().filter_map(|a| match *a {
                PlanAction::Sweep { from: f, to } if f as usize == from => Some(to as usize),
                _ => None,
            });
            sweeps.collect()
        };
        assert_eq!(onto(1), vec![2, 4, 5]);
        assert_eq!(onto(100), vec![101, 98, 97], "ties by index");
        assert_eq!(onto(149), vec![148, 146, 145]);
        assert!(onto(0).is_empty(), "an empty entity is not swept");
    }

    /// The listing as it was written before the bit masks: every entity tested in turn.
    fn listed_entity_by_entity(m: &TeamModel, geometry: &PlanGeometry) -> Vec<PlanAction> {
        let mut actions = Vec::new();
        let has = |role: Role| m.robots.iter().any(|r| r.role == role);
        let flexible = |role: Role| {
            let flexible = |r: &&crate::model::ModelRobot| r.capability == Capability::SweepOrPick1;
            m.robots.iter().filter(flexible).any(|r| r.role == role)
        };
        let is_live = |e: usize| m.entities[e].count > 0;
        let live: Vec<usize> = (0..m.entities.len()).filter(|&e| is_live(e)).collect();
        for role in [Role::P2, Role::P1] {
            if has(role) {
                actions.extend(live.iter().map(|&entity| PlanAction::collect(entity, role)));
            }
        }
        if has(Role::S) {
            for &from in &live {
                let to = geometry
                    .sweep_targets(from)
                    .iter()
                    .copied()
                    .filter(|&e| is_live(e));
                actions.extend(to.take(SWEEP_TARGETS).map(|to| PlanAction::sweep(from, to)));
            }
        }
        if flexible(Role::S) {
            actions.push(PlanAction::Switch { to: Role::P1 });
        }
        if flexible(Role::P1) && live.len() >= 2 {
            actions.push(PlanAction::Switch { to: Role::S });
        }
        actions
    }

    /// Any robot, in any role it can hold.
    pub(crate) fn capability_and_role() -> impl Strategy<Value = (Capability, Role)> {
        prop_oneof![
            Just((Capability::P2, Role::P2)),
            Just((Capability::P1, Role::P1)),
            Just((Capability::S, Role::S)),
            Just((Capability::SweepOrPick1, Role::S)),
            Just((Capability::SweepOrPick1, Role::P1)),
        ]
    }

    proptest! {
        #[test]
        fn the_listing_is_the_entity_by_entity_one(
            robots in proptest::collection::vec(capability_and_role(), 1..6),
            entities in piles(20.0, 0..3, 0..150),
            max_push in 0.5f64..30.0,
        ) {
            let mut m = model(&robots, &entities);
            m.params.max_push = max_push;
            let geometry = PlanGeometry::of(&m);
            let mut actions = Vec::new();
            write(&m, &geometry, &mut actions);
            prop_assert_eq!(&actions, &listed_entity_by_entity(&m, &geometry));
            let listing = Listing::of(&m);
            prop_assert_eq!(listing.count(&geometry), actions.len());
            for (n, &action) in actions.iter().enumerate() {
                prop_assert_eq!(listing.nth(&geometry, n), Some(action));
            }
            prop_assert_eq!(listing.nth(&geometry, actions.len()), None);
        }
    }
}
