//! Multi-process integration tests: real world-server and robot-agent processes over
//! iceoryx2, each test in its own namespace, leaving no process or shared memory behind.

use std::collections::HashSet;
use std::time::Duration;

use forage_lab::episode::{self, RobotConfig};
use protocol::messages::RobotSecret;
use protocol::team::{TeamBody, TeamGoal, TeamMessage, WORLD_SENDER};
use protocol::{Command, ObjectState, Stamp};
use thinkalike::harness::{deposited_by_robots, plan_sequences, robots, scenario_path, Team};
use thinkalike::observer::Observer;
use world_server::scenario::ScenarioSpec;

/// The start-up timeout of the tests whose robot 2 never starts (or starts late): long
/// enough for robots 0 and 1 to start and answer on a loaded 2-core machine (debug
/// binaries, other teams starting beside them), so that only robot 2 is declared dead.
const STARTUP_FOR_ROBOT_2: &str = "10";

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
    // Well-behaved robots stamp the tick they answer and carry their secret.
    let no_rejections = serde_json::json!({
        "invalid": 0, "impostor": 0, "dead_robot": 0, "stale_tick": 0, "future_tick": 0
    });
    assert_eq!(summary["rejected_commands"], no_rejections, "{summary:#}");
    assert_eq!(summary["team_messages_lost"], 0);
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
        summary["ticks_per_s"] = 0.into();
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
    let args = [
        "--team-size",
        "3",
        "--startup-timeout-s",
        STARTUP_FOR_ROBOT_2,
    ];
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
    let args = [
        "--team-size",
        "3",
        "--startup-timeout-s",
        STARTUP_FOR_ROBOT_2,
    ];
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
    assert!(
        summary["rejected_commands"]["invalid"].as_u64().unwrap() >= 2,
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

#[test]
fn an_impostor_sending_valid_commands_for_robot_k_is_rejected_and_the_real_robot_k_joins() {
    // Robot 2 is not started yet, so the world waits at tick 0 for its answer; an
    // impostor gets to robot 2's command service first, with commands valid in every
    // field and stamped with the right tick, but without robot 2's secret.
    let args = ["--team-size", "3", "--startup-timeout-s", "30"];
    let mut team = Team::start("impostor-valid", &args, &[0, 1]);
    let observer = Observer::new(&team.namespace);
    let now = observer.wait_for(Duration::from_secs(60), |_| true);
    assert_eq!(now.stamp.tick, 0, "the world waits for robot 2");
    let mut no_secret = Command::drive(2, [0.1, 0.0]);
    no_secret.stamp = Stamp {
        tick: now.stamp.tick,
        monotonic_ns: 0,
    };
    no_secret.pid = std::process::id();
    let guessed = Command {
        secret: RobotSecret([0x5a; 16]),
        ..no_secret
    };
    assert_ne!(team.robot_secret(2), guessed.secret);
    // While the impostor's publisher is still up, the launcher starts the real robot 2:
    // it gets in beside it (the impostor cannot lock it out by being first).
    let start_real = || team.start_robot(2, &[]);
    let sent =
        observer.inject_commands_and(2, &[no_secret, guessed], start_real, Duration::from_secs(2));
    assert!(sent >= 2, "the world's subscriber received the commands");
    let real_pid = team.robot_pid(2);
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_every_object_deposited_once(&summary);
    assert!(
        summary["rejected_commands"]["impostor"].as_u64().unwrap() >= 2,
        "{summary:#}"
    );
    assert!(summary["invalid_messages"].as_u64().unwrap() >= 2);
    let robot_2 = &robots(&summary)[2];
    assert_eq!(robot_2["alive"], true, "the real robot 2 was accepted");
    assert_eq!(robot_2["pid"], real_pid, "robot 2 is the launched process");
    assert_eq!(summary["deaths"], serde_json::json!([]), "{summary:#}");
    assert_clean(team);
}

#[test]
fn a_robot_stamping_u64_max_is_declared_dead_by_the_lockstep_timeout() {
    // Robot 2 is the observer: robot 2's process as far as the world can tell (it has
    // robot 2's secret), answering every tick "forever" (tick u64::MAX), which once
    // meant it was never waited on again.
    let args = ["--team-size", "3", "--lockstep-timeout-s", "2"];
    let mut team = Team::start("u64max", &args, &[0, 1]);
    let observer = Observer::new(&team.namespace);
    observer.wait_for(Duration::from_secs(60), |_| true);
    let mut forever = Command::drive(2, [0.2, 0.0]);
    forever.stamp = Stamp {
        tick: u64::MAX,
        monotonic_ns: 0,
    };
    forever.secret = team.robot_secret(2);
    let sent = observer.inject_commands(2, &[forever; 4], Duration::from_millis(200));
    assert!(sent >= 4);
    observer.wait_for(Duration::from_secs(60), |s| s.robots[2].alive == 0);
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "the rest complete: {summary:#}");
    assert_every_object_deposited_once(&summary);
    assert_eq!(robots(&summary)[2]["alive"], false);
    let death = &summary["deaths"][0];
    assert_eq!(death["robot"], 2, "{summary:#}");
    let reason = death["reason"].as_str().unwrap();
    assert!(reason.contains("stopped answering"), "{reason}");
    let rejected = &summary["rejected_commands"];
    assert!(
        rejected["future_tick"].as_u64().unwrap() >= 1,
        "{summary:#}"
    );
    assert_eq!(rejected["impostor"], 0, "it carried robot 2's secret");
    assert!(
        robots(&summary)[2]["pid"].is_null(),
        "no command was accepted"
    );
    assert_clean(team);
}

