//! The world-server's command line: bad input gets a clear error naming the problem and
//! exit code 2, before any IPC is set up.

use std::process::Command;

fn world_server(args: &[&str]) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_world-server"))
        .args(["--namespace", &format!("cli{}", std::process::id())])
        .args(args)
        .output()
        .expect("run world-server");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn scenario_file(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("thinkalike-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

const DEFAULT: &str = include_str!("../../scenarios/default.toml");

#[test]
fn a_scenario_with_a_bad_value_is_refused_naming_the_key() {
    let path = scenario_file(
        "bad-radius.toml",
        &DEFAULT.replace("radius = 1.0", "radius = -2.0"),
    );
    let (code, stderr) = world_server(&["--scenario", path.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("deposit.radius"), "{stderr}");
    assert!(stderr.contains("positive"), "{stderr}");
}

#[test]
fn a_scenario_with_an_unknown_key_is_refused_naming_the_key() {
    let path = scenario_file("typo.toml", &DEFAULT.replace("max_speed", "max_sped"));
    let (code, stderr) = world_server(&["--scenario", path.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("max_sped"), "{stderr}");
}

#[test]
fn a_missing_scenario_file_is_refused() {
    let (code, stderr) = world_server(&["--scenario", "/nonexistent/scenario.toml"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("cannot read"), "{stderr}");
}

#[test]
fn bad_flags_are_refused() {
    let (code, stderr) = world_server(&["--team-size", "99"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("robots"), "{stderr}");
    let (code, stderr) = world_server(&["--namespace", "no/slashes"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--namespace"), "{stderr}");
    let (code, _) = world_server(&["--seed", "minus-one"]);
    assert_eq!(code, Some(2));
    let (code, stderr) = world_server(&["--realtime", "--speedup", "0"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--speedup"), "{stderr}");
    let (code, stderr) = world_server(&["--expect-robots", "5"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("has 3 robots"), "{stderr}");
}
