//! The experiment commands end to end, with small trial counts: every file they promise
//! is written, the CSV has the promised columns, and bad flags are refused by name.

use std::path::{Path, PathBuf};

mod common;

use common::forage_lab;
use robot_agent::policy::Activity;

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("forage-lab-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn scenario(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

fn assert_files(dir: &Path, files: &[&str]) {
    for file in files {
        let path = dir.join(file);
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        assert!(size > 0, "{} is missing or empty", path.display());
    }
}

fn run_ok(args: &[&str]) {
    let (code, _, stderr) = forage_lab(args);
    assert_eq!(code, Some(0), "forage-lab {args:?}: {stderr}");
}

#[test]
fn episode_prints_the_world_servers_summary() {
    let (code, stdout, stderr) = forage_lab(&[
        "episode",
        "--scenario",
        &scenario("here.toml"),
        "--seed",
        "5",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["clock"], "in-process");
    assert_eq!(summary["policy"], "hybrid-q");
    assert!(!summary["plans"].as_array().unwrap().is_empty());
    let (code, stdout, _) = forage_lab(&[
        "episode",
        "--scenario",
        &scenario("default.toml"),
        "--seed",
        "5",
        "--team",
        "greedy",
    ]);
    assert_eq!(code, Some(0));
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["policy"], "greedy");
    assert_eq!(summary["robots"][2]["capability"], "S/P1");
}

#[test]
fn fig5_runs_every_team_on_every_layout() {
    let dir = out_dir("fig5");
    run_ok(&[
        "fig5",
        "--trials",
        "2",
        "--seed",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_files(&dir, &["fig5.csv", "fig5.png", "fig5.svg", "fig5.md"]);
    let csv = std::fs::read_to_string(dir.join("fig5.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..4], ["layout", "objects", "team", "completion_s"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 8, "2 layouts × 4 teams");
    for team in ["HoSr", "HeFr", "HeRe", "greedy"] {
        assert_eq!(rows.iter().filter(|r| r[2] == team).count(), 2, "{team}");
    }
    for layout in ["0", "1"] {
        let objects: Vec<&str> = rows
            .iter()
            .filter(|r| r[0] == layout)
            .map(|r| r[1])
            .collect();
        assert!(objects.windows(2).all(|w| w[0] == w[1]), "paired by layout");
        let n: usize = objects[0].parse().unwrap();
        assert!((12..=24).contains(&n));
    }
    let report = std::fs::read_to_string(dir.join("fig5.md")).unwrap();
    assert!(
        report.contains("Wilcoxon") && report.contains("HeRe − HeFr"),
        "{report}"
    );
    // The same seed gives the same completion times.
    let again = out_dir("fig5-again");
    run_ok(&[
        "fig5",
        "--trials",
        "2",
        "--seed",
        "3",
        "--jobs",
        "1",
        "--out",
        again.to_str().unwrap(),
    ]);
    let times = |dir: &Path| -> Vec<String> {
        std::fs::read_to_string(dir.join("fig5.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').take(6).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(times(&dir), times(&again));
}

#[test]
fn fig6_and_fig7_compare_the_allocators() {
    let dir = out_dir("fig67");
    run_ok(&["fig6", "--trials", "3", "--out", dir.to_str().unwrap()]);
    run_ok(&["fig7", "--trials", "3", "--out", dir.to_str().unwrap()]);
    assert_files(
        &dir,
        &[
            "fig6.csv",
            "fig6a.png",
            "fig6b.svg",
            "fig6.md",
            "fig7.csv",
            "fig7a.svg",
            "fig7b.png",
            "fig7.md",
        ],
    );
    let csv = std::fs::read_to_string(dir.join("fig6.csv")).unwrap();
    // 15 task counts × 3 trials × 3 methods (brute force runs at every size on 2 robots).
    assert_eq!(csv.lines().count(), 1 + 15 * 3 * 3);
}

#[test]
fn anytime_and_noise_write_their_reports() {
    let dir = out_dir("anytime");
    run_ok(&[
        "anytime",
        "--budgets",
        "20,80",
        "--trials",
        "1",
        "--small-trials",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_files(
        &dir,
        &[
            "anytime.csv",
            "anytime.png",
            "anytime_gap.svg",
            "anytime.md",
        ],
    );
    let dir = out_dir("noise");
    run_ok(&[
        "noise",
        "--sigmas",
        "0,0.05",
        "--misses",
        "0.05",
        "--robot-sigmas",
        "0.05",
        "--roles",
        "0.05",
        "--combined",
        "0.02:0.05:0.02:0.01",
        "--consensus",
        "none,leader,cbba",
        "--trials",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_files(
        &dir,
        &[
            "noise.csv",
            "noise_sigma_time.png",
            "noise_sigma_bytes.svg",
            "noise_miss_conduct.svg",
            "noise_robot-sigma_time.png",
            "noise_role_conduct.png",
            "noise_combined_bytes.png",
            "noise.md",
        ],
    );
    let csv = std::fs::read_to_string(dir.join("noise.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[10..], ["mode", "team_bytes_per_robot"]);
    // 6 levels (σ 0 and 0.05, a robot σ, a role, a miss, a combined) × 3 modes.
    assert_eq!(csv.lines().count(), 1 + 6 * 3);
    for mode in ["none", "leader"] {
        let clean = csv
            .lines()
            .find(|l| l.starts_with("sigma,0,") && l.contains(&format!(",{mode},")))
            .unwrap();
        let disagreement: f64 = clean.split(',').nth(5).unwrap().parse().unwrap();
        assert_eq!(
            disagreement, 0.0,
            "zero noise: the robots never disagree: {clean}"
        );
    }
    let bytes = |level: &str, mode: &str| -> f64 {
        let row = csv
            .lines()
            .find(|l| l.starts_with(&format!("sigma,{level},")) && l.contains(&format!(",{mode},")))
            .unwrap();
        row.split(',').nth(11).unwrap().parse().unwrap()
    };
    // Every robot says hello and announces its plans; under noise the leader sends views
    // too, and CBBA robots send bid rounds.
    assert!(bytes("0", "none") > 0.0);
    assert_eq!(
        bytes("0", "leader"),
        bytes("0", "none"),
        "no views without noise"
    );
    assert!(
        bytes("0.05", "leader") > bytes("0", "leader"),
        "views under noise"
    );
    assert!(bytes("0.05", "cbba") > bytes("0.05", "leader"));
    let report = std::fs::read_to_string(dir.join("noise.md")).unwrap();
    assert!(
        report.contains("| combined | 0.02/0.05/0.02/0.01 | leader |"),
        "{report}"
    );
}

#[test]
fn sweep_measures_every_cell_and_reports_landings() {
    let dir = out_dir("sweep");
    run_ok(&["sweep", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert_files(&dir, &["sweep.csv", "sweep.md"]);
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    // 5 distances × 5 approaches × 4 pile sizes × 1 trial, and the header.
    assert_eq!(csv.lines().count(), 101);
    assert!(csv.lines().nth(1).unwrap().split(',').count() == 9);
    let report = std::fs::read_to_string(dir.join("sweep.md")).unwrap();
    assert!(report.contains("time / predicted"), "{report}");
}

#[test]
fn scale_measures_plans_beyond_the_papers_sizes_and_runs_both_policies() {
    let dir = out_dir("scale");
    let out = dir.to_str().unwrap();
    run_ok(&[
        "scale",
        "--objects",
        "12,40",
        "--robots",
        "3,5",
        "--episode-objects",
        "8",
        "--layouts",
        "1",
        "--repeats",
        "1",
        "--budget",
        "20",
        "--jobs",
        "2",
        "--out",
        out,
    ]);
    assert_files(
        &dir,
        &[
            "plan.csv",
            "episodes.csv",
            "scale.md",
            "plan.png",
            "completion.png",
        ],
    );
    let plans = std::fs::read_to_string(dir.join("plan.csv")).unwrap();
    let mut lines = plans.lines();
    assert_eq!(
        lines.next(),
        Some("objects,robots,entities,regions,plan_ms,peak_mb,q_states,q_updates,predicted_s")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "{plans}");
    for row in &rows {
        let entities: usize = row[2].parse().unwrap();
        let regions: usize = row[3].parse().unwrap();
        // The paper's sizes are one region; beyond 24 entities the field is split.
        assert_eq!(regions > 1, entities > 24, "{row:?}");
        assert!(
            row[5].parse::<f64>().unwrap() > 0.0,
            "a plan takes heap: {row:?}"
        );
    }
    assert!(
        rows.iter().any(|r| r[3] != "1"),
        "40 objects are split: {plans}"
    );
    let episodes = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let policies: Vec<&str> = episodes
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(4).unwrap())
        .collect();
    assert_eq!(policies, ["hybrid-q", "greedy", "hybrid-q", "greedy"]);
    let header: Vec<&str> = episodes.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in episodes.lines().skip(1) {
        let row: Vec<&str> = line.split(',').collect();
        let predicted = row[column("predicted_s")];
        // Only the brain plans, so only its rows say what its first plan predicted.
        assert_eq!(
            predicted.is_empty(),
            row[column("policy")] == "greedy",
            "{line}"
        );
        let robots: f64 = row[column("robots")].parse().unwrap();
        let completion: f64 = row[column("completion_s")].parse().unwrap();
        let accounted: f64 = Activity::ALL
            .iter()
            .map(|a| row[column(&format!("{}_s", a.label()))])
            .map(|v| v.parse::<f64>().unwrap())
            .sum();
        // Every robot-second of the episode is spent on some activity.
        assert!(
            (accounted - robots * completion).abs() <= 0.01 * robots * completion + 1.0,
            "{accounted} robot-s accounted for of {robots} × {completion}: {line}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    for (flag, value, error) in [
        (
            "--objects",
            "1025",
            "--objects: 1025 is outside the allowed range [1, 1024]",
        ),
        (
            "--robots",
            "33",
            "--robots: 33 is outside the allowed range [1, 32]",
        ),
        (
            "--layouts",
            "1001",
            "--layouts: 1001 is outside the allowed range [0, 1000]",
        ),
    ] {
        refused(&["scale", flag, value, "--out", out], error);
    }
}

/// Asserts that forage-lab `args` are refused with exit code 2 and exactly `error` as the
/// one line on stderr, writing nothing on stdout.
fn refused(args: &[&str], error: &str) {
    let (code, stdout, stderr) = forage_lab(args);
    assert_eq!(code, Some(2), "{args:?}: {stderr}");
    assert_eq!(stderr, format!("forage-lab: {error}\n"), "{args:?}");
    assert!(stdout.is_empty(), "{args:?}: {stdout}");
}

#[test]
fn bad_flags_are_refused_naming_flag_value_and_range() {
    let dir = out_dir("bad");
    let out = dir.to_str().unwrap();
    let here = scenario("here.toml");
    let many = vec!["0"; 33].join(",");
    for (args, error) in [
        (
            vec!["fig5", "--trials", "0", "--out", out],
            "--trials: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec![
                "fig5",
                "--trials",
                "1",
                "--min-objects",
                "30",
                "--max-objects",
                "20",
                "--out",
                out,
            ],
            "--min-objects: 30 is outside the allowed range [1, 20]",
        ),
        (
            vec!["fig5", "--min-objects", "0", "--out", out],
            "--min-objects: 0 is outside the allowed range [1, 24]",
        ),
        (
            vec!["fig5", "--max-objects", "1025", "--out", out],
            "--max-objects: 1025 is outside the allowed range [1, 1024]",
        ),
        (
            vec!["fig5", "--trials", "1", "--budget", "0", "--out", out],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["fig5", "--budget", "100001", "--out", out],
            "--budget: 100001 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["fig5", "--jobs", "0", "--out", out],
            "--jobs: 0 is outside the allowed range [1, 1024]",
        ),
        (
            vec!["fig5", "--jobs", "5000", "--out", out],
            "--jobs: 5000 is outside the allowed range [1, 1024]",
        ),
        (
            vec!["fig6", "--trials", "0", "--out", out],
            "--trials: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["fig7", "--trials", "10001", "--out", out],
            "--trials: 10001 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["anytime", "--budgets", "0", "--out", out],
            "--budgets: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["anytime", "--budgets", "10,200000", "--out", out],
            "--budgets: 200000 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["anytime", "--trials", "0", "--out", out],
            "--trials: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["anytime", "--small-trials", "0", "--out", out],
            "--small-trials: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["anytime", "--budget", "0", "--out", out],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["sweep", "--trials", "0", "--out", out],
            "--trials: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["sweep", "--jobs", "0", "--out", out],
            "--jobs: 0 is outside the allowed range [1, 1024]",
        ),
        (
            vec!["noise", "--sigmas=-1", "--out", out],
            "--sigmas: -1 is outside the allowed range [0, 10]",
        ),
        (
            vec!["noise", "--sigmas", "0,11", "--out", out],
            "--sigmas: 11 is outside the allowed range [0, 10]",
        ),
        (
            vec!["noise", "--sigmas", "NaN", "--out", out],
            "--sigmas: NaN is outside the allowed range [0, 10]",
        ),
        (
            vec!["noise", "--sigmas", &many, "--out", out],
            "--sigmas (number of values): 33 is outside the allowed range [1, 32]",
        ),
        (
            vec!["noise", "--misses", "1.5", "--out", out],
            "--misses: 1.5 is outside the allowed range [0, 1]",
        ),
        (
            vec!["noise", "--robot-sigmas", "11", "--out", out],
            "--robot-sigmas: 11 is outside the allowed range [0, 10]",
        ),
        (
            vec!["noise", "--roles", "-0.5", "--out", out],
            "--roles: -0.5 is outside the allowed range [0, 1]",
        ),
        (
            vec!["noise", "--combined", "0.1:2:0:0", "--out", out],
            "--combined miss: 2 is outside the allowed range [0, 1]",
        ),
        (
            vec!["noise", "--combined", "0.1:0", "--out", out],
            "--combined: `0.1:0` is not SIGMA:MISS:ROBOT_SIGMA:ROLE (four numbers)",
        ),
        (
            vec!["noise", "--consensus", "none,vote", "--out", out],
            "--consensus: `vote` is not a mode; expected one of: none, filter, leader, cbba",
        ),
        (
            vec!["noise", "--consensus", "leader,cbba,leader", "--out", out],
            "--consensus: `leader` is named twice",
        ),
        (
            vec!["noise", "--trials", "0", "--out", out],
            "--trials: 0 is outside the allowed range [1, 10000]",
        ),
        (
            vec!["noise", "--trials", "2", "--processes", "3", "--out", out],
            "--processes: 3 is outside the allowed range [0, 2]",
        ),
        (
            vec!["noise", "--budget", "0", "--processes", "1", "--out", out],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["episode", "--scenario", &here, "--team", "HeXX"],
            "--team: unknown team `HeXX`; expected one of: HoSr, HeFr, HeRe, greedy",
        ),
        (
            vec!["episode", "--scenario", &here, "--policy", "psychic"],
            "--policy: unknown policy `psychic`; expected one of: hybrid-q, greedy, cbba",
        ),
        (
            vec!["episode", "--scenario", &here, "--budget", "0"],
            "--budget: 0 is outside the allowed range [1, 100000]",
        ),
        (
            vec!["episode", "--scenario", &here, "--miss-probability", "2"],
            "--miss-probability: 2 is outside the allowed range [0, 1]",
        ),
        (
            vec!["episode", "--scenario", &here, "--noise-sigma", "1e300"],
            "--noise-sigma: 1e300 is outside the allowed range [0, 10]",
        ),
        (
            vec!["episode", "--scenario", &here, "--consensus", "vote"],
            "--consensus: `vote` is not a mode; expected one of: none, filter, leader",
        ),
        // Flags are checked before the scenario is read.
        (
            vec![
                "episode",
                "--scenario",
                "/nonexistent.toml",
                "--noise-sigma",
                "20",
            ],
            "--noise-sigma: 20 is outside the allowed range [0, 10]",
        ),
    ] {
        refused(&args, error);
    }
    assert!(!dir.exists(), "nothing ran, so --out was never created");
}

#[test]
fn experiments_check_their_scenario_before_running_or_starting_anything() {
    let dir = out_dir("bad-field");
    let out = dir.to_str().unwrap();
    let bad = dir.with_extension("toml");
    let text = std::fs::read_to_string(scenario("default.toml"))
        .unwrap()
        .replace("radius = 1.0", "radius = -2.0");
    std::fs::write(&bad, text).unwrap();
    let bad = bad.to_str().unwrap();
    for command in ["fig5", "anytime", "sweep", "noise"] {
        let mut args = vec![command, "--trials", "1", "--scenario", bad, "--out", out];
        if command == "noise" {
            // The process comparison would start real teams: the field is refused first.
            args.extend(["--processes", "1"]);
        }
        let (code, stdout, stderr) = forage_lab(&args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stdout.is_empty());
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.starts_with(&format!("forage-lab: --scenario {bad}: "))
                && stderr.contains("deposit.radius"),
            "{args:?}: {stderr}"
        );
    }
    let (code, _, stderr) = forage_lab(&["episode", "--scenario", bad]);
    let _ = std::fs::remove_file(bad);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("deposit.radius"), "{stderr}");
    assert!(!dir.exists(), "nothing ran, so --out was never created");
}
