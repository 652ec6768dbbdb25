//! The supervisor's command line: every bad flag is one line naming it, its value and the
//! allowed range, exit 2, and nothing started. (Cargo builds the `supervisor` binary for
//! these tests, which the workspace's process tests use too.)

use std::process::Command;

/// A `--bin-dir` with files of the team's binaries' names: `--check` looks for them, and
/// `cargo test -p supervisor` alone builds no other package's binary.
fn bin_dir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("supervisor-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["world-server", "robot-agent"] {
        std::fs::write(dir.join(name), b"").unwrap();
    }
    dir
}

fn supervisor(args: &[&str]) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_supervisor"))
        .arg("--bin-dir")
        .arg(bin_dir())
        .args(args)
        .output()
        .expect("run the supervisor");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn bad_flags_are_refused_naming_flag_value_and_range() {
    let base = ["--namespace", "cli-test", "--check"];
    for (args, error) in [
        (
            vec!["--robots", "0"],
            "--robots: 0 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--robots", "3", "--max-restarts", "1001"],
            "--max-restarts: 1001 is outside the allowed range [0, 1000]",
        ),
        (
            vec!["--robots", "3", "--backoff-ms", "60001"],
            "--backoff-ms: 60001 is outside the allowed range [0, 60000]",
        ),
        (
            vec!["--robots", "3", "--snapshot-every", "0"],
            "--snapshot-every: 0 is outside the allowed range [1, 1728000]",
        ),
        (
            vec!["--robots", "3", "--respawn", "sometimes"],
            "invalid value 'sometimes' for '--respawn <RESPAWN>' [possible values: never, on-failure] (see --help)",
        ),
        (
            vec!["--robots", "3", "--world", "--namespace", "other", ";"],
            "--world: --namespace is the supervisor's to give",
        ),
    ] {
        let mut all = base.to_vec();
        all.extend(args);
        let (code, stderr) = supervisor(&all);
        assert_eq!(code, Some(2), "{all:?}: {stderr}");
        assert_eq!(stderr, format!("supervisor: {error}\n"), "{all:?}");
    }
    let (code, stderr) = supervisor(&["--robots", "3", "--namespace", "a b", "--check"]);
    assert_eq!(code, Some(2));
    assert!(stderr.starts_with("supervisor: --namespace:"), "{stderr}");
}

#[test]
fn a_valid_plan_passes_the_check_and_starts_nothing() {
    let (code, stderr) = supervisor(&[
        "--robots",
        "3",
        "--namespace",
        "cli-check",
        "--restart-world",
        "--check",
        "--world",
        "--seed",
        "4",
        ";",
        "--robot",
        "--policy",
        "greedy",
        ";",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
}
