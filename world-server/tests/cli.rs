//! The world-server's command line: bad input gets one clear line naming the flag or key,
//! the value and the allowed range, and exit code 2, before any IPC is set up (so that no
//! shared memory is left); `--check` checks exactly what a run would; the summary file is
//! written atomically, and a summary that cannot be written is reported; a world-server
//! that fails or ends last leaves nothing of its namespace behind.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use protocol::ipc::{namespace_files, remove_namespace_files};
use protocol::Namespace;

/// A namespace of this test process that no other test uses.
fn unique_namespace() -> String {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    format!(
        "cli{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::SeqCst)
    )
}

fn command(namespace: &str, args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_world-server"));
    command
        .env("THINKALIKE_LOG", "error")
        // The environment, so that a test can give --namespace itself.
        .env(Namespace::ENV_VAR, namespace)
        .args(args);
    command
}

/// Runs world-server in a namespace of its own: exit code, stdout, stderr, and the
/// namespace's iceoryx2 files it left (removed, so that a failure leaves none either).
fn run_in(namespace: &str, args: &[&str]) -> (Option<i32>, String, String, Vec<PathBuf>) {
    let output = command(namespace, args).output().expect("run world-server");
    let (code, stdout, stderr) = decode(output);
    (code, stdout, stderr, take_files(namespace))
}

fn decode(output: Output) -> (Option<i32>, String, String) {
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn take_files(namespace: &str) -> Vec<PathBuf> {
    let namespace = Namespace::new(namespace).unwrap();
    let left = namespace_files(&namespace);
    remove_namespace_files(&namespace).unwrap();
    left
}

fn world_server(args: &[&str]) -> (Option<i32>, String) {
    let (code, _, stderr, left) = run_in(&unique_namespace(), args);
    assert!(left.is_empty(), "{args:?} left {left:?}");
    (code, stderr)
}

/// Asserts that `args` are refused with exit code 2 and exactly `error` as the one line
/// on stderr, without a byte on stdout or a file in shared memory.
fn refused(args: &[&str], error: &str) {
    let (code, stdout, stderr, left) = run_in(&unique_namespace(), args);
    assert_eq!(code, Some(2), "{args:?}: {stderr}");
    assert_eq!(stderr, format!("world-server: {error}\n"), "{args:?}");
    assert!(stdout.is_empty(), "{args:?}: {stdout}");
    assert!(left.is_empty(), "{args:?} left {left:?}");
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("thinkalike-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn scenario_file(name: &str, text: &str) -> PathBuf {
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
fn a_tiny_speedup_is_refused_with_its_range_and_leaves_no_shared_memory() {
    // It used to overflow the tick period's Duration: a panic (exit 101) that left the
    // namespace's management segment in /dev/shm.
    let range_error = "--speedup: 1e-30 is outside the allowed range [0.01, 1000]";
    refused(&["--realtime", "--speedup", "1e-30"], range_error);
    refused(
        &["--realtime", "--speedup", "1e-30", "--check"],
        range_error,
    );
    // Checked with or without --realtime: a flag given is a flag checked.
    refused(&["--speedup", "1e-30"], range_error);
}

#[test]
fn every_numeric_flag_is_refused_outside_its_range_naming_flag_value_and_range() {
    for (args, error) in [
        (
            vec!["--realtime", "--speedup", "0"],
            "--speedup: 0 is outside the allowed range [0.01, 1000]",
        ),
        (
            vec!["--realtime", "--speedup", "1e300"],
            "--speedup: 1e300 is outside the allowed range [0.01, 1000]",
        ),
        (
            vec!["--realtime", "--speedup", "NaN"],
            "--speedup: NaN is outside the allowed range [0.01, 1000]",
        ),
        (
            vec!["--realtime", "--speedup=-2"],
            "--speedup: -2 is outside the allowed range [0.01, 1000]",
        ),
        (
            vec!["--team-size", "0"],
            "--team-size: 0 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--team-size", "33"],
            "--team-size: 33 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--expect-robots", "0"],
            "--expect-robots: 0 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--expect-robots", "400"],
            "--expect-robots: 400 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--expect-robots", "5"],
            "--expect-robots 5: the scenario has 3 robots",
        ),
        (
            vec!["--lockstep-timeout-s", "0"],
            "--lockstep-timeout-s: 0 is outside the allowed range [0.01, 3600]",
        ),
        (
            vec!["--lockstep-timeout-s", "inf"],
            "--lockstep-timeout-s: inf is outside the allowed range [0.01, 3600]",
        ),
        (
            vec!["--startup-timeout-s", "1e9"],
            "--startup-timeout-s: 1000000000 is outside the allowed range [0.1, 3600]",
        ),
        (
            vec!["--startup-timeout-s", "NaN"],
            "--startup-timeout-s: NaN is outside the allowed range [0.1, 3600]",
        ),
    ] {
        refused(&args, error);
    }
}

