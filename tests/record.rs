//! Recording real teams (`world-server --record`) and replaying them
//! (`forage-lab replay`): a robot killed and respawned, and a world killed mid-episode.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::Value;
use thinkalike::harness::{binaries, Team};
use thinkalike::observer::Observer;

/// The recording file of the team in `namespace`.
fn recording(namespace_hint: &str) -> PathBuf {
    let pid = std::process::id();
    std::env::temp_dir().join(format!("thinkalike-record-{pid}-{namespace_hint}.rec"))
}

/// `forage-lab replay FILE --world`: whether it exited 0, and its JSON line.
fn replay(file: &Path) -> (bool, Value) {
    let forage_lab = binaries().world_server.with_file_name("forage-lab");
    let output = std::process::Command::new(forage_lab)
        .arg("replay")
        .arg(file)
        .arg("--world")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let line: Value =
        serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    (output.status.success(), line)
}

#[test]
fn a_team_with_a_robot_killed_and_respawned_replays_tick_for_tick() {
    let file = recording("respawn");
    let file_arg = file.to_string_lossy().into_owned();
    let world = [
        "--team-size",
        "3",
        "--seed",
        "5",
        "--lockstep-timeout-s",
        "20",
        "--record",
        &file_arg,
        "--record-robot-args",
        ";",
    ];
    let mut team = Team::start("rec-respawn", &world, &[0, 1, 2]);
    let observer = Observer::new(&team.namespace);
    observer.wait_for(Duration::from_secs(120), |s| s.stamp.tick > 150);
    team.signal_robot(1, libc::SIGKILL);
    observer.wait_for(Duration::from_secs(120), |s| {
        s.robots[1].alive == 0 || s.status().is_over()
    });
    team.respawn_robot(1, &[]);
    observer.wait_for(Duration::from_secs(120), |s| {
        s.robots[1].incarnation == 1 || s.status().is_over()
    });
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_eq!(
        summary["rejoins"].as_array().map(Vec::len),
        Some(1),
        "{summary:#}"
    );
    assert!(team.shutdown().is_empty(), "no shared memory left");

    let (identical, line) = replay(&file);
    let _ = std::fs::remove_file(&file);
    assert!(identical, "{line}");
    assert_eq!(line["complete"], true, "{line}");
    assert_eq!(line["world_steps"], summary["ticks"], "{line}");
    let commands = line["commands"].as_u64().unwrap();
    let ticks = summary["ticks"].as_u64().unwrap();
    assert!(
        commands > 2 * ticks && commands < 3 * ticks,
        "robot 1 was away a while: {line}"
    );
}

#[test]
fn a_world_killed_mid_episode_leaves_a_recording_that_replays_to_the_kill() {
    let file = recording("world-kill");
    let file_arg = file.to_string_lossy().into_owned();
    let world = [
        "--team-size",
        "3",
        "--seed",
        "2",
        "--record",
        &file_arg,
        "--record-robot-args",
        "--world-timeout-s",
        "2",
        ";",
    ];
    let mut team = Team::start_with(
        "rec-worldkill",
        &world,
        &[0, 1, 2],
        &["--world-timeout-s", "2"],
    );
    let observer = Observer::new(&team.namespace);
    observer.wait_for(Duration::from_secs(120), |s| s.stamp.tick > 300);
    drop(observer);
    team.signal_world(libc::SIGKILL);
    team.wait_all_robots();
    // The killed world could not remove its shared memory: shutdown removes it.
    let namespace = team.namespace.clone();
    let _ = team.shutdown();
    let left = protocol::ipc::namespace_files(&protocol::Namespace::new(&namespace).unwrap());
    assert!(
        left.iter()
            .all(|p| p.to_string_lossy().ends_with(".global_mgmt")),
        "{left:?}"
    );

    let (identical, line) = replay(&file);
    let _ = std::fs::remove_file(&file);
    assert!(identical, "{line}");
    assert_eq!(line["complete"], false, "{line}");
    // Up to protocol::recording::FILE_BUFFER (64 KiB, some 110 ticks here) of its end is lost.
    assert!(line["ticks"].as_u64() > Some(150), "{line}");
}