#[test]
fn the_world_switches_the_whole_team_s_goal_at_the_announced_tick() {
    let (from_tick, seed) = (110, 5);
    let path = scenario_path("here.toml");
    let switch = format!("{from_tick}:energy");
    let world = [
        "--scenario",
        path.to_str().unwrap(),
        "--seed",
        "5",
        "--expect-robots",
        "3",
        "--switch-goal",
        &switch,
    ];
    let mut team = Team::start("setgoal", &world, &[0, 1, 2]);
    // Meanwhile, a goal switch whose tick is long past (posing as the world, as any
    // process can on the team channel): the world counts it, the robots ignore it.
    let observer = Observer::new(&team.namespace);
    let later = observer.wait_for(Duration::from_secs(120), |s| s.stamp.tick >= 30);
    let past = TeamMessage {
        sender: WORLD_SENDER,
        seq: 0,
        stamp: Stamp {
            tick: later.stamp.tick,
            monotonic_ns: 0,
        },
        body: TeamBody::SetGoal {
            goal: TeamGoal::Time,
            from_tick: 5,
        },
    };
    assert_eq!(observer.inject_team(&[past], Duration::from_millis(200)), 1);
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    let exits = team.wait_all_robots();
    assert!(
        exits.iter().all(|s| s.is_some_and(|s| s.success())),
        "robots exit 0: {exits:?}"
    );
    assert_clean(team);

    assert_eq!(
        summary["rejected_team_messages"]["past_from_tick"], 1,
        "{summary:#}"
    );
    assert_eq!(summary["team_messages_lost"], 0);
    // here.toml: tick_s = 0.05, as the world reads it (f32).
    let lead = (world_server::referee::ANNOUNCE_LEAD_S / 0.05f32 as f64).ceil() as u64;
    assert_eq!(
        summary["goal_switches"],
        serde_json::json!([
            {"goal": "energy", "from_tick": from_tick, "heard_tick": from_tick - lead}
        ]),
        "announced ahead, heard in time: {summary:#}"
    );
    // Every robot relearned at from_tick and adopted the same new plan after the lag.
    let adopted = from_tick + RobotConfig::default().options(0).plan_lag_ticks;
    let plans = plan_sequences(&summary);
    let at_switch: Vec<Option<&str>> = plans
        .iter()
        .map(|p| {
            p.iter()
                .find(|d| d.ends_with(&format!("@{adopted}")))
                .map(String::as_str)
        })
        .collect();
    assert!(
        at_switch.iter().all(|d| d.is_some() && *d == at_switch[0]),
        "every robot's new plan at tick {adopted}: {plans:?}"
    );
    // The same episode in-process, with and without the switch: the processes made
    // exactly the switched plans, and without the switch no plan comes at that tick.
    let spec = ScenarioSpec::from_file(&path).unwrap();
    let robots_config = RobotConfig::default();
    let switched = episode::run_switching_goal(
        spec.build(seed),
        &robots_config,
        Some((TeamGoal::Energy, from_tick)),
    )
    .unwrap();
    let switched = serde_json::to_value(&switched.summary).unwrap();
    assert_eq!(summary["plans"], switched["plans"]);
    assert_eq!(summary["goal_switches"], switched["goal_switches"]);
    let unswitched = episode::run(spec.build(seed), &robots_config).unwrap();
    assert!(
        unswitched.summary.plans.iter().all(|p| p.tick != adopted),
        "the switch made the plans at tick {adopted}"
    );
}

