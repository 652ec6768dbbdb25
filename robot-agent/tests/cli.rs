//! The robot-agent's command line: bad input gets one clear line, naming the flag, the
//! value and the allowed range, and exit code 2, before any IPC (no shared memory left).

use std::process::Command;

fn robot_agent(args: &[&str]) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_robot-agent"))
        .args(args)
        .output()
        .expect("run robot-agent");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn an_unknown_policy_is_refused_listing_the_known_ones() {
    let (code, stderr) = robot_agent(&["--id", "0", "--namespace", "cli-x", "--policy", "psychic"]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("psychic") && stderr.contains("greedy"),
        "{stderr}"
    );
}

#[test]
fn bad_ids_and_namespaces_are_refused() {
    let (code, stderr) = robot_agent(&["--id", "400", "--namespace", "cli-x"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--id"), "{stderr}");
    let (code, stderr) = robot_agent(&["--id", "0", "--namespace", "a b"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--namespace"), "{stderr}");
    let (code, _) = robot_agent(&["--namespace", "cli-x"]);
    assert_eq!(code, Some(2), "--id is required");
}

#[test]
fn a_robot_gives_up_when_no_world_appears() {
    let ns = format!("cli-alone-{}", std::process::id());
    let (code, stderr) =
        robot_agent(&["--id", "0", "--namespace", &ns, "--world-timeout-s", "0.5"]);
    // The robot cleaned up its own services; only iceoryx2's per-namespace management
    // segment persists by design, and nobody else uses this namespace. Removed before
    // any assertion, so that a failure leaves nothing behind either.
    let namespace = protocol::Namespace::new(&ns).unwrap();
    let left = protocol::ipc::namespace_files(&namespace);
    protocol::ipc::remove_namespace_files(&namespace).unwrap();
    assert_eq!(code, Some(3), "{stderr}");
    assert!(stderr.contains("no sensation"), "{stderr}");
    assert!(
        left.iter()
            .all(|path| path.to_string_lossy().ends_with(".global_mgmt")),
        "leftover shared memory: {left:?}"
    );
}

#[test]
fn bad_brain_flags_are_refused_naming_the_flag() {
    for (args, flag) in [
        (vec!["--goal", "speed"], "--goal"),
        (vec!["--budget", "0"], "--budget"),
        (vec!["--budget-ms", "0"], "--budget-ms"),
        (vec!["--noise-sigma=-1"], "--noise-sigma"),
        (vec!["--miss-probability", "1.5"], "--miss-probability"),
        (
            vec!["--role-misread-probability=-0.1"],
            "--role-misread-probability",
        ),
    ] {
        let mut all = vec!["--id", "0", "--namespace", "cli-x"];
        all.extend(args);
        let (code, stderr) = robot_agent(&all);
        assert_eq!(code, Some(2), "{stderr}");
        assert!(stderr.contains(flag), "{flag}: {stderr}");
    }
}

/// Asserts that `args` (with `--check`, and without) are refused with exit code 2 and
/// exactly `error` as the one line on stderr, leaving no file in shared memory.
fn refused(args: &[&str], error: &str) {
    let ns = format!("cli-range-{}", std::process::id());
    for check in [true, false] {
        let mut all = vec!["--namespace", &ns];
        all.extend(args);
        if check {
            all.push("--check");
        }
        let output = Command::new(env!("CARGO_BIN_EXE_robot-agent"))
            .env("THINKALIKE_LOG", "error")
            .args(&all)
            .output()
            .expect("run robot-agent");
        let namespace = protocol::Namespace::new(&ns).unwrap();
        let left = protocol::ipc::namespace_files(&namespace);
        protocol::ipc::remove_namespace_files(&namespace).unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{all:?}: {stderr}");
        assert_eq!(stderr, format!("robot-agent: {error}\n"), "{all:?}");
        assert!(output.stdout.is_empty(), "{all:?}");
        assert!(left.is_empty(), "{all:?} left {left:?}");
    }
}

#[test]
fn every_flag_is_refused_outside_its_range_naming_flag_value_and_range() {
    for (args, error) in [
        (
            vec!["--id", "32"],
            "--id: 32 is outside the allowed range [0, 31]",
        ),
        (
            vec!["--id", "0", "--noise-sigma", "1e300"],
            "--noise-sigma: 1e300 is outside the allowed range [0, 10]",
        ),
        (
            vec!["--id", "0", "--noise-sigma=-0.5"],
            "--noise-sigma: -0.5 is outside the allowed range [0, 10]",
        ),
        (
            vec!["--id", "0", "--noise-sigma", "NaN"],
            "--noise-sigma: NaN is outside the allowed range [0, 10]",
        ),
        (
            vec!["--id", "0", "--miss-probability", "1.5"],
            "--miss-probability: 1.5 is outside the allowed range [0, 1]",
        ),
        (
            vec!["--id", "0", "--role-misread-probability", "inf"],
            "--role-misread-probability: inf is outside the allowed range [0, 1]",
        ),
        (
            vec!["--id", "0", "--budget", "0"],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["--id", "0", "--budget", "4000000000"],
            "--budget: 4000000000 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["--id", "0", "--budget-ms", "0"],
            "--budget-ms: 0 is outside the allowed range [1, 60000]",
        ),
        (
            vec!["--id", "0", "--budget-ms", "3600000"],
            "--budget-ms: 3600000 is outside the allowed range [1, 60000]",
        ),
        (
            vec!["--id", "0", "--world-timeout-s", "0"],
            "--world-timeout-s: 0 is outside the allowed range [0.01, 3600]",
        ),
        (
            vec!["--id", "0", "--world-timeout-s", "1e30"],
            "--world-timeout-s: 1e30 is outside the allowed range [0.01, 3600]",
        ),
        (
            vec!["--id", "0", "--goal", "speed"],
            "--goal: `speed` is not \"time\" or \"energy\"",
        ),
        // Malformed values: clap's first line, naming the flag and the value.
        (
            vec!["--id", "-1"],
            "invalid value '-1' for '--id <ID>': invalid digit found in string; the allowed range is [0, 31] (see --help)",
        ),
        (
            vec!["--id", "zero"],
            "invalid value 'zero' for '--id <ID>': invalid digit found in string; the allowed range is [0, 31] (see --help)",
        ),
        (
            vec!["--id", "0", "--budget", "5", "--budget-ms", "5"],
            "the argument '--budget <BUDGET>' cannot be used with '--budget-ms <BUDGET_MS>' (see --help)",
        ),
        (
            vec!["--id", "0", "--brain-seed", "18446744073709551616"],
            "invalid value '18446744073709551616' for '--brain-seed <BRAIN_SEED>': number too large to fit in target type; the allowed range is [0, 18446744073709551615] (see --help)",
        ),
    ] {
        refused(&args, error);
    }
}

#[test]
fn spin_us_and_profile_are_refused_naming_flag_value_and_range() {
    for (args, error) in [
        (
            vec!["--id", "0", "--spin-us", "100001"],
            "--spin-us: 100001 is outside the allowed range [0, 100000]",
        ),
        (
            vec!["--id", "0", "--spin-us", "-1"],
            "invalid value '-1' for '--spin-us <SPIN_US>': invalid digit found in string; the allowed range is [0, 100000] (see --help)",
        ),
        (
            vec!["--id", "0", "--spin-us", "many"],
            "invalid value 'many' for '--spin-us <SPIN_US>': invalid digit found in string; the allowed range is [0, 100000] (see --help)",
        ),
        (
            vec!["--id", "0", "--profile", "/tmp/thinkalike-turns-never-created", "--profile-by-turns", "2000000"],
            "--profile-by-turns: 2000000 is outside the allowed range [1, 1000000]",
        ),
        (
            vec!["--id", "0", "--profile-by-turns", "64"],
            "the following required arguments were not provided: --profile <DIR> (see --help)",
        ),
        (
            vec!["--id", "0", "--profile", "/dev/null/x"],
            "--profile /dev/null/x: cannot create it: /dev/null is not a directory",
        ),
    ] {
        refused(&args, error);
    }
    for edge in ["0", "100000"] {
        let (code, stderr) = robot_agent(&["--id", "0", "--spin-us", edge, "--check"]);
        assert_eq!(code, Some(0), "--spin-us {edge}: {stderr}");
    }
}

#[test]
fn the_edges_of_every_range_are_accepted() {
    let ns = format!("cli-edges-{}", std::process::id());
    let (code, stderr) = robot_agent(&[
        "--namespace",
        &ns,
        "--id",
        "31",
        "--noise-sigma",
        "10",
        "--miss-probability",
        "1",
        "--role-misread-probability",
        "0",
        "--budget",
        "100000",
        "--world-timeout-s",
        "3600",
        "--goal",
        "energy",
        "--check",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stderr) = robot_agent(&[
        "--namespace",
        &ns,
        "--id",
        "0",
        "--budget-ms",
        "60000",
        "--check",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let namespace = protocol::Namespace::new(&ns).unwrap();
    let left = protocol::ipc::namespace_files(&namespace);
    protocol::ipc::remove_namespace_files(&namespace).unwrap();
    assert!(left.is_empty(), "--check joins no team: {left:?}");
}

#[test]
fn check_validates_flags_without_joining_a_team() {
    let (code, stderr) = robot_agent(&["--id", "1", "--policy", "greedy", "--check"]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stderr) = robot_agent(&["--id", "1", "--policy", "nope", "--check"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--policy"), "{stderr}");
}

#[test]
fn consensus_modes_are_checked_and_named() {
    for mode in ["none", "filter", "leader"] {
        let (code, stderr) = robot_agent(&["--id", "0", "--consensus", mode, "--check"]);
        assert_eq!(code, Some(0), "{mode}: {stderr}");
    }
    let (code, stderr) = robot_agent(&["--id", "0", "--consensus", "vote", "--check"]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("--consensus: `vote` is not a mode; expected one of: none, filter, leader"),
        "{stderr}"
    );
    let (code, stderr) = robot_agent(&["--id", "0", "--robot-noise-sigma", "-1", "--check"]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("--robot-noise-sigma: -1 is outside"),
        "{stderr}"
    );
}
