//! Multi-process integration tests: real world-server and robot-agent processes over
//! iceoryx2, each test in its own namespace, leaving no process or shared memory behind.

use std::collections::HashSet;
use std::time::Duration;

use protocol::ObjectState;
use thinkalike::harness::{deposited_by_robots, plan_sequences, robots, Team};
use thinkalike::observer::Observer;

fn assert_clean(team: Team) {
    let leftovers = team.shutdown();
    assert!(
        leftovers.is_empty(),
        "leftover shared memory: {leftovers:?}"
    );
}

fn assert_every_object_deposited_once(summary: &serde_json::Value) {
    let total = summary["objects_total"].as_u64().unwrap();
    assert_eq!(
        summary["objects_deposited"].as_u64(),
        Some(total),
        "{summary:#}"
    );
    assert_eq!(
        deposited_by_robots(summary),
        total,
        "each object counted once: {summary:#}"
    );
}

#[test]
fn a_team_of_three_completes_the_default_scenario_as_separate_processes() {
    let mut team = Team::start("three", &["--team-size", "3"], &[0, 1, 2]);
    let (status, summary) = team.wait_summary();
    assert!(
        status.success(),
        "world-server exit {status:?}: {summary:#}"
    );
    assert_eq!(summary["completed"], true);
    assert_every_object_deposited_once(&summary);
    let pids: HashSet<u64> = robots(&summary)
        .iter()
        .map(|r| r["pid"].as_u64().expect("every robot reported its pid"))
        .collect();
    assert_eq!(pids.len(), 3, "one process per robot: {summary:#}");
    assert!(!pids.contains(&(std::process::id() as u64)));
    assert_eq!(
        summary["policy"], "hybrid-q",
        "the brain is the default policy"
    );
    assert_eq!(summary["invalid_messages"], 0);
    let plans = plan_sequences(&summary);
    assert!(plans[0].len() >= 2, "a first plan at least: {plans:?}");
    assert!(
        plans.iter().all(|p| p == &plans[0]),
        "zero noise: every robot made the same plans at the same ticks: {plans:?}"
    );
    let exits = team.wait_all_robots();
    assert!(
        exits.iter().all(|s| s.is_some_and(|s| s.success())),
        "robots exit 0: {exits:?}"
    );
    assert_clean(team);
}

#[test]
fn two_lockstep_runs_with_the_same_seed_give_the_same_episode() {
    let run = |label: &str| {
        let mut team = Team::start(label, &["--team-size", "3", "--seed", "21"], &[0, 1, 2]);
        let (status, mut summary) = team.wait_summary();
        assert!(status.success(), "{summary:#}");
        assert_clean(team);
        summary["wall_time_s"] = 0.into();
        for robot in summary["robots"].as_array_mut().unwrap() {
            robot["pid"] = 0.into();
        }
        summary
    };
    let first = run("det-a");
    let second = run("det-b");
    assert_eq!(
        first, second,
        "same ticks, deposits, final positions and state digest"
    );
    assert!(first["ticks"].as_u64().unwrap() > 100);
}

