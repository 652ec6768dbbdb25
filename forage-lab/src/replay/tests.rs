use std::path::PathBuf;

use brain::sensation::NoiseModel;
use protocol::recording::{self, Frame, RecordingWriter};
use world_server::scenario::{Scenario, ScenarioSpec};

use super::*;
use crate::episode::{self, EpisodeOptions, RobotConfig};

fn here(seed: u64) -> Scenario {
    let spec = ScenarioSpec::from_toml(include_str!("../../../scenarios/here.toml")).unwrap();
    spec.build(seed)
}

/// A file of this test's own in the temporary directory, removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str) -> Self {
        let pid = std::process::id();
        Self(std::env::temp_dir().join(format!("thinkalike-replay-{pid}-{name}.rec")))
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Records an in-process episode into `file`; returns its summary's ticks.
fn record(
    file: &TempFile,
    scenario: Scenario,
    robots: &RobotConfig,
    options: &EpisodeOptions,
) -> u64 {
    let header = episode::recording_header(&scenario, robots, options, Vec::new()).unwrap();
    let mut writer = recording::create_file(&file.0, &header).unwrap();
    let report = episode::run_recorded(scenario, robots, options, &mut writer).unwrap();
    writer.flush().unwrap();
    report.summary.ticks
}

fn identical(outcome: Outcome) -> Checked {
    match outcome {
        Outcome::Identical(checked) => checked,
        Outcome::Differs(checked, divergence) => panic!("{divergence} ({checked:?})"),
    }
}

fn replays_identically(name: &str, robots: RobotConfig, options: EpisodeOptions) -> Checked {
    let file = TempFile::new(name);
    let ticks = record(&file, here(3), &robots, &options);
    let checked = identical(run(&file.0, true, None).unwrap());
    assert!(checked.complete, "{checked:?}");
    assert_eq!(checked.ticks, ticks);
    assert_eq!(checked.world_steps, ticks);
    assert_eq!(
        checked.world_sensations,
        ticks + 1,
        "and the last one, episode over"
    );
    assert!(checked.plan_digests >= 3, "{checked:?}");
    checked
}

#[test]
fn a_default_episode_replays_command_for_command() {
    let checked = replays_identically("default", RobotConfig::default(), EpisodeOptions::default());
    assert_eq!(
        checked.commands,
        3 * checked.ticks,
        "every robot answers every tick"
    );
}

#[test]
fn a_noisy_episode_replays_command_for_command() {
    let robots = RobotConfig {
        noise: NoiseModel {
            position_sigma: 0.05,
            miss_probability: 0.1,
            ..NoiseModel::default()
        },
        ..RobotConfig::default()
    };
    replays_identically("noisy", robots, EpisodeOptions::default());
}

#[test]
fn an_episode_with_a_robot_killed_replays_command_for_command() {
    let options = EpisodeOptions {
        kill: Some((1, 150)),
        ..EpisodeOptions::default()
    };
    let checked = replays_identically("killed", RobotConfig::default(), options);
    assert!(checked.commands < 3 * checked.ticks, "robot 1 fell silent");
}

#[test]
fn an_episode_over_lossy_links_replays_command_for_command() {
    let options = EpisodeOptions {
        link_faults: protocol::faults::LinkFaults::parse(
            "drop=0.1,delay=0.1,duplicate=0.05,seed=4",
        )
        .unwrap(),
        ..EpisodeOptions::default()
    };
    replays_identically("lossy", RobotConfig::default(), options);
}

/// The recording at `from` with `alter` applied to its frames, written to `to`.
fn altered(from: &TempFile, to: &TempFile, mut alter: impl FnMut(&mut Frame) -> bool) {
    let (mut reader, header) = recording::open_file(&from.0).unwrap();
    let mut writer = RecordingWriter::new(std::fs::File::create(&to.0).unwrap(), &header).unwrap();
    let mut altered = 0;
    while let Some(mut frame) = reader.next_frame().unwrap() {
        altered += usize::from(alter(&mut frame));
        writer.write(&frame).unwrap();
    }
    writer.flush().unwrap();
    assert_eq!(altered, 1, "exactly one frame altered");
}

