//! The digest of plans and states: 64-bit FNV-1a over little-endian words.
//!
//! Plan digests travel on the team channel (`TeamBody::PlanDigest`) and state digests end
//! up in summaries, so every process must compute them the same way: here, once.

/// An FNV-1a hasher fed with little-endian words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn bytes(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 = (self.0 ^ byte as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }

    pub fn u32(&mut self, word: u32) {
        self.bytes(&word.to_le_bytes());
    }

    pub fn u64(&mut self, word: u64) {
        self.bytes(&word.to_le_bytes());
    }

    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// The digest of byte strings one after the other (a recording frame's checksum: its
/// length, then its payload).
pub fn of_parts(parts: &[&[u8]]) -> u64 {
    let mut hash = Fnv1a::default();
    for part in parts {
        hash.bytes(part);
    }
    hash.finish()
}

/// The digest of a byte string (a snapshot's checksum).
pub fn of_bytes(bytes: &[u8]) -> u64 {
    let mut hash = Fnv1a::default();
    hash.bytes(bytes);
    hash.finish()
}

/// The digest of a sequence of 64-bit words.
pub fn of_words(words: impl IntoIterator<Item = u64>) -> u64 {
    let mut hash = Fnv1a::default();
    words.into_iter().for_each(|w| hash.u64(w));
    hash.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_published_fnv1a_vectors() {
        // FNV-1a 64 of "" and of "a".
        assert_eq!(Fnv1a::default().finish(), 0xcbf2_9ce4_8422_2325);
        let mut a = Fnv1a::default();
        a.bytes(b"a");
        assert_eq!(a.finish(), 0xaf63_dc4c_8601_ec8c);
        assert_ne!(of_words([1, 2]), of_words([2, 1]));
    }
}