#[test]
fn malformed_flags_get_one_line_naming_the_flag() {
    for (args, error) in [
        (
            vec!["--seed", "minus-one"],
            "invalid value 'minus-one' for '--seed <SEED>': invalid digit found in string; the allowed range is [0, 18446744073709551615] (see --help)",
        ),
        (
            vec!["--seed", "18446744073709551616"],
            "invalid value '18446744073709551616' for '--seed <SEED>': number too large to fit in target type; the allowed range is [0, 18446744073709551615] (see --help)",
        ),
        (
            vec!["--team-size", "-1"],
            "invalid value '-1' for '--team-size <TEAM_SIZE>': invalid digit found in string; the allowed range is [1, 32] (see --help)",
        ),
        (
            vec!["--speedup", "fast"],
            "invalid value 'fast' for '--speedup <SPEEDUP>': invalid float literal; the allowed range is [0.01, 1000] (see --help)",
        ),
        (
            vec!["--frobnicate"],
            "unexpected argument '--frobnicate' found (see --help)",
        ),
        (
            vec!["--check", "--remove-namespace-files"],
            "the argument '--check' cannot be used with '--remove-namespace-files' (see --help)",
        ),
    ] {
        refused(&args, error);
    }
    refused(
        &["--namespace", "no/slashes"],
        "--namespace: namespace `no/slashes` may only hold ASCII letters, digits and `-`",
    );
    let (code, stdout, _, _) = run_in(&unique_namespace(), &["--help"]);
    assert_eq!(code, Some(0));
    assert!(stdout.contains("--check"), "{stdout}");
}

#[test]
fn spin_us_is_refused_outside_its_range_naming_flag_value_and_range() {
    let range_error = "--spin-us: 100001 is outside the allowed range [0, 100000]";
    refused(&["--spin-us", "100001"], range_error);
    refused(&["--spin-us", "100001", "--check"], range_error);
    refused(
        &["--spin-us", "-1", "--check"],
        "invalid value '-1' for '--spin-us <SPIN_US>': invalid digit found in string; the allowed range is [0, 100000] (see --help)",
    );
    refused(
        &["--spin-us", "many", "--check"],
        "invalid value 'many' for '--spin-us <SPIN_US>': invalid digit found in string; the allowed range is [0, 100000] (see --help)",
    );
    for edge in ["0", "100000"] {
        let (code, stderr) = world_server(&["--spin-us", edge, "--check"]);
        assert_eq!(code, Some(0), "--spin-us {edge}: {stderr}");
    }
}

