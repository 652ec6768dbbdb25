use super::*;
use crate::messages::RobotSecret;
use crate::team::TeamBody;
use crate::EpisodeStatus;

fn header() -> Header {
    Header {
        thinkalike: "0.1.0".into(),
        recorded_by: "test".into(),
        scenario_name: "tiny".into(),
        seed: 7,
        robots: 2,
        objects: 3,
        clock: "lockstep".into(),
        world_args: vec!["--seed".into(), "7".into()],
        robot_args: Some(vec!["--policy".into(), "greedy".into()]),
        world: vec![1, 2, 3],
    }
}

fn sensation(tick: u64) -> Sensation {
    let mut sensation = Sensation {
        stamp: Stamp {
            tick,
            monotonic_ns: 99,
        },
        sim_time_s: tick as f64 * 0.05,
        robot_count: 2,
        object_count: 3,
        ..Sensation::default()
    };
    sensation.robots[1].position = [1.5, tick as f32];
    sensation.objects[2].position = [4.0, 2.0];
    sensation
}

fn frames() -> Vec<Frame> {
    let mut command = Command::pick(1, &[2]);
    command.stamp.tick = 3;
    command.secret = RobotSecret([9; 16]);
    let message = TeamMessage {
        sender: 1,
        seq: 0,
        stamp: Stamp::default(),
        body: TeamBody::PlanDigest { digest: 0xabc },
    };
    vec![
        Frame::Sensation(SensationRecord::from(&sensation(3))),
        Frame::Command {
            tick: 3,
            channel: 1,
            command,
            verdict: Verdict::Admitted,
        },
        Frame::Team {
            tick: 3,
            message: Ok(message),
        },
        Frame::Team {
            tick: 3,
            message: Err("garbled".into()),
        },
        Frame::Died {
            tick: 3,
            robot: 0,
            reason: "killed".into(),
        },
        Frame::Stepped {
            tick: 3,
            state_digest: 42,
        },
        Frame::Ended {
            summary_json: "{}".into(),
        },
    ]
}

fn recorded(frames: &[Frame]) -> Vec<u8> {
    let mut writer = RecordingWriter::new(Vec::new(), &header()).unwrap();
    for frame in frames {
        writer.write(frame).unwrap();
    }
    writer.flush().unwrap();
    let bytes = writer.bytes();
    let out = writer.into_inner();
    assert_eq!(bytes, out.len() as u64);
    out
}

fn read_all(bytes: &[u8]) -> Result<(Header, Vec<Frame>, Tail), ReadError> {
    let (mut reader, header) = RecordingReader::open(bytes)?;
    let mut frames = Vec::new();
    while let Some(frame) = reader.next_frame()? {
        frames.push(frame);
    }
    Ok((header, frames, reader.tail().unwrap()))
}

#[test]
fn frames_round_trip_and_commands_lose_their_secret() {
    let bytes = recorded(&frames());
    let (header_back, back, tail) = read_all(&bytes).unwrap();
    assert_eq!(header_back, header());
    assert_eq!(tail, Tail::Whole);
    assert_eq!(back.len(), frames().len());
    let Frame::Command { command, .. } = &back[1] else {
        panic!("{:?}", back[1])
    };
    assert_eq!(command.secret, RobotSecret::NONE, "never written");
    let mut expected = frames();
    if let Frame::Command { command, .. } = &mut expected[1] {
        command.secret = RobotSecret::NONE;
    }
    assert_eq!(back, expected);
}

#[test]
fn a_file_cut_anywhere_reads_as_the_frames_before_the_cut() {
    let bytes = recorded(&frames());
    let whole = read_all(&bytes).unwrap().1;
    let header_end = {
        let (reader, _) = RecordingReader::open(&bytes[..]).unwrap();
        reader.readable_len() as usize
    };
    for cut in header_end..bytes.len() {
        let (_, frames, tail) = read_all(&bytes[..cut]).unwrap();
        assert!(whole.starts_with(&frames), "cut at {cut}");
        let at_boundary = tail == Tail::Whole;
        let (mut reader, _) = RecordingReader::open(&bytes[..cut]).unwrap();
        while reader.next_frame().unwrap().is_some() {}
        assert_eq!(
            at_boundary,
            reader.readable_len() as usize == cut,
            "cut at {cut}"
        );
    }
    for cut in 0..header_end {
        assert!(read_all(&bytes[..cut]).is_err(), "no header at {cut}");
    }
}

#[test]
fn corruption_foreign_files_and_other_versions_are_named() {
    let bytes = recorded(&frames());
    let (reader, _) = RecordingReader::open(&bytes[..]).unwrap();
    let first_frame = reader.readable_len() as usize;
    let mut corrupt = bytes.clone();
    corrupt[first_frame + 14] ^= 0xff;
    let error = read_all(&corrupt).unwrap_err().to_string();
    assert!(error.contains(&format!("at byte {first_frame}")), "{error}");
    assert!(error.contains("corrupt"), "{error}");

    let error = read_all(b"#!/bin/sh\necho hi\n").unwrap_err();
    assert!(matches!(error, ReadError::NotARecording { .. }), "{error}");
    let mut later = bytes.clone();
    later[8] = 9;
    let error = read_all(&later).unwrap_err().to_string();
    assert!(error.contains("format 9"), "{error}");
}

#[test]
fn a_sensation_record_restores_the_sensation_and_names_a_difference() {
    let original = sensation(5);
    let record = SensationRecord::from(&original);
    assert_eq!(record.robots.len(), 2);
    assert_eq!(record.objects.len(), 3);
    let back = record.to_sensation().unwrap();
    assert_eq!(back.robots(), original.robots());
    assert_eq!(back.objects(), original.objects());
    assert_eq!(back.stamp, original.stamp);
    assert_eq!(back.status(), EpisodeStatus::Running);

    let mut moved = record.clone();
    moved.robots[1].position[0] += 0.001;
    moved.stamp.monotonic_ns = 1;
    let (field, _, _) = record.first_difference(&moved).unwrap();
    assert_eq!(field, "robots[1]");
    let mut restamped = record.clone();
    restamped.stamp.monotonic_ns = 12345;
    assert_eq!(
        record.first_difference(&restamped),
        None,
        "publication time is not content"
    );
    let mut too_many = record;
    too_many.objects = vec![ObjectView::default(); MAX_OBJECTS + 1];
    assert!(too_many.to_sensation().unwrap_err().contains("at most"));
}

#[test]
fn commands_differ_by_what_the_robot_decided_not_by_its_process() {
    let mut recorded = Command::drive(1, [0.5, -0.25]);
    recorded.stamp.tick = 8;
    recorded.pid = 4242;
    recorded.stamp.monotonic_ns = 17;
    let mut replayed = recorded;
    replayed.pid = 1;
    replayed.stamp.monotonic_ns = 18;
    assert_eq!(command_difference(&recorded, &replayed), None);
    replayed.velocity[1] = -0.2500001;
    let (field, a, b) = command_difference(&recorded, &replayed).unwrap();
    assert_eq!((field.as_str(), a.as_str()), ("velocity", "[0.5, -0.25]"));
    assert_ne!(a, b);
    let picking = Command::pick(1, &[2]);
    let (field, _, _) = command_difference(&Command::pick(1, &[0]), &picking).unwrap();
    assert_eq!(field, "pick");
}

proptest::proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(tail: Vec<u8>) {
        let mut bytes = recorded(&frames()[..1]);
        bytes.extend_from_slice(&tail);
        let _ = read_all(&bytes);
    }
}
