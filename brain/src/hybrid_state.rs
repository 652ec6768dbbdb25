//! The hybrid state s̃ = [o, e] (section III, eq. 5).
//!
//! `o` is the object count of each perceived entity, `e` the number of robots in each role
//! (P2, P1, S). Homogeneous robots are not told apart, and locations are tracked by the
//! planning model but are not part of the state, as in the paper: this keeps the state
//! space small and lets one Q-table serve both task planning and role emergence.

use protocol::Role;
use smallvec::SmallVec;

/// The roles a state counts robots in, in key order.
pub const ROLES: [Role; 3] = Role::ALL;

/// s̃ = [o, e].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct HybridState {
    /// Objects per entity, in entity order.
    pub objects: Vec<u32>,
    /// Robots per role, in [`ROLES`] order.
    pub roles: [u32; 3],
}

/// A compact, hashable key of a hybrid state: one byte per entity count (saturating at
/// 255, far above any entity a pick radius holds), then the three role counts. Held
/// inline up to [`INLINE_ENTITIES`], so that a new state allocates nothing.
#[derive(Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StateKey(SmallVec<[u8; KEY_INLINE]>);

/// The bytes a key holds inline (a size `smallvec` offers).
const KEY_INLINE: usize = 36;

/// The most entities a key holds inline: more than any region of a plan at scale has
/// (`regions::region_entities` of the largest team; its tests check).
pub const INLINE_ENTITIES: usize = KEY_INLINE - ROLES.len();

/// By slice: SmallVec's own clone copies item by item, and the learner clones a key for
/// every state it adds to its table.
impl Clone for StateKey {
    fn clone(&self) -> Self {
        Self(SmallVec::from_slice(&self.0))
    }
}

impl StateKey {
    /// Rewrites the key for entity counts `objects` and role counts `roles`, reusing its
    /// allocation.
    pub fn write(&mut self, objects: impl ExactSizeIterator<Item = u32>, roles: [u32; 3]) {
        let entities = objects.len();
        // Sized first (within a learning run it never changes), then filled: pushing
        // byte by byte costs more than the bytes.
        if self.0.len() != entities + roles.len() {
            self.0.resize(entities + roles.len(), 0);
        }
        let (counts, tail) = self.0.split_at_mut(entities);
        for (slot, count) in counts.iter_mut().zip(objects) {
            *slot = byte(count);
        }
        for (slot, count) in tail.iter_mut().zip(roles) {
            *slot = byte(count);
        }
    }

    /// Entity `entity`'s byte, for its count now `count` (the learner's model keeps its
    /// key up to date a step at a time, rather than rewriting every entity's).
    pub fn set_count(&mut self, entity: usize, count: u32) {
        self.0[entity] = byte(count);
    }

    /// The role counts' bytes, for counts now `roles`.
    pub fn set_roles(&mut self, roles: [u32; 3]) {
        let entities = self.0.len() - roles.len();
        for (slot, count) in self.0[entities..].iter_mut().zip(roles) {
            *slot = byte(count);
        }
    }

    /// Becomes a copy of `other`, reusing its allocation.
    pub fn copy_from(&mut self, other: &StateKey) {
        if self.0.len() == other.0.len() {
            self.0.copy_from_slice(&other.0); // within a learning run, always
        } else {
            self.0.clear();
            self.0.extend_from_slice(&other.0);
        }
    }
}

/// A count as a key's byte: saturating at 255.
fn byte(count: u32) -> u8 {
    count.min(255) as u8
}

impl HybridState {
    pub fn key(&self) -> StateKey {
        let mut key = StateKey::default();
        key.write(self.objects.iter().copied(), self.roles);
        key
    }

    /// The completion state O_n: no object left.
    pub fn is_complete(&self) -> bool {
        self.objects.iter().all(|&o| o == 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_of_inline_entities_is_held_inline() {
        let mut key = StateKey::default();
        key.write(std::iter::repeat_n(1, INLINE_ENTITIES), [1, 1, 1]);
        assert!(!key.0.spilled());
        key.write(std::iter::repeat_n(1, INLINE_ENTITIES + 1), [1, 1, 1]);
        assert!(key.0.spilled(), "the bound is tight");
    }

    #[test]
    fn keys_distinguish_states_and_only_states() {
        let a = HybridState {
            objects: vec![2, 1, 0],
            roles: [2, 0, 1],
        };
        let b = HybridState {
            objects: vec![2, 1, 0],
            roles: [2, 1, 0],
        };
        assert_ne!(a.key(), b.key(), "a role switch is a new state");
        assert_eq!(a.key(), a.clone().key());
        assert!(!a.is_complete());
        assert!(HybridState {
            objects: vec![0, 0],
            roles: [1, 0, 0]
        }
        .is_complete());
    }
}
