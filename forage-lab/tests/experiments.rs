//! The experiment commands end to end, with small trial counts: every file they promise
//! is written, the CSV has the promised columns, and bad flags are refused by name.

use std::path::{Path, PathBuf};

mod common;

use common::forage_lab;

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
            "noise_miss_conduct.svg",
            "noise.md",
        ],
    );
    let csv = std::fs::read_to_string(dir.join("noise.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3);
    let clean = csv.lines().find(|l| l.starts_with("sigma,0,")).unwrap();
    let disagreement: f64 = clean.split(',').nth(5).unwrap().parse().unwrap();
    assert_eq!(
        disagreement, 0.0,
        "zero noise: the robots never disagree: {clean}"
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
fn bad_flags_are_refused_by_name() {
    let dir = out_dir("bad");
    let out = dir.to_str().unwrap();
    for (args, flag) in [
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
            "--min-objects",
        ),
        (
            vec!["fig5", "--trials", "1", "--budget", "0", "--out", out],
            "--budget",
        ),
        (vec!["noise", "--sigmas=-1", "--out", out], "--sigmas"),
        (vec!["noise", "--misses", "1.5", "--out", out], "--misses"),
        (vec!["anytime", "--budgets", "0", "--out", out], "--budgets"),
        (vec!["fig5", "--jobs", "0", "--out", out], "--jobs"),
        (vec!["sweep", "--trials", "0", "--out", out], "--trials"),
    ] {
        let (code, _, stderr) = forage_lab(&args);
        assert_eq!(code, Some(2), "{args:?}");
        assert!(stderr.contains(flag), "{args:?}: {stderr}");
    }
    let (code, _, stderr) = forage_lab(&[
        "episode",
        "--scenario",
        &scenario("here.toml"),
        "--team",
        "HeXX",
    ]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--team"), "{stderr}");
}
