//! The greedy baseline forages the shipped scenarios to completion in-process, on the
//! same world library the world-server runs; so do the brain and the CBBA baseline.

use protocol::validate::{validate_command, validate_sensation};
use robot_agent::policy::{Decision, Policy};
use robot_agent::registry::{by_name, PolicyOptions};
use world_server::scenario::ScenarioSpec;
use world_server::world::World;

fn run(team: usize, seed: u64) -> world_server::summary::Summary {
    run_policy("greedy", team, seed)
}

fn run_policy(policy: &str, team: usize, seed: u64) -> world_server::summary::Summary {
    let spec = scenario("default.toml").with_default_team(team).unwrap();
    run_spec(policy, spec, seed)
}

fn scenario(name: &str) -> ScenarioSpec {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name);
    ScenarioSpec::from_file(&path).unwrap()
}

/// The field of scenario file `name` with objects at `positions` and robots of these
/// capabilities at their default starts.
fn placed(name: &str, positions: Vec<[f32; 2]>, capabilities: &[&str]) -> ScenarioSpec {
    let mut spec = scenario(name);
    spec.objects.count = None;
    spec.objects.positions = Some(positions);
    spec.robots = capabilities
        .iter()
        .map(|&capability| world_server::scenario::RobotSpec {
            capability: capability.into(),
            start: None,
        })
        .collect();
    spec
}

fn run_spec(policy: &str, spec: ScenarioSpec, seed: u64) -> world_server::summary::Summary {
    run_watched(policy, spec, seed, |_| {}).0
}

/// Runs `spec` in lockstep with every robot on `policy`, handing `watch` each tick's
/// decisions (robot by robot); the summary and the brains at the end.
fn run_watched(
    policy: &str,
    spec: ScenarioSpec,
    seed: u64,
    mut watch: impl FnMut(&[Decision]),
) -> (world_server::summary::Summary, Vec<Box<dyn Policy>>) {
    let team = spec.robots.len();
    let mut world = World::new(spec.build(seed));
    let mut brains: Vec<Box<dyn Policy>> = (0..team)
        .map(|me| by_name(policy, &PolicyOptions::new(me)).unwrap())
        .collect();
    while !world.status().is_over() {
        let sensation = world.sensation();
        validate_sensation(&sensation).unwrap();
        let objects = sensation.object_count as usize;
        let decisions: Vec<Decision> = brains
            .iter_mut()
            .enumerate()
            .map(|(me, brain)| brain.decide(&sensation, me))
            .collect();
        watch(&decisions);
        let commands: Vec<_> = decisions
            .iter()
            .enumerate()
            .map(|(me, d)| Some(validate_command(&d.command, me, objects).unwrap()))
            .collect();
        world.step(&commands);
        let (free, carried, deposited) = world.object_census();
        assert_eq!(
            free + carried + deposited,
            objects,
            "no object is ever lost"
        );
    }
    (world.summary(0.0, "in-process", policy, 0), brains)
}

#[test]
fn a_greedy_team_of_three_completes_the_default_scenario() {
    for seed in [1, 2, 3] {
        let summary = run(3, seed);
        assert!(summary.completed, "seed {seed}: {}", summary.to_json());
        assert_eq!(summary.objects_deposited, summary.objects_total);
    }
}

#[test]
fn a_greedy_team_of_eight_completes_the_default_scenario() {
    let summary = run(8, 4);
    assert!(summary.completed, "{}", summary.to_json());
}

#[test]
fn in_process_episodes_are_deterministic() {
    let a = run(3, 9);
    let b = run(3, 9);
    assert_eq!(a, b);
}

#[test]
fn a_hybrid_q_team_of_three_completes_the_default_scenario() {
    for seed in [1, 2] {
        let summary = run_policy("hybrid-q", 3, seed);
        assert!(summary.completed, "seed {seed}: {}", summary.to_json());
    }
}

