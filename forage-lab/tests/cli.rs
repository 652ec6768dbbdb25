//! forage-lab's command-line interface, end to end.

use serde_json::Value;

mod common;

use common::forage_lab;

fn input_file(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("forage-lab-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn schedule_answers_each_line_in_order() {
    let path = input_file(
        "tasks.jsonl",
        "{\"robots\": 2, \"costs\": [3, 3, 2, 2, 2]}\n\n{\"robots\": 3, \"costs\": [5.5]}\n",
    );
    let (code, stdout, stderr) = forage_lab(&["schedule", "--input", &path]);
    assert_eq!(code, Some(0), "{stderr}");
    let lines: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["lpt"]["makespan"], 7.0);
    assert_eq!(lines[0]["exact"]["makespan"], 6.0);
    assert_eq!(lines[0]["brute"]["makespan"], 6.0);
    assert_eq!(lines[0]["exact"]["assignment"].as_array().unwrap().len(), 2);
    // Every allocator's assignment shares out each task exactly once, and its makespan
    // is its fullest robot's load.
    let costs = [3.0, 3.0, 2.0, 2.0, 2.0];
    for allocator in ["lpt", "exact", "brute"] {
        let result = &lines[0][allocator];
        let lists: Vec<Vec<usize>> = serde_json::from_value(result["assignment"].clone()).unwrap();
        let mut tasks: Vec<usize> = lists.iter().flatten().copied().collect();
        tasks.sort_unstable();
        assert_eq!(tasks, [0, 1, 2, 3, 4], "{allocator}: {lists:?}");
        let fullest = lists
            .iter()
            .map(|l| l.iter().map(|&t| costs[t]).sum::<f64>())
            .fold(0.0, f64::max);
        assert_eq!(result["makespan"], fullest, "{allocator}");
        assert!(result["micros"].is_number(), "{allocator} reports its time");
    }
    assert_eq!(lines[1]["exact"]["makespan"], 5.5);
}

#[test]
fn schedule_leaves_brute_force_out_beyond_its_limit() {
    let costs: Vec<String> = (1..=14).map(|c| c.to_string()).collect();
    let path = input_file(
        "big.jsonl",
        &format!("{{\"robots\": 5, \"costs\": [{}]}}\n", costs.join(",")),
    );
    let (code, stdout, _) = forage_lab(&["schedule", "--input", &path]);
    assert_eq!(code, Some(0));
    let line: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert!(line.get("brute").is_none());
    // 5 robots, 14 tasks: 5.5 × 10^7 allocations, over the limit. 105 / 5 = 21:
    // 14+7, 13+8, 12+9, 11+10 and 1+…+6 make a perfect partition.
    assert_eq!(line["exact"]["makespan"], 21.0);
}

#[test]
fn schedule_errors_name_the_line_and_problem() {
    let path = input_file(
        "bad.jsonl",
        "{\"robots\": 2, \"costs\": [1]}\n{\"robots\": 0, \"costs\": [1]}\n",
    );
    let (code, stdout, stderr) = forage_lab(&["schedule", "--input", &path]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains(":2:") && stderr.contains("robots"),
        "{stderr}"
    );
    assert_eq!(
        stdout.lines().count(),
        1,
        "the good line before it was answered"
    );
    let path = input_file("neg.jsonl", "{\"robots\": 2, \"costs\": [1, -4]}\n");
    let (code, _, stderr) = forage_lab(&["schedule", "--input", &path]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("costs[1]"), "{stderr}");
    let path = input_file("typo.jsonl", "{\"robot\": 2, \"costs\": [1]}\n");
    let (code, _, stderr) = forage_lab(&["schedule", "--input", &path]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("robot"), "{stderr}");
}