fn divergence(outcome: Outcome) -> Divergence {
    match outcome {
        Outcome::Identical(checked) => panic!("not caught: {checked:?}"),
        Outcome::Differs(_, divergence) => divergence,
    }
}

#[test]
fn an_altered_recording_is_caught_at_the_tick_robot_and_field_altered() {
    let original = TempFile::new("original");
    record(
        &original,
        here(5),
        &RobotConfig::default(),
        &EpisodeOptions::default(),
    );
    assert!(matches!(
        run(&original.0, true, None).unwrap(),
        Outcome::Identical(_)
    ));

    // A command robot 2 never sent: its velocity at tick 300.
    let command = TempFile::new("command");
    altered(&original, &command, |frame| match frame {
        Frame::Command { command, .. } if command.robot_id == 2 && command.stamp.tick == 300 => {
            command.velocity[0] += 0.25;
            true
        }
        _ => false,
    });
    let caught = divergence(run(&command.0, false, None).unwrap());
    assert_eq!((caught.tick, caught.robot), (300, Some(2)), "{caught}");
    assert_eq!(caught.field, "command velocity", "{caught}");

    // A plan digest robot 0 never announced: its first.
    let digest = TempFile::new("digest");
    let mut first = true;
    altered(&original, &digest, |frame| match frame {
        Frame::Team {
            message: Ok(message),
            ..
        } if message.sender == 0 && first => match &mut message.body {
            protocol::team::TeamBody::PlanDigest { digest } => {
                *digest ^= 1;
                first = false;
                true
            }
            _ => false,
        },
        _ => false,
    });
    let caught = divergence(run(&digest.0, false, None).unwrap());
    assert_eq!(caught.robot, Some(0), "{caught}");
    assert!(caught.field.contains("plan_digest"), "{caught}");

    // A sensation the world never published: an object moved at tick 250. The world's
    // replay names it there; the brains answer it differently only ticks later.
    let sensation = TempFile::new("sensation");
    altered(&original, &sensation, |frame| match frame {
        Frame::Sensation(record) if record.stamp.tick == 250 => {
            record.objects[4].position[1] += 0.5;
            true
        }
        _ => false,
    });
    let caught = divergence(run(&sensation.0, true, None).unwrap());
    assert_eq!((caught.tick, caught.robot), (250, None), "{caught}");
    assert_eq!(caught.field, "sensation objects[4]", "{caught}");
}

#[test]
fn a_cut_recording_replays_its_readable_prefix() {
    let whole = TempFile::new("whole");
    record(
        &whole,
        here(4),
        &RobotConfig::default(),
        &EpisodeOptions::default(),
    );
    let bytes = std::fs::read(&whole.0).unwrap();
    let cut = TempFile::new("cut");
    std::fs::write(&cut.0, &bytes[..bytes.len() * 2 / 3 + 7]).unwrap();
    let checked = identical(run(&cut.0, true, None).unwrap());
    assert!(!checked.complete);
    assert!(checked.cut_at_byte.is_some(), "{checked:?}");
    assert!(checked.ticks > 100, "{checked:?}");
}

#[test]
fn unreplayable_recordings_are_refused_with_the_reason() {
    let foreign = TempFile::new("foreign");
    std::fs::write(&foreign.0, b"not a recording at all").unwrap();
    let error = run(&foreign.0, false, None).unwrap_err();
    assert!(error.contains("not a thinkalike recording"), "{error}");
    assert!(error.contains(&foreign.0.display().to_string()), "{error}");

    let wall_clock = TempFile::new("wall-clock");
    let scenario = here(3);
    let options = EpisodeOptions::default();
    let header =
        episode::recording_header(&scenario, &RobotConfig::default(), &options, vec![]).unwrap();
    let mut header = header;
    header.robot_args = Some(vec!["--budget-ms".into(), "50".into()]);
    let writer = recording::create_file(&wall_clock.0, &header).unwrap();
    drop(writer);
    let error = run(&wall_clock.0, false, None).unwrap_err();
    assert!(error.contains("--budget-ms"), "{error}");
    let error = run(&wall_clock.0, false, Some(vec!["--polcy".into()])).unwrap_err();
    assert!(error.contains("--polcy"), "{error}");
}