#[test]
fn the_papers_three_team_configurations_complete_with_the_brain() {
    // The third robot's roles stay within its capability: P2; S only; S then maybe P1.
    for (file, allowed) in [
        ("hosr.toml", vec!["P2"]),
        ("hefr.toml", vec!["S"]),
        ("here.toml", vec!["S", "P1"]),
    ] {
        let summary = run_spec("hybrid-q", scenario(file), 3);
        assert!(summary.completed, "{file}: {}", summary.to_json());
        let roles = &summary.robots[2].roles_taken;
        assert_eq!(roles[0], allowed[0], "{file}: starts in its initial role");
        assert!(
            roles.iter().all(|r| allowed.contains(&r.as_str())),
            "{file}: {roles:?}"
        );
    }
}

#[test]
fn a_goal_switch_replans_every_brain_at_the_announced_tick() {
    let spec = scenario("here.toml");
    let mut world = World::new(spec.build(5));
    let mut brains: Vec<Box<dyn Policy>> = (0..3)
        .map(|me| by_name("hybrid-q", &PolicyOptions::new(me)).unwrap())
        .collect();
    let (announce, switch_at) = (100, 110);
    let mut digests_before_switch = None;
    let mut changed_at = None;
    while !world.status().is_over() {
        let sensation = world.sensation();
        let tick = sensation.stamp.tick;
        if tick == announce {
            for brain in &mut brains {
                brain.switch_goal(protocol::team::TeamGoal::Energy, switch_at);
            }
        }
        let decisions: Vec<_> = brains
            .iter_mut()
            .enumerate()
            .map(|(me, brain)| brain.decide(&sensation, me))
            .collect();
        let digest = decisions[0].plan_digest;
        assert!(
            decisions.iter().all(|d| d.plan_digest == digest),
            "think alike at tick {tick}"
        );
        if tick == switch_at - 1 {
            digests_before_switch = Some(digest);
        }
        if tick >= switch_at && changed_at.is_none() && Some(digest) != digests_before_switch {
            changed_at = Some(tick);
        }
        let objects = sensation.object_count as usize;
        let commands: Vec<_> = decisions
            .iter()
            .enumerate()
            .map(|(me, d)| Some(validate_command(&d.command, me, objects).unwrap()))
            .collect();
        world.step(&commands);
    }
    assert_eq!(world.status(), protocol::EpisodeStatus::Completed);
    let lag = PolicyOptions::new(0).plan_lag_ticks;
    assert_eq!(
        changed_at,
        Some(switch_at + lag),
        "the energy plan is adopted after the lag"
    );
}

#[test]
fn when_two_robots_collect_one_entity_the_second_takes_what_the_first_left() {
    // One entity of three objects and nothing else: π* collects it twice (a P2 takes
    // two), and Least Workload gives the two collects to the two robots.
    // Both go for the nearest pair; the one that comes second must take the third
    // object instead of leaving it to a relearning when the plan is overdue.
    let spec = placed(
        "default.toml",
        vec![[8.5, 8.5], [8.62, 8.5], [8.56, 8.6]],
        &["P2", "P2"],
    );
    let summary = run_spec("hybrid-q", spec, 1);
    assert!(summary.completed, "{summary:?}");
    // One trip each is about 21 s; a stranded third object would wait for the overdue
    // rule (1.5 × the 21 s predicted + 10 s) and then a further trip.
    assert!(
        summary.sim_time_s < 30.0,
        "took {:.1} s of simulated time",
        summary.sim_time_s
    );
}

#[test]
fn a_pair_swept_together_goes_home_in_one_trip() {
    // Two objects 0.58 m apart, far from the deposit: NP sees two entities, just too far
    // apart for one pick (0.56 m), so π* sweeps one onto the other and the picker takes
    // both at once. A collect that started before the sweep landed took one object and
    // left the other for a second trip.
    let spec = placed(
        "even-pairs.toml",
        vec![[15.0, 15.0], [15.58, 15.0]],
        &["P2", "S"],
    );
    let summary = run_spec("hybrid-q", spec, 1);
    assert!(summary.completed, "{summary:?}");
    // There and back is about 75 s at top speed; a second trip would add as much again.
    assert!(
        summary.sim_time_s < 120.0,
        "took {:.1} s of simulated time",
        summary.sim_time_s
    );
}