#[test]
fn a_robot_killed_while_carrying_drops_its_objects_and_the_rest_complete() {
    let mut team = Team::start("kill9", &["--team-size", "3", "--seed", "5"], &[0, 1, 2]);
    let observer = Observer::new(&team.namespace);
    let victim = 1;
    let moment = observer.wait_for(Duration::from_secs(120), |s| {
        s.stamp.tick > 200 && s.robots[victim].carrying > 0 && s.robots[victim].busy_s == 0.0
    });
    let carried: Vec<usize> = (0..moment.object_count as usize)
        .filter(|&o| {
            moment.objects[o].state == ObjectState::Carried as u8
                && moment.objects[o].carrier as usize == victim
        })
        .collect();
    assert!(!carried.is_empty());
    team.signal_robot(victim, libc::SIGKILL);
    let seen_dead = observer.wait_for(Duration::from_secs(120), |s| s.robots[victim].alive == 0);
    drop(observer);
    // What it carried fell: free, or already taken on by a live robot, or deposited.
    for &o in &carried {
        let object = &seen_dead.objects[o];
        let held_by_the_dead =
            object.state == ObjectState::Carried as u8 && object.carrier as usize == victim;
        assert!(
            !held_by_the_dead,
            "object {o} still rides with the dead robot"
        );
    }
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "the rest complete: {summary:#}");
    assert_every_object_deposited_once(&summary);
    let dead = &robots(&summary)[victim];
    assert_eq!(dead["alive"], false);
    let death = &summary["deaths"][0];
    assert_eq!(death["robot"], victim);
    assert!(
        death["reason"].as_str().unwrap().contains("process died"),
        "{death}"
    );
    // The summary's death tick lies between the kill and the first sensation showing it.
    let tick = death["tick"].as_u64().unwrap();
    assert!(
        (moment.stamp.tick..=seen_dead.stamp.tick).contains(&tick),
        "death at tick {tick}: killed after {}, seen dead at {}",
        moment.stamp.tick,
        seen_dead.stamp.tick
    );
    assert_clean(team);
}

#[test]
fn a_robot_that_never_starts_is_declared_dead_after_the_startup_timeout() {
    let args = ["--team-size", "3", "--startup-timeout-s", "3"];
    let mut team = Team::start("never", &args, &[0, 1]);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_every_object_deposited_once(&summary);
    let missing = &robots(&summary)[2];
    assert_eq!(missing["alive"], false);
    assert!(missing["pid"].is_null());
    let reason = summary["deaths"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("never started"), "{reason}");
    assert_clean(team);
}

#[test]
fn a_robot_that_stops_answering_is_declared_dead_after_the_lockstep_timeout() {
    let args = ["--team-size", "3", "--lockstep-timeout-s", "2"];
    let mut team = Team::start("sigstop", &args, &[0, 1, 2]);
    let observer = Observer::new(&team.namespace);
    observer.wait_for(Duration::from_secs(120), |s| s.stamp.tick > 100);
    team.signal_robot(0, libc::SIGSTOP);
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_every_object_deposited_once(&summary);
    assert_eq!(robots(&summary)[0]["alive"], false);
    let reason = summary["deaths"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("stopped answering"), "{reason}");
    // Resumed, the robot sees that it was declared dead, and leaves by itself.
    team.signal_robot(0, libc::SIGCONT);
    let exit = team
        .wait_robot(0, Duration::from_secs(60))
        .expect("the resumed robot exits");
    assert_eq!(exit.code(), Some(4));
    assert_clean(team);
}

#[test]
fn a_greedy_team_completes_in_realtime() {
    let args = ["--team-size", "3", "--realtime", "--speedup", "25"];
    let mut team = Team::start_with("realtime", &args, &[0, 1, 2], &["--policy", "greedy"]);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_eq!(summary["clock"], "realtime");
    assert_eq!(summary["policy"], "greedy");
    assert_every_object_deposited_once(&summary);
    assert_clean(team);
}

#[test]
fn invalid_and_misaddressed_commands_are_dropped_and_counted() {
    // Robot 2 never starts; meanwhile an impostor uses its command service.
    let args = ["--team-size", "3", "--startup-timeout-s", "3"];
    let mut team = Team::start("impostor", &args, &[0, 1]);
    let observer = Observer::new(&team.namespace);
    observer.wait_for(Duration::from_secs(60), |_| true); // the world is up
    let wrong_robot = protocol::Command::drive(1, [0.1, 0.0]);
    let not_a_number = protocol::Command::drive(2, [f32::NAN, 0.0]);
    let linger = Duration::from_millis(500);
    let sent = observer.inject_commands(2, &[wrong_robot, not_a_number], linger);
    assert!(
        sent >= 2,
        "the world's subscriber received the injected commands"
    );
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert!(
        summary["invalid_messages"].as_u64().unwrap() >= 2,
        "{summary:#}"
    );
    assert_eq!(
        robots(&summary)[2]["alive"],
        false,
        "the impostor did not start robot 2"
    );
    assert_every_object_deposited_once(&summary);
    assert_clean(team);
}