#[test]
fn team_messages_lost_to_a_full_channel_are_counted() {
    let world = ["--team-size", "3", "--seed", "2"];
    let mut team = Team::start_with("overflow", &world, &[0, 1, 2], &["--policy", "greedy"]);
    let observer = Observer::new(&team.namespace);
    let now = observer.wait_for(Duration::from_secs(120), |s| s.stamp.tick >= 20);
    // With the world stopped nothing drains its team subscriber: a burst larger than its
    // buffer overwrites the oldest messages, as a slow world would see them overwritten.
    team.signal_world(libc::SIGSTOP);
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while !team.world_is_stopped() {
        assert!(
            std::time::Instant::now() < deadline,
            "the world did not stop"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let (sender, burst) = (31u32, 300u64);
    let messages: Vec<TeamMessage> = (0..burst)
        .map(|seq| TeamMessage {
            sender,
            seq,
            stamp: now.stamp,
            body: TeamBody::PlanDigest { digest: seq },
        })
        .collect();
    let resume = || team.signal_world(libc::SIGCONT);
    let sent = observer.inject_team_and(&messages, resume, Duration::from_secs(2));
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_clean(team);
    assert_eq!(sent as u64, burst, "every message reached a subscriber");
    let received = summary["plans"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["robot"] == sender)
        .count() as u64;
    let buffer = (protocol::limits::MAX_ROBOTS * 2) as u64;
    let lost = summary["team_messages_lost"].as_u64().unwrap();
    assert!(
        received <= buffer,
        "{received} kept of a buffer of {buffer}"
    );
    assert!(
        lost >= burst - buffer,
        "{lost} counted lost of {burst} sent, {received} received: {}",
        summary["rejected_team_messages"]
    );
    assert!(
        received + lost >= burst,
        "{received} received + {lost} lost"
    );
}

#[test]
fn a_late_joiner_is_declared_dead_then_rejoins() {
    let args = [
        "--team-size",
        "3",
        "--startup-timeout-s",
        STARTUP_FOR_ROBOT_2,
        "--realtime",
        "--speedup",
        "10",
    ];
    let mut team = Team::start("latejoin", &args, &[0, 1]);
    let observer = Observer::new(&team.namespace);
    // Robot 2 never started: it is declared dead after the start-up timeout...
    observer.wait_for(Duration::from_secs(120), |s| {
        s.robots[2].alive == 0 && s.stamp.tick > 0
    });
    // ...and starts now: it asks to rejoin, and every robot sees it back one incarnation on.
    team.start_robot(2, &[]);
    observer.wait_for(Duration::from_secs(120), |s| {
        s.robots[2].incarnation == 1 || s.status().is_over()
    });
    drop(observer);
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    assert_every_object_deposited_once(&summary);
    let of_robot_2 = |list: &str| {
        summary[list]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["robot"] == 2)
            .cloned()
            .collect::<Vec<_>>()
    };
    let died = of_robot_2("deaths");
    assert!(
        died[0]["reason"]
            .as_str()
            .unwrap()
            .contains("never started"),
        "{summary:#}"
    );
    assert_eq!(of_robot_2("rejoins").len(), 1, "{summary:#}");
    assert_clean(team);
}