/// As [`run_spec`] on the default scenario's field, with the robots' team messages
/// delivered as in-process episodes deliver them: encoded and decoded, a robot hears
/// what every other said before its turn (this tick's from robots before it, the rest
/// from the tick before). Returns the summary and each robot's bytes sent.
fn run_talking(policy: &str, team: usize, seed: u64) -> (world_server::summary::Summary, Vec<u64>) {
    use protocol::team::TeamMessage;
    use protocol::Stamp;
    let spec = scenario("default.toml").with_default_team(team).unwrap();
    let mut world = World::new(spec.build(seed));
    let mut brains: Vec<Box<dyn Policy>> = (0..team)
        .map(|me| by_name(policy, &PolicyOptions::new(me)).unwrap())
        .collect();
    let mut inboxes: Vec<Vec<TeamMessage>> = vec![Vec::new(); team];
    let mut sent = vec![0u64; team];
    let mut bytes = vec![0u64; team];
    while !world.status().is_over() {
        let sensation = world.sensation();
        let tick = sensation.stamp.tick;
        let objects = sensation.object_count as usize;
        let mut commands = Vec::new();
        for me in 0..team {
            for message in std::mem::take(&mut inboxes[me]) {
                brains[me].hear(&message);
            }
            let decision = brains[me].decide(&sensation, me);
            for body in decision.say {
                let message = TeamMessage {
                    sender: me as u32,
                    seq: sent[me],
                    stamp: Stamp {
                        tick,
                        monotonic_ns: 0,
                    },
                    body,
                };
                sent[me] += 1;
                let encoded = message.encode().unwrap();
                bytes[me] += encoded.len() as u64;
                let message = TeamMessage::decode(&encoded).unwrap();
                for (other, inbox) in inboxes.iter_mut().enumerate() {
                    if other != me {
                        inbox.push(message.clone());
                    }
                }
            }
            commands.push(Some(
                validate_command(&decision.command, me, objects).unwrap(),
            ));
        }
        world.step(&commands);
    }
    (world.summary(0.0, "in-process", policy, 0), bytes)
}

#[test]
fn a_cbba_team_of_three_completes_the_default_scenario() {
    for seed in [1, 2, 3] {
        let (summary, bytes) = run_talking("cbba", 3, seed);
        assert!(summary.completed, "seed {seed}: {}", summary.to_json());
        assert_eq!(summary.objects_deposited, summary.objects_total);
        assert!(bytes.iter().all(|&b| b > 0), "every picker bids: {bytes:?}");
        let greedy = run(3, seed);
        eprintln!(
            "seed {seed}: cbba {:.2} s, greedy {:.2} s, cbba bytes sent per robot {bytes:?}",
            summary.sim_time_s, greedy.sim_time_s
        );
    }
}

/// Runs `spec` with the brain and watches the team's plan digests tick by tick: the
/// summary, how many ticks the robots' digests disagreed, and how many more times the
/// digest changed than plans were made (every plan adopted changes it once at most; the
/// rest are collects handed over, `hybrid_q::hand_over`).
fn run_watching_digests(
    spec: ScenarioSpec,
    seed: u64,
) -> (world_server::summary::Summary, usize, usize) {
    let (mut disagreements, mut changes, mut last) = (0, 0, 0);
    let (summary, brains) = run_watched("hybrid-q", spec, seed, |decisions| {
        let digest = decisions[0].plan_digest;
        disagreements += usize::from(decisions.iter().any(|d| d.plan_digest != digest));
        changes += usize::from(digest != last);
        last = digest;
    });
    let plans = brains
        .iter()
        .map(|b| b.intent().plans_made)
        .max()
        .unwrap_or(0);
    (
        summary,
        disagreements,
        changes.saturating_sub(plans as usize),
    )
}

#[test]
fn beyond_the_papers_sizes_a_last_collect_is_handed_over_and_the_team_still_thinks_alike() {
    // 8 robots on 64 objects hand collects over at the ends of their episodes (on the
    // default field's 18 objects they do not).
    let mut handed = 0;
    for seed in 1..=4 {
        let spec = world_server::scenario::fields::scaled_field(64, 8).unwrap();
        let (summary, disagreements, hand_overs) = run_watching_digests(spec, seed);
        assert!(summary.completed, "seed {seed}: {summary:?}");
        assert_eq!(disagreements, 0, "seed {seed}: the robots' plans differed");
        handed += hand_overs;
    }
    assert!(handed > 0, "no collect was handed over in four episodes");
}
