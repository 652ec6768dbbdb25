//! The supervisor as team.sh runs it: it starts the team, and a SIGTERM for it ends the
//! episode (the world still writes its summary), every child, and the namespace's files.

use std::time::{Duration, Instant};

use protocol::supervision::{EventKind, SupervisorEvent};
use protocol::Namespace;
use serde_json::Value;
use thinkalike::harness::{binaries, unique_namespace};

fn started_pids(events: &str) -> Vec<i32> {
    SupervisorEvent::parse_all(events)
        .into_iter()
        .filter(|e| e.event == EventKind::Started)
        .map(|e| e.pid as i32)
        .collect()
}

#[test]
fn a_sigterm_ends_the_episode_every_child_and_the_namespace() {
    let namespace = unique_namespace("supervised");
    let events = std::env::temp_dir().join(format!("{namespace}.events"));
    let supervisor = binaries().world_server.with_file_name("supervisor");
    let child = std::process::Command::new(&supervisor)
        .args(["--robots", "3", "--namespace", &namespace, "--events"])
        .arg(&events)
        .args([
            "--world",
            "--team-size",
            "3",
            "--realtime",
            "--speedup",
            "1",
            ";",
        ])
        .args(["--robot", "--policy", "greedy", ";"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Every process started.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut pids = Vec::new();
    while pids.len() < 4 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        pids = started_pids(&std::fs::read_to_string(&events).unwrap_or_default());
    }
    assert_eq!(pids.len(), 4, "the world and 3 robots started");
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: plain kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130), "stopped, not completed");
    let summary: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(summary["status"], "interrupted", "{summary:#}");
    for pid in pids {
        // SAFETY: signal 0 only asks whether the process exists.
        let alive = unsafe { libc::kill(pid, 0) } == 0;
        assert!(!alive, "child {pid} outlived the supervisor");
    }
    let left = protocol::ipc::namespace_files(&Namespace::new(&namespace).unwrap());
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_file(&events);
}