#[test]
fn profile_by_turns_is_refused_outside_its_range_or_without_a_profile() {
    let dir = std::env::temp_dir().join(format!("ws-turns-{}", std::process::id()));
    let dir = dir.to_str().unwrap();
    refused(
        &["--profile", dir, "--profile-by-turns", "0", "--check"],
        "--profile-by-turns: 0 is outside the allowed range [1, 1000000]",
    );
    refused(
        &["--profile", dir, "--profile-by-turns", "x", "--check"],
        "invalid value 'x' for '--profile-by-turns <TICKS>': invalid digit found in string; the allowed range is [1, 1000000] (see --help)",
    );
    refused(
        &[
            "--profile",
            dir,
            "--profile-by-turns",
            "64",
            "--realtime",
            "--check",
        ],
        "the argument '--profile-by-turns <TICKS>' cannot be used with '--realtime' (see --help)",
    );
    refused(
        &["--profile-by-turns", "64", "--check"],
        "the following required arguments were not provided: --profile <DIR> (see --help)",
    );
    let (code, stderr) = world_server(&["--profile", dir, "--profile-by-turns", "64", "--check"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        !std::path::Path::new(dir).exists(),
        "a check writes no part"
    );
}

#[test]
fn a_profile_directory_that_cannot_be_created_is_refused_before_anything_starts() {
    let error = "--profile /dev/null/x: cannot create it: /dev/null is not a directory";
    refused(&["--profile", "/dev/null/x"], error);
    refused(&["--profile", "/dev/null/x", "--check"], error);
    refused(
        &["--profile"],
        "a value is required for '--profile <DIR>' but none was supplied (see --help)",
    );
}

#[test]
fn a_summary_file_that_cannot_be_written_is_refused_before_the_episode() {
    refused(
        &["--summary-file", "/nonexistent/summary.json"],
        "--summary-file /nonexistent/summary.json: cannot create a file in /nonexistent: No such file or directory (os error 2)",
    );
    let dir = scratch_dir("summary-dir");
    let dir_arg = dir.to_str().unwrap();
    refused(
        &["--summary-file", dir_arg],
        &format!("--summary-file {dir_arg}: is a directory"),
    );
    refused(
        &["--summary-file", dir_arg, "--check"],
        &format!("--summary-file {dir_arg}: is a directory"),
    );
    let listing: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(listing.is_empty(), "the probe is removed: {listing:?}");
}

#[test]
fn check_validates_without_creating_any_shared_memory() {
    let (code, stdout, stderr, left) = run_in(&unique_namespace(), &["--check"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert_eq!(
        stderr,
        "world-server: check passed: scenario `default`, seed 7, 3 robots, 18 objects, lockstep\n"
    );
    assert!(left.is_empty(), "{left:?}");
    let dir = scratch_dir("check");
    let summary = dir.join("summary.json");
    let (code, _, stderr, left) = run_in(
        &unique_namespace(),
        &[
            "--check",
            "--team-size",
            "5",
            "--expect-robots",
            "5",
            "--seed",
            "3",
            "--realtime",
            "--speedup",
            "1000",
            "--summary-file",
            summary.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("5 robots") && stderr.contains("realtime"));
    assert!(left.is_empty(), "{left:?}");
    assert!(!summary.exists(), "--check writes no summary");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no probe left");
}

#[test]
fn check_refuses_a_bad_scenario_with_the_error_as_its_one_line() {
    let path = scenario_file(
        "bad-check.toml",
        &DEFAULT.replace("radius = 1.0", "radius = -2.0"),
    );
    let (code, stdout, stderr, left) = run_in(
        &unique_namespace(),
        &["--check", "--scenario", path.to_str().unwrap()],
    );
    assert_eq!(code, Some(2));
    assert!(stdout.is_empty());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("world-server: ") && stderr.contains("deposit.radius"),
        "{stderr}"
    );
    assert!(left.is_empty(), "{left:?}");
}

/// A world-server that waits for one robot that never comes: after `startup` it declares
/// the team lost and ends (exit 1).
fn lone_world(namespace: &str, startup: &str, extra: &[&str]) -> Child {
    lone_world_command(namespace, startup, extra)
        .spawn()
        .expect("spawn world-server")
}

/// The command of [`lone_world`], its stdout and stderr piped.
fn lone_world_command(namespace: &str, startup: &str, extra: &[&str]) -> Command {
    let mut args = vec!["--team-size", "1", "--startup-timeout-s", startup];
    args.extend(extra);
    let mut command = command(namespace, &args);
    command.stdout(Stdio::piped()).stderr(Stdio::piped());
    command
}

/// A lone world-server that is up: it logged "world-server up", after its ports are open
/// and its SIGINT/SIGTERM handler is in place. It waits for its robot for 300 s, far
/// longer than a loaded machine takes for anything a test does meanwhile, and is ended by
/// pid: by [`UpWorld::end`], or, if the test fails first, when it is dropped.
struct UpWorld {
    child: Option<Child>,
    stderr: Option<std::thread::JoinHandle<String>>,
}

impl UpWorld {
    fn start(namespace: &str, extra: &[&str]) -> Self {
        let mut child = lone_world_command(namespace, "300", extra)
            .env("THINKALIKE_LOG", "info")
            .spawn()
            .expect("spawn world-server");
        let (up, is_up) = std::sync::mpsc::channel();
        let pipe = child.stderr.take().unwrap();
        let stderr = std::thread::spawn(move || {
            let mut all = String::new();
            for line in std::io::BufRead::lines(std::io::BufReader::new(pipe)) {
                let line = line.unwrap_or_default();
                if line.contains("world-server up") {
                    let _ = up.send(());
                }
                all.push_str(&line);
                all.push('\n');
            }
            all
        });
        let mut world = Self {
            child: Some(child),
            stderr: Some(stderr),
        };
        if is_up.recv_timeout(Duration::from_secs(60)).is_err() {
            let (code, _, stderr) = world.end();
            panic!("world-server never came up ({code:?}): {stderr}");
        }
        world
    }

    /// Ends the world with SIGTERM: its exit code, stdout and stderr.
    fn end(&mut self) -> (Option<i32>, String, String) {
        let child = self.child.take().expect("ended once");
        // SAFETY: kill(2) with the pid of a child this test spawned and has not reaped.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let (code, stdout, _) = decode(child.wait_with_output().unwrap());
        let stderr = self.stderr.take().unwrap().join().unwrap();
        (code, stdout, stderr)
    }
}

impl Drop for UpWorld {
    fn drop(&mut self) {
        if self.child.is_some() {
            self.end();
        }
    }
}

fn temp_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect()
}

#[test]
fn the_summary_file_is_written_whole_and_the_last_world_leaves_no_shared_memory() {
    let namespace = unique_namespace();
    let dir = scratch_dir("summary-ok");
    let summary = dir.join("summary.json");
    let world = lone_world(
        &namespace,
        "0.2",
        &["--summary-file", summary.to_str().unwrap()],
    );
    let (code, stdout, stderr) = decode(world.wait_with_output().unwrap());
    let left = take_files(&namespace);
    assert_eq!(code, Some(1), "the team was lost: {stderr}");
    let text = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(text, stdout, "the file holds what stdout printed");
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["status"], "team_lost");
    assert!(json.get("summary_file_error").is_none());
    assert!(temp_files(&dir).is_empty(), "{:?}", temp_files(&dir));
    assert!(
        left.is_empty(),
        "the world was the last of its namespace: {left:?}"
    );
}

#[test]
fn a_summary_file_that_fails_at_the_end_is_reported_in_status_and_exit_code() {
    let namespace = unique_namespace();
    let dir = scratch_dir("summary-fails");
    let summary = dir.join("summary.json");
    let mut world = UpWorld::start(&namespace, &["--summary-file", summary.to_str().unwrap()]);
    // Once the world runs (it checked the file's directory before it started), the path
    // becomes a directory: the summary cannot be renamed onto it.
    let made = std::fs::create_dir(&summary);
    let (code, stdout, stderr) = world.end();
    made.unwrap();
    let left = take_files(&namespace);
    assert_eq!(code, Some(2), "{stderr}");
    let last = stderr.lines().last().unwrap_or("");
    assert!(
        last.starts_with(&format!(
            "world-server: --summary-file {}: cannot write the summary: ",
            summary.display()
        )),
        "{stderr}"
    );
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["status"], "summary_file_failed");
    assert_eq!(json["episode_status"], "interrupted");
    assert_eq!(json["completed"], false);
    assert!(
        last.ends_with(json["summary_file_error"].as_str().unwrap()),
        "{stdout}"
    );
    assert!(summary.is_dir());
    assert!(temp_files(&dir).is_empty(), "{:?}", temp_files(&dir));
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_second_world_fails_cleanly_and_the_first_cleans_up_when_it_ends() {
    let namespace = unique_namespace();
    let mut first = UpWorld::start(&namespace, &[]);
    let second = command(&namespace, &["--team-size", "1"]).output();
    // The second world found the first one's node, so it removed nothing of it.
    let ns = Namespace::new(&namespace).unwrap();
    let during = namespace_files(&ns);
    let (first_code, _, first_stderr) = first.end();
    let left = take_files(&namespace);
    let (code, stdout, stderr) = decode(second.unwrap());
    assert_eq!(code, Some(5), "an IPC failure, not bad input: {stderr}");
    assert!(stdout.is_empty());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("is another world-server running in this namespace?"),
        "{stderr}"
    );
    assert!(
        !during.is_empty(),
        "the first world's files stayed while it ran"
    );
    assert_eq!(
        first_code,
        Some(130),
        "the first world was interrupted: {first_stderr}"
    );
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn snapshot_resume_and_link_fault_flags_are_checked_before_anything_starts() {
    refused(
        &["--snapshot-every", "0", "--check"],
        "--snapshot-every: 0 is outside the allowed range [1, 1728000]",
    );
    refused(
        &["--snapshot", "/dev/null/x", "--check"],
        "--snapshot /dev/null/x: cannot write there: Not a directory (os error 20)",
    );
    refused(
        &["--resume", "/nonexistent-snapshot", "--check"],
        "--resume /nonexistent-snapshot: cannot read it: No such file or directory (os error 2)",
    );
    refused(
        &["--link-faults", "drop=1.5", "--check"],
        "--link-faults: drop=1.5 is outside the allowed range [0, 1]",
    );
    refused(
        &["--link-faults", "drop=0.6,delay=0.6"],
        "--link-faults: the rates drop + delay + duplicate + reorder sum to 1.2, more than 1 (a message suffers at most one fault)",
    );
}

#[test]
fn a_snapshot_resumes_only_its_own_episode() {
    let dir = scratch_dir("resume");
    let snapshot = dir.join("world.snapshot");
    // A lone world writes its first snapshot at the start, then waits for its robots.
    let namespace = unique_namespace();
    let snapshot_arg = snapshot.to_str().unwrap();
    let args = [
        "--team-size",
        "1",
        "--seed",
        "5",
        "--startup-timeout-s",
        "0.5",
        "--snapshot",
        snapshot_arg,
    ];
    let (_code, _stdout, _stderr, left) = run_in(&namespace, &args);
    assert!(left.is_empty(), "{left:?}");
    assert!(snapshot.is_file(), "the snapshot was written");
    let resume = |extra: &[&str]| {
        let mut all = vec!["--team-size", "1", "--resume", snapshot_arg, "--check"];
        all.extend(extra);
        world_server(&all)
    };
    let (code, stderr) = resume(&["--seed", "5", "--startup-timeout-s", "0.5"]);
    assert_eq!(code, Some(0), "its own episode: {stderr}");
    let (code, stderr) = resume(&["--seed", "6", "--startup-timeout-s", "0.5"]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("the snapshot is of scenario `default`, seed 5"),
        "{stderr}"
    );
    let (code, stderr) = resume(&["--seed", "5", "--startup-timeout-s", "0.5", "--realtime"]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("the snapshot's clock is Lockstep"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
