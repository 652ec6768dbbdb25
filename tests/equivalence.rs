//! The experiments run the processes' code: a lockstep team of real processes and
//! `forage_lab::episode` (in-process, over the in-memory transport) reach the same
//! completion tick, deposits, end state and plan digests for the same scenario and seed,
//! with and without perception noise.

use brain::sensation::NoiseModel;
use forage_lab::episode::{self, RobotConfig};
use serde_json::Value;
use thinkalike::harness::{scenario_path, Team};
use world_server::scenario::ScenarioSpec;

fn in_process(scenario: &str, seed: u64, robots: &RobotConfig) -> Value {
    let spec = ScenarioSpec::from_file(&scenario_path(scenario)).unwrap();
    let report = episode::run(spec.build(seed), robots).unwrap();
    serde_json::to_value(&report.summary).unwrap()
}

fn processes(test: &str, scenario: &str, seed: u64, robots: &RobotConfig) -> Value {
    let path = scenario_path(scenario);
    let seed = seed.to_string();
    let world = [
        "--scenario",
        path.to_str().unwrap(),
        "--seed",
        &seed,
        "--expect-robots",
        "3",
    ];
    let args = robots.robot_agent_args();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut team = Team::start_with(test, &world, &[0, 1, 2], &args);
    let (status, summary) = team.wait_summary();
    assert!(
        status.success(),
        "world-server exit {status:?}: {summary:#}"
    );
    let exits = team.wait_all_robots();
    assert!(
        exits.iter().all(|s| s.is_some_and(|s| s.success())),
        "robots exit 0: {exits:?}"
    );
    let leftovers = team.shutdown();
    assert!(
        leftovers.is_empty(),
        "leftover shared memory: {leftovers:?}"
    );
    summary
}

fn assert_same_episode(a: &Value, b: &Value) {
    for field in [
        "completed",
        "ticks",
        "objects_deposited",
        "state_digest",
        "plans",
        "refused_actions",
        // Both drive one referee: the same messages are admitted, dropped and lost.
        "invalid_messages",
        "rejected_commands",
        "rejected_team_messages",
        "team_messages_lost",
        "goal_switches",
        // Every message the robots said, counted and weighed the same way.
        "team_bytes",
    ] {
        assert_eq!(
            a[field], b[field],
            "{field} differs:\nin-process {a:#}\nprocesses {b:#}"
        );
    }
    let per_robot = |s: &Value| -> Vec<Value> {
        s["robots"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["objects_deposited"].clone())
            .collect()
    };
    assert_eq!(per_robot(a), per_robot(b));
    assert_eq!(a["clock"], "in-process");
    assert_eq!(b["clock"], "lockstep");
}

#[test]
fn a_process_team_and_an_in_process_episode_agree_without_noise() {
    let robots = RobotConfig::default();
    let a = in_process("here.toml", 5, &robots);
    assert_eq!(a["completed"], true, "{a:#}");
    let b = processes("equal-clean", "here.toml", 5, &robots);
    assert_same_episode(&a, &b);
}

#[test]
fn a_process_team_and_an_in_process_episode_agree_under_perception_noise() {
    let robots = RobotConfig {
        brain_seed: 3,
        noise: NoiseModel {
            position_sigma: 0.02,
            miss_probability: 0.02,
            role_misread_probability: 0.0,
            ..NoiseModel::default()
        },
        ..RobotConfig::default()
    };
    let a = in_process("here.toml", 2, &robots);
    let b = processes("equal-noisy", "here.toml", 2, &robots);
    assert_same_episode(&a, &b);
}
