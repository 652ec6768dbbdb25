//! Every decoder of what crosses a process boundary, fed arbitrary bytes: the fixed-layout
//! messages as they could lie in shared memory (any bit pattern), and the team channel's
//! encoded messages. Nothing may panic; whatever is accepted must be what validation
//! promises.
//!
//! CI runs proptest's default case count (256 per property); for a long run on demand:
//! `PROPTEST_CASES=100000 cargo test -p protocol --release --test decoders`.

use proptest::prelude::*;
use protocol::limits::{MAX_OBJECTS, MAX_ROBOTS};
use protocol::team::TeamMessage;
use protocol::validate::{validate_command, validate_sensation};
use protocol::{Command, Sensation};

/// A message of type `T` made of `bytes`, as a sample in shared memory could hold it.
fn from_bytes<T: Copy>(bytes: &[u8]) -> T {
    assert_eq!(bytes.len(), std::mem::size_of::<T>());
    // SAFETY: `bytes` holds exactly one `T`, read unaligned; the messages are #[repr(C)]
    // structs of integers and floats only, for which every bit pattern is a value.
    unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
}

fn bytes_of<T>() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(any::<u8>(), std::mem::size_of::<T>())
}

proptest! {
    #[test]
    fn any_sensation_bytes_are_validated_without_panic(bytes in bytes_of::<Sensation>()) {
        let sensation: Sensation = from_bytes(&bytes);
        if validate_sensation(&sensation).is_ok() {
            // What is accepted is safe to index as the robots do.
            prop_assert!(sensation.robots().len() <= MAX_ROBOTS);
            prop_assert!(sensation.objects().len() <= MAX_OBJECTS);
            prop_assert!(sensation.sim_time_s.is_finite());
        }
    }

    #[test]
    fn any_command_bytes_are_validated_without_panic(
        bytes in bytes_of::<Command>(),
        robot in 0usize..MAX_ROBOTS,
        objects in 0usize..=MAX_OBJECTS,
    ) {
        let command: Command = from_bytes(&bytes);
        if let Ok(valid) = validate_command(&command, robot, objects) {
            prop_assert_eq!(command.robot_id as usize, robot);
            prop_assert!(valid.velocity.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn any_team_bytes_decode_without_panic_and_accepted_ones_round_trip(
        bytes in prop::collection::vec(any::<u8>(), 0..600),
    ) {
        if let Ok(message) = TeamMessage::decode(&bytes) {
            let again = TeamMessage::decode(&message.encode().unwrap()).unwrap();
            prop_assert_eq!(again, message);
        }
    }

    /// Random bytes rarely get past the first field: damage real messages instead.
    #[test]
    fn damaged_team_messages_decode_without_panic(
        digest: u64,
        policy in "[a-z-]{0,40}",
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        for body in [
            protocol::team::TeamBody::PlanDigest { digest },
            protocol::team::TeamBody::Hello { policy: policy.clone() },
        ] {
            let message = TeamMessage { sender: 1, seq: 0, stamp: Default::default(), body };
            let mut bytes = message.encode().unwrap();
            for (at, byte) in &flips {
                let i = at.index(bytes.len());
                bytes[i] ^= byte;
            }
            let _ = TeamMessage::decode(&bytes);
            let _ = TeamMessage::decode(&bytes[..cut.index(bytes.len() + 1)]);
        }
    }
}
