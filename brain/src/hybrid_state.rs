//! The hybrid state s̃ = [o, e] (section III, eq. 5).
//!
//! `o` is the object count of each perceived entity, `e` the number of robots in each role
//! (P2, P1, S). Homogeneous robots are not told apart, and locations are tracked by the
//! planning model but are not part of the state, as in the paper: this keeps the state
//! space small and lets one Q-table serve both task planning and role emergence.

use protocol::Role;
use std::fmt;
use std::hash::{Hash, Hasher};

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
/// 255, far above any entity a pick radius holds), then the three role counts.
///
/// Held inline, in whole words whose unused bytes are zero, up to [`INLINE_ENTITIES`]
/// (more than any region of a plan at scale has), so that a new state allocates nothing
/// and a key is copied, compared and hashed a word at a time: the learner copies one into
/// its table for every state it adds and hashes and compares one at every step. A byte is
/// written by rewriting its word, so that the key's next copy reads what the last write
/// stored: a copy that reads a word written a byte at a time waits for those narrow stores
/// to reach the cache (docs/PERFORMANCE.md, "The learner's fifth pass"). A larger model's
/// key is on the heap.
#[derive(Clone)]
pub struct StateKey(Bytes);

/// A key's bytes. A key that fits inline is always inline (and its unused bytes are zero),
/// so that keys of the same bytes have the same words.
#[derive(Clone)]
enum Bytes {
    /// Byte `i` is byte `i % 8` of word `i / 8`, least significant first.
    Inline {
        len: u32,
        words: [u64; KEY_WORDS],
    },
    Spilled(Box<[u8]>),
}

/// The words of a key held inline.
const KEY_WORDS: usize = 5;

/// The bytes a key holds inline.
const KEY_INLINE: usize = KEY_WORDS * 8;

/// The most entities a key holds inline: more than any region of a plan at scale has
/// (`regions::region_entities` of the largest team; its tests check).
pub const INLINE_ENTITIES: usize = KEY_INLINE - ROLES.len();

impl Default for StateKey {
    fn default() -> Self {
        Self(Bytes::Inline {
            len: 0,
            words: [0; KEY_WORDS],
        })
    }
}

/// A word at a time inline, without a branch on the words (the derived equality calls
/// `bcmp` on them).
impl PartialEq for StateKey {
    #[inline]
    fn eq(&self, other: &Self) -> bool {
        match (&self.0, &other.0) {
            (Bytes::Inline { len, words }, Bytes::Inline { len: l, words: w }) => {
                let differ = words.iter().zip(w).fold(0, |d, (a, b)| d | (a ^ b));
                len == l && differ == 0
            }
            (Bytes::Spilled(bytes), Bytes::Spilled(b)) => bytes == b,
            _ => false,
        }
    }
}

impl Eq for StateKey {}

/// A word at a time inline, as a byte string on the heap. Equal keys hash alike: the
/// same variant (a key that fits is inline), and inline the same length and words.
impl Hash for StateKey {
    #[inline]
    fn hash<H: Hasher>(&self, state: &mut H) {
        match &self.0 {
            Bytes::Inline { len, words } => {
                state.write_u32(*len);
                words.iter().for_each(|&word| state.write_u64(word));
            }
            Bytes::Spilled(bytes) => bytes.hash(state),
        }
    }
}

/// As the byte string it is.
impl fmt::Debug for StateKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("StateKey").field(&self.bytes()).finish()
    }
}

impl StateKey {
    /// A key of `len` zero bytes.
    fn zeroed(len: usize) -> Self {
        match u32::try_from(len) {
            Ok(inline) if len <= KEY_INLINE => Self(Bytes::Inline {
                len: inline,
                words: [0; KEY_WORDS],
            }),
            _ => Self(Bytes::Spilled(vec![0; len].into_boxed_slice())),
        }
    }

    /// How many bytes the key has.
    #[inline]
    pub fn len(&self) -> usize {
        match &self.0 {
            Bytes::Inline { len, .. } => *len as usize,
            Bytes::Spilled(bytes) => bytes.len(),
        }
    }

    /// Whether the key has no byte (a model of no entity and no role).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The key's bytes, in order.
    pub fn bytes(&self) -> Vec<u8> {
        match &self.0 {
            Bytes::Inline { len, words } => {
                let bytes = words.iter().flat_map(|word| word.to_le_bytes());
                bytes.take(*len as usize).collect()
            }
            Bytes::Spilled(bytes) => bytes.to_vec(),
        }
    }

