//! The robot-agent's command line: bad input gets a clear error and exit code 2.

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

#[test]
fn check_validates_flags_without_joining_a_team() {
    let (code, stderr) = robot_agent(&["--id", "1", "--policy", "greedy", "--check"]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stderr) = robot_agent(&["--id", "1", "--policy", "nope", "--check"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--policy"), "{stderr}");
}
