//! Fault injection in CI: a small campaign of every fault, as real processes under the
//! supervisor (`forage-lab chaos`), asserting what was lost, duplicated, restarted and
//! rejoined. The full campaigns and their figures are in docs/RELIABILITY.md.

use std::path::PathBuf;

use serde_json::Value;
use thinkalike::harness::{binaries, unique_namespace};

fn chaos(fault: &str, extra: &[&str]) -> Value {
    let out: PathBuf = std::env::temp_dir().join(unique_namespace(&format!("chaos-{fault}")));
    let forage_lab = binaries().world_server.with_file_name("forage-lab");
    let output = std::process::Command::new(&forage_lab)
        .args(["chaos", "--episodes", "3", "--seed", "7", "--fault", fault])
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{fault}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let outcome: Value = serde_json::from_slice(&output.stdout).unwrap();
    let csv = std::fs::read_to_string(out.join("chaos.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        4,
        "a header and a row per episode: {csv}"
    );
    let _ = std::fs::remove_dir_all(&out);
    assert_eq!(outcome["episodes"], 3, "{outcome}");
    assert_eq!(
        outcome["completed"], 3,
        "{fault}: every episode completes: {outcome}"
    );
    assert_eq!(outcome["objects_lost"], 0, "{fault}: {outcome}");
    assert_eq!(outcome["objects_duplicated"], 0, "{fault}: {outcome}");
    assert_eq!(
        outcome["leftover_files"], 0,
        "{fault}: the supervisor cleans up: {outcome}"
    );
    outcome
}

/// A lockstep timeout generous for a loaded 2-core machine (a robot is declared dead by
/// its dead node, or by a stop past the timeout, never by slowness), and faults early in
/// the episode, so that a respawned robot has time to rejoin before the others finish.
const TIMEOUT: &[&str] = &["--lockstep-timeout-s", "5", "--ticks", "20-200"];

#[test]
fn killed_robots_are_respawned_and_rejoin() {
    let outcome = chaos("kill-robot", TIMEOUT);
    assert_eq!(outcome["restarts"], 3, "{outcome}");
    assert_eq!(
        outcome["rejoins"], 3,
        "every respawned robot rejoins: {outcome}"
    );
    assert!(
        outcome["deaths"].as_u64() >= Some(3),
        "each kill is seen: {outcome}"
    );
}

#[test]
fn a_killed_robot_without_respawn_leaves_the_rest_to_finish() {
    let outcome = chaos(
        "kill-robot",
        &["--respawn", "never", "--lockstep-timeout-s", "5"],
    );
    assert_eq!(outcome["restarts"], 0, "{outcome}");
    assert_eq!(outcome["rejoins"], 0, "{outcome}");
    assert!(outcome["deaths"].as_u64() >= Some(3), "{outcome}");
}

#[test]
fn a_long_stop_is_a_death_and_the_robot_rejoins_after_sigcont() {
    let outcome = chaos(
        "stop-robot",
        &["--stop-ms", "20000", "--lockstep-timeout-s", "2"],
    );
    assert!(outcome["deaths"].as_u64() >= Some(3), "{outcome}");
    assert_eq!(outcome["rejoins"], 3, "resumed, it rejoins: {outcome}");
}

#[test]
fn a_short_stop_kills_nobody() {
    let outcome = chaos(
        "stop-robot",
        &["--stop-ms", "300", "--lockstep-timeout-s", "5"],
    );
    assert_eq!(outcome["deaths"], 0, "{outcome}");
}

#[test]
fn a_killed_world_resumes_from_its_snapshot() {
    let outcome = chaos("kill-world", TIMEOUT);
    assert_eq!(outcome["restarts"], 3, "{outcome}");
    assert!(outcome["recover_ms_p50"].is_number(), "{outcome}");
}

#[test]
fn lossy_links_lose_nothing() {
    for fault in ["drop", "delay", "duplicate", "mixed"] {
        chaos(fault, TIMEOUT);
    }
}
