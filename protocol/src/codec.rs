//! The one place where variable-sized data is encoded: serde with bincode 2.
//!
//! Team messages, and later scenario snapshots and recordings, go through these two
//! functions. Decoding is bounded by a byte limit, so a hostile length prefix cannot make
//! a process allocate without bound, and it never panics.

use serde::{de::DeserializeOwned, Serialize};

/// Why bytes could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    #[error("encoding failed: {0}")]
    Encode(#[from] bincode::error::EncodeError),
    #[error("decoding failed: {0}")]
    Decode(#[from] bincode::error::DecodeError),
    #[error("{trailing} trailing bytes after the message")]
    Trailing { trailing: usize },
}

/// The bincode configuration: little-endian, variable-length integers, at most `LIMIT` bytes.
fn config<const LIMIT: usize>() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<LIMIT>()
}

/// Encodes `value`, refusing to produce more than `LIMIT` bytes.
pub fn encode<T: Serialize, const LIMIT: usize>(value: &T) -> Result<Vec<u8>, CodecError> {
    Ok(bincode::serde::encode_to_vec(value, config::<LIMIT>())?)
}

/// Decodes one whole `T` from `bytes`, which must hold nothing else.
pub fn decode<T: DeserializeOwned, const LIMIT: usize>(bytes: &[u8]) -> Result<T, CodecError> {
    let (value, used) = bincode::serde::decode_from_slice(bytes, config::<LIMIT>())?;
    if used != bytes.len() {
        return Err(CodecError::Trailing {
            trailing: bytes.len() - used,
        });
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_trailing_bytes() {
        let value = (7u32, String::from("seven"), vec![1.5f64, 2.5]);
        let bytes = encode::<_, 1024>(&value).unwrap();
        let back: (u32, String, Vec<f64>) = decode::<_, 1024>(&bytes).unwrap();
        assert_eq!(back, value);

        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            decode::<(u32, String, Vec<f64>), 1024>(&longer),
            Err(CodecError::Trailing { trailing: 1 })
        ));
    }

    #[test]
    fn a_huge_length_prefix_is_refused_not_allocated() {
        // A Vec<u8> claiming u32::MAX elements, followed by nothing.
        let bytes = [252u8, 0xff, 0xff, 0xff, 0xff];
        assert!(decode::<Vec<u8>, 64>(&bytes).is_err());
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes: Vec<u8>) {
            let _ = decode::<(u64, Vec<String>), 256>(&bytes);
        }
    }
}