    /// Byte `at` (below the length) becomes `value`.
    #[inline]
    fn set(&mut self, at: usize, value: u8) {
        match &mut self.0 {
            Bytes::Inline { len, words } => {
                // As a slice's index would: a byte past the length would break equality.
                assert!(at < *len as usize, "byte {at} of a key of {len}");
                let (word, shift) = (&mut words[at / 8], at % 8 * 8);
                *word = *word & !(0xff << shift) | u64::from(value) << shift;
            }
            Bytes::Spilled(bytes) => bytes[at] = value,
        }
    }

    /// Whether the key is on the heap.
    #[cfg(test)]
    fn spilled(&self) -> bool {
        matches!(self.0, Bytes::Spilled(_))
    }

    /// Rewrites the key for entity counts `objects` and role counts `roles`.
    pub fn write(&mut self, objects: impl ExactSizeIterator<Item = u32>, roles: [u32; 3]) {
        let entities = objects.len();
        // Sized first (within a learning run it never changes), then filled.
        if self.len() != entities + roles.len() {
            *self = Self::zeroed(entities + roles.len());
        }
        for (at, count) in objects.enumerate() {
            self.set(at, byte(count));
        }
        self.set_roles(roles);
    }

    /// Entity `entity`'s byte, for its count now `count` (the learner's model keeps its
    /// key up to date a step at a time, rather than rewriting every entity's).
    #[inline]
    pub fn set_count(&mut self, entity: usize, count: u32) {
        self.set(entity, byte(count));
    }

    /// The role counts' bytes, for counts now `roles`.
    #[inline]
    pub fn set_roles(&mut self, roles: [u32; 3]) {
        let entities = self.len() - roles.len();
        for (at, count) in roles.into_iter().enumerate() {
            self.set(entities + at, byte(count));
        }
    }

    /// Becomes a copy of `other`, reusing a heap key's allocation.
    pub fn copy_from(&mut self, other: &StateKey) {
        match (&mut self.0, &other.0) {
            (Bytes::Spilled(mine), Bytes::Spilled(theirs)) if mine.len() == theirs.len() => {
                mine.copy_from_slice(theirs);
            }
            _ => self.clone_from(other),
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
        assert!(!key.spilled());
        key.write(std::iter::repeat_n(1, INLINE_ENTITIES + 1), [1, 1, 1]);
        assert!(key.spilled(), "the bound is tight");
    }

    fn key_of(counts: &[u32]) -> StateKey {
        let mut key = StateKey::default();
        let (objects, roles) = counts.split_at(counts.len().saturating_sub(3));
        let mut three = [0; 3];
        three[..roles.len()].copy_from_slice(roles);
        key.write(objects.iter().copied(), three);
        key
    }

    proptest::proptest! {
        /// Two keys are equal exactly when their bytes are, and equal keys hash alike,
        /// inline or on the heap, whatever key was rewritten into which.
        #[test]
        fn keys_are_equal_as_their_bytes_are(
            a in proptest::collection::vec(0u32..300, 3..50),
            b in proptest::collection::vec(0u32..300, 3..50),
            edits in proptest::collection::vec((0usize..50, 0u32..300), 0..3),
            same in proptest::bool::ANY,
        ) {
            let b = if same { a.clone() } else { b };
            use std::hash::BuildHasher;
            let hash = |key: &StateKey| rustc_hash::FxBuildHasher.hash_one(key);
            let mut a_key = key_of(&a);
            let b_key = key_of(&b);
            for (at, count) in edits {
                let entities = a.len() - 3;
                if entities > 0 {
                    a_key.set_count(at % entities, count);
                }
            }
            let mut rewritten = b_key.clone();
            rewritten.copy_from(&a_key);
            proptest::prop_assert_eq!(&rewritten, &a_key);
            proptest::prop_assert_eq!(hash(&rewritten), hash(&a_key));
            proptest::prop_assert_eq!(a_key == b_key, a_key.bytes() == b_key.bytes());
            if a_key == b_key {
                proptest::prop_assert_eq!(hash(&a_key), hash(&b_key));
            }
            let bytes: Vec<u8> = b.iter().map(|&count| byte(count)).collect();
            proptest::prop_assert_eq!(b_key.bytes(), bytes);
            proptest::prop_assert_eq!(b_key.len(), b.len());
        }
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