#[test]
fn cluster_groups_points_within_the_pick_radius() {
    let path = input_file(
        "points.json",
        r#"{"pick_radius": 0.35, "arena": [10, 10], "note": "ignored",
            "points": [[2, 2], [2.1, 2.05], [8, 8], [5, 1]]}"#,
    );
    let (code, stdout, stderr) = forage_lab(&["cluster", "--input", &path]);
    assert_eq!(code, Some(0), "{stderr}");
    let out: Value = serde_json::from_str(stdout.trim()).unwrap();
    let members: Vec<Vec<u64>> = out["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            e["members"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| m.as_u64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(members, vec![vec![0, 1], vec![2], vec![3]]);
    let centre = &out["entities"][0]["center"];
    assert!((centre[0].as_f64().unwrap() - 2.05).abs() < 1e-9);
}

#[test]
fn cluster_errors_name_the_field() {
    let path = input_file(
        "bad-points.json",
        r#"{"pick_radius": -1, "arena": [10, 10], "points": []}"#,
    );
    let (code, _, stderr) = forage_lab(&["cluster", "--input", &path]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("pick_radius"), "{stderr}");
    let path = input_file("missing.json", r#"{"pick_radius": 1, "points": []}"#);
    let (code, _, stderr) = forage_lab(&["cluster", "--input", &path]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("arena"), "{stderr}");
    let (code, _, stderr) = forage_lab(&["cluster", "--input", "/nonexistent.json"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("cannot read"), "{stderr}");
}

fn scenario() -> String {
    format!("{}/../scenarios/default.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn plan_prints_a_deterministic_team_plan() {
    let args = [
        "plan",
        "--scenario",
        &scenario(),
        "--seed",
        "3",
        "--budget",
        "60",
    ];
    let (code, stdout, stderr) = forage_lab(&args);
    assert_eq!(code, Some(0), "{stderr}");
    let plan: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(plan["learning_episodes"], 60);
    assert!(plan["q_states"].as_u64().unwrap() > 1);
    assert!(plan["predicted_completion_s"].as_f64().unwrap() > 0.0);
    assert_eq!(plan["digest"].as_str().unwrap().len(), 16);
    let tasks = plan["tasks"].as_array().unwrap();
    assert_eq!(tasks.len(), 3, "one list per robot");
    let collected: usize = tasks
        .iter()
        .flat_map(|t| t.as_array().unwrap())
        .filter(|t| t["action"] == "collect")
        .count();
    assert!(collected >= 1);
    assert_eq!(plan["roles"].as_array().unwrap().len(), 3);
    let (_, again, _) = forage_lab(&args);
    assert_eq!(stdout, again, "same scenario and seed, same plan");
}

#[test]
fn plan_errors_name_the_problem() {
    let (code, _, stderr) = forage_lab(&[
        "plan",
        "--scenario",
        &scenario(),
        "--seed",
        "1",
        "--budget",
        "0",
    ]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--budget"), "{stderr}");
    let bad = input_file("bad.toml", "[arena]\nwidth = 1.0\n");
    let (code, _, stderr) = forage_lab(&["plan", "--scenario", &bad, "--seed", "1"]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("scenario key"), "{stderr}");
}

#[test]
fn brain_report_prints_its_tables() {
    let (code, stdout, stderr) = forage_lab(&["brain-report", "--seeds", "1"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("Q-updates per second"));
    assert!(stdout.contains("against the exact reference"));
    assert!(stdout.contains("| 5 | 15 |"));
}

#[test]
fn the_brain_tools_refuse_flags_outside_their_range() {
    for (args, error) in [
        (
            vec![
                "plan",
                "--scenario",
                &scenario(),
                "--seed",
                "1",
                "--budget",
                "0",
            ],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["brain-report", "--seeds", "0"],
            "--seeds: 0 is outside the allowed range [1, 100]",
        ),
        (
            vec!["brain-report", "--seeds", "101"],
            "--seeds: 101 is outside the allowed range [1, 100]",
        ),
    ] {
        assert_refused(&args, error);
    }
}

/// `args` exit 2 with exactly `forage-lab: {error}` on stderr and nothing on stdout.
fn assert_refused(args: &[&str], error: &str) {
    let (code, stdout, stderr) = forage_lab(args);
    assert_eq!(code, Some(2), "{args:?}: {stderr}");
    assert_eq!(stderr, format!("forage-lab: {error}\n"), "{args:?}");
    assert!(stdout.is_empty(), "{args:?}: {stdout}");
}

#[test]
fn a_malformed_command_line_is_one_line_naming_the_flag() {
    for (args, error) in [
        (
            vec!["fig5", "--trials", "x", "--out", "/tmp/unused"],
            "invalid value 'x' for '--trials <TRIALS>': invalid digit found in string; the allowed range is [1, 10000] (see --help)",
        ),
        (
            vec!["fig5"],
            "the following required arguments were not provided: --out <OUT> (see --help)",
        ),
        (
            vec!["noise", "--sigmas", "0,,1", "--out", "/tmp/unused"],
            "invalid value '' for '--sigmas <SIGMAS>': cannot parse float from empty string; the allowed range is [0, 10] (see --help)",
        ),
        (
            vec!["fig6", "--trials=-1", "--out", "/tmp/unused"],
            "invalid value '-1' for '--trials <TRIALS>': invalid digit found in string; the allowed range is [1, 10000] (see --help)",
        ),
        (
            vec!["frobnicate"],
            "unrecognized subcommand 'frobnicate' (see --help)",
        ),
    ] {
        let (code, stdout, stderr) = forage_lab(&args);
        assert_eq!(code, Some(2), "{args:?}");
        assert_eq!(stderr, format!("forage-lab: {error}\n"), "{args:?}");
        assert!(stdout.is_empty());
    }
    let (code, stdout, _) = forage_lab(&["--help"]);
    assert_eq!(code, Some(0));
    assert!(stdout.contains("fig5"));
}

/// A directory of this test process under the temporary directory, not created.
fn out_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("forage-lab-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn latency_refuses_bad_flags_before_starting_anything() {
    let dir = out_dir("latency");
    let out = dir.to_str().unwrap();
    for (args, error) in [
        (
            vec!["--robots", "0"],
            "--robots: 0 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--robots", "33"],
            "--robots: 33 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--robots", "-1"],
            "invalid value '-1' for '--robots <ROBOTS>': invalid digit found in string; the allowed range is [1, 32] (see --help)",
        ),
        (
            vec!["--ticks", "5"],
            "--ticks: 5 is outside the allowed range [20, 1000000]",
        ),
        (
            vec!["--ticks", "1000001"],
            "--ticks: 1000001 is outside the allowed range [20, 1000000]",
        ),
        (
            vec!["--ticks", "many"],
            "invalid value 'many' for '--ticks <TICKS>': invalid digit found in string; the allowed range is [20, 1000000] (see --help)",
        ),
        (
            vec!["--repeats", "0"],
            "--repeats: 0 is outside the allowed range [1, 100]",
        ),
        (
            vec!["--repeats", "101"],
            "--repeats: 101 is outside the allowed range [1, 100]",
        ),
        (
            vec!["--speedup", "0"],
            "--speedup: 0 is outside the allowed range [0.01, 1000]",
        ),
        (
            vec!["--speedup", "NaN"],
            "--speedup: NaN is outside the allowed range [0.01, 1000]",
        ),
        (
            vec!["--speedup", "fast"],
            "invalid value 'fast' for '--speedup <SPEEDUP>': invalid float literal; the allowed range is [0.01, 1000] (see --help)",
        ),
        (
            vec!["--policy", "nope"],
            "--policy: unknown policy `nope`; expected one of: hybrid-q, greedy, cbba",
        ),
        (
            vec!["--budget", "0"],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["--spin-us", "100001"],
            "--spin-us: 100001 is outside the allowed range [0, 100000]",
        ),
        (
            vec!["--scenario", "/nonexistent.toml"],
            "--scenario /nonexistent.toml: scenario key `(file)`: cannot read /nonexistent.toml: No such file or directory (os error 2)",
        ),
    ] {
        let mut all = vec!["latency", "--out", out];
        all.extend(args);
        assert_refused(&all, error);
    }
    // --out is created before the first process starts.
    assert!(!dir.exists(), "nothing ran, so --out was never created");
}

#[test]
fn profile_without_parts_is_refused_naming_the_parts_directory() {
    let dir = out_dir("profile");
    let parts = dir.join("parts");
    let (code, stdout, stderr) = forage_lab(&["profile", dir.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert_eq!(
        stderr,
        format!(
            "forage-lab: cannot read {}: No such file or directory (os error 2)\n",
            parts.display()
        )
    );
    assert!(stdout.is_empty(), "{stdout}");
    std::fs::create_dir_all(&parts).unwrap();
    let (code, stdout, stderr) = forage_lab(&["profile", dir.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert_eq!(
        stderr,
        format!(
            "forage-lab: {}: no profile parts (was the team run with --profile?)\n",
            parts.display()
        )
    );
    assert!(stdout.is_empty(), "{stdout}");
    assert!(!dir.join("trace.json").exists(), "nothing was merged");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn chaos_refuses_bad_flags_before_starting_anything() {
    let dir = out_dir("chaos");
    let out = dir.to_str().unwrap();
    for (args, error) in [
        (
            vec!["--fault", "bogus"],
            "--fault: unknown fault `bogus`; expected one of: kill-robot, stop-robot, kill-world, drop, delay, duplicate, mixed",
        ),
        (
            vec!["--fault", "drop", "--episodes", "0"],
            "--episodes: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["--fault", "drop", "--rate", "1.5"],
            "--rate: 1.5 is outside the allowed range [0, 1]",
        ),
        (
            vec!["--fault", "drop", "--respawn", "always"],
            "--respawn: `always` is not never or on-failure",
        ),
        (
            vec!["--fault", "drop", "--ticks", "5-2"],
            "--ticks: `5-2` is not A-B with 1 <= A <= B <= 1000000",
        ),
        (
            vec!["--fault", "drop", "--stop-ms", "0"],
            "--stop-ms: 0 is outside the allowed range [1, 60000]",
        ),
    ] {
        let mut all = vec!["chaos", "--out", out];
        all.extend(args);
        assert_refused(&all, error);
    }
    assert!(!dir.exists(), "nothing started, nothing written");
}

#[test]
fn replay_and_view_refuse_what_is_no_recording_naming_the_file() {
    let foreign = input_file("foreign.rec", "hi\n");
    let not_a_recording = format!(
        "{foreign}: not a thinkalike recording (it starts with [68, 69, 0a], not [54, 48, 4b, 4c, 52, 45, 43, 00])"
    );
    assert_refused(&["replay", &foreign], &not_a_recording);
    assert_refused(&["replay", &foreign, "--world"], &not_a_recording);
    assert_refused(
        &["view", &foreign, "--out", "/tmp/never-written"],
        &not_a_recording,
    );
    let missing = input_file("dir-for-missing", "");
    let missing = format!("{missing}.absent.rec");
    let (code, _, stderr) = forage_lab(&["replay", &missing]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains(&missing) && stderr.contains("No such file"),
        "{stderr}"
    );
}

#[test]
fn a_recorded_episode_replays_and_a_damaged_one_is_named_by_byte() {
    let dir = out_dir("replay");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("episode.rec");
    let file_arg = file.to_str().unwrap();
    let (code, _, stderr) = forage_lab(&[
        "episode",
        "--scenario",
        &scenario(),
        "--seed",
        "4",
        "--policy",
        "greedy",
        "--record",
        file_arg,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stdout, stderr) = forage_lab(&["replay", file_arg, "--world"]);
    assert_eq!(code, Some(0), "{stderr}");
    let line: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(
        (line["identical"].as_bool(), line["complete"].as_bool()),
        (Some(true), Some(true)),
        "{line}"
    );

    // A payload byte of the frame that spans the file's middle: past the magic number and
    // version (10 bytes), each frame is a u32 length, a u64 checksum and the payload.
    let mut bytes = std::fs::read(&file).unwrap();
    let mut at = 10;
    loop {
        let length = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        if at + 12 + length > bytes.len() / 2 {
            bytes[at + 12] ^= 0x5a;
            break;
        }
        at += 12 + length;
    }
    let damaged = dir.join("damaged.rec");
    std::fs::write(&damaged, &bytes).unwrap();
    let (code, stdout, stderr) = forage_lab(&["replay", damaged.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stdout}");
    assert!(
        stderr.contains("(corrupt)") && stderr.contains("at byte"),
        "{stderr}"
    );

    let (code, _, stderr) = forage_lab(&["replay", file_arg, "--robot-args", "--polcy", "x", ";"]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("--polcy") && stderr.lines().count() == 1,
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_latency_probe_refuses_a_bad_floor_naming_the_flag_and_the_range() {
    let dir = out_dir("probe-flags");
    let dir = dir.to_str().unwrap();
    let base = [
        "latency-probe",
        "--namespace",
        "probe-flags-test",
        "--rounds",
        "1",
    ];
    for (args, error) in [
        (
            vec!["--role", "ping", "--spin-us", "1000", "--echoes", "0"],
            "--echoes: 0 is outside the allowed range [1, 32]",
        ),
        (
            vec!["--role", "echo", "--spin-us", "1000", "--robot", "40"],
            "--robot: 40 is outside the allowed range [0, 31]",
        ),
    ] {
        let mut all = base.to_vec();
        all.extend(args);
        all.extend(["--profile", dir]);
        let (code, _, stderr) = forage_lab(&all);
        assert_eq!(code, Some(2), "{all:?}: {stderr}");
        assert_eq!(stderr.trim(), format!("forage-lab: {error}"), "{all:?}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn an_episodes_timeline_is_written_and_a_bad_interval_refused_before_the_episode() {
    let dir = out_dir("timeline");
    let file = dir.join("course").join("timeline.csv");
    let file_arg = file.to_str().unwrap();
    let scenario = scenario();
    let episode = |extra: &[&str]| {
        let mut args = vec!["episode", "--scenario", &scenario, "--policy", "greedy"];
        args.extend(["--timeline", file_arg]);
        args.extend(extra);
        forage_lab(&args)
    };
    for (every, error) in [
        ("0", "--timeline-every: 0 is outside the allowed range [0.01, 86400]"),
        ("NaN", "--timeline-every: NaN is outside the allowed range [0.01, 86400]"),
        (
            "often",
            "invalid value 'often' for '--timeline-every <SECONDS>': invalid float literal; the allowed range is [0.01, 86400] (see --help)",
        ),
    ] {
        let (code, stdout, stderr) = episode(&["--timeline-every", every]);
        assert_eq!(code, Some(2), "{stdout}");
        assert_eq!(stderr, format!("forage-lab: {error}\n"));
        assert!(!file.exists(), "refused before the episode");
    }
    let (code, stdout, stderr) = episode(&["--timeline-every", "10"]);
    assert_eq!(code, Some(0), "{stderr}");
    let summary: Value = serde_json::from_str(&stdout).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("end_s,planning,fetching,delivering,sweeping,switching,waiting_for_sweep,idle,plans_made,free,carried,deposited")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let sim_time_s = summary["sim_time_s"].as_f64().unwrap();
    assert_eq!(rows.len(), (sim_time_s / 10.0).ceil() as usize, "{text}");
    let last = rows.last().unwrap();
    assert_eq!(last[11], summary["objects_deposited"].to_string(), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
