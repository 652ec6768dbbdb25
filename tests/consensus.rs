//! Think-alike under perception noise: the default consensus mode (`leader`) keeps the
//! team's plans identical where plain think-alike (`none`) does not, the next robot
//! leads when the leader dies, and the team channel's bytes are counted by type.

use brain::sensation::NoiseModel;
use forage_lab::episode::{self, plan_disagreement, EpisodeOptions, RobotConfig};
use forage_lab::fig5::{layouts, scenario_for};
use forage_lab::teams::Team;
use protocol::team::{TeamBody, TeamMessage};
use protocol::Stamp;
use robot_agent::consensus::Consensus;
use thinkalike::harness::scenario_path;
use world_server::scenario::ScenarioSpec;
use world_server::summary::{PlanRecord, Summary};

/// The share of plan events at which every robot's latest plan is the same one.
const AGREEMENT_AT_2_CM: f64 = 0.99;

fn field() -> ScenarioSpec {
    ScenarioSpec::from_file(&scenario_path("default.toml")).unwrap()
}

fn noisy(consensus: Consensus, seed: u64) -> RobotConfig {
    RobotConfig {
        brain_seed: seed,
        noise: NoiseModel {
            position_sigma: 0.02,
            ..NoiseModel::default()
        },
        consensus,
        ..RobotConfig::default()
    }
}

/// (plan events, events at which the robots disagree) over four fixed layouts.
fn agreement(consensus: Consensus) -> (usize, usize) {
    let mut totals = (0, 0);
    for layout in layouts(11, 4, (18, 18)) {
        let spec = scenario_for(&field(), Team::HeRe, &layout);
        let report = episode::run(spec.build(layout.seed), &noisy(consensus, layout.seed)).unwrap();
        assert!(report.summary.completed, "{}", report.summary.to_json());
        let (events, disagreeing) = plan_disagreement(&report.summary.plans);
        totals = (totals.0 + events, totals.1 + disagreeing);
    }
    totals
}

#[test]
fn at_2_cm_the_default_mode_keeps_plans_identical_and_plain_think_alike_does_not() {
    assert_eq!(Consensus::default(), Consensus::Leader);
    let (events, disagreeing) = agreement(Consensus::default());
    let identical = 1.0 - disagreeing as f64 / events as f64;
    assert!(
        identical >= AGREEMENT_AT_2_CM,
        "leader: {disagreeing} of {events} plan events disagree"
    );
    // The measure can fail: without consensus, 2 cm of noise splits the brains.
    let (events, disagreeing) = agreement(Consensus::None);
    let identical = 1.0 - disagreeing as f64 / events as f64;
    assert!(
        identical < AGREEMENT_AT_2_CM,
        "none: only {disagreeing} of {events} plan events disagree"
    );
}

fn killed_run(kill_tick: u64) -> Summary {
    let layout = layouts(12, 1, (18, 18))[0];
    let spec = scenario_for(&field(), Team::HeRe, &layout);
    let options = EpisodeOptions {
        kill: Some((0, kill_tick)),
        ..EpisodeOptions::default()
    };
    let robots = noisy(Consensus::Leader, layout.seed);
    episode::run_with(spec.build(layout.seed), &robots, &options)
        .unwrap()
        .summary
}

/// The live robots' plans, as if robot 0 had never spoken.
fn without_robot_0(plans: &[PlanRecord]) -> Vec<PlanRecord> {
    plans.iter().filter(|p| p.robot != 0).cloned().collect()
}

#[test]
fn when_the_leader_dies_the_next_robot_leads_and_the_team_still_agrees() {
    let warm_up = robot_agent::hybrid_q::WARM_UP_TICKS;
    // Killed before its first view (the tick it would have sent it), and right after
    // it sent its first view (the followers have it, the plan is not adopted yet).
    for kill_tick in [warm_up, warm_up + 1] {
        let summary = killed_run(kill_tick);
        assert!(
            summary.completed,
            "kill at {kill_tick}: {}",
            summary.to_json()
        );
        assert_eq!(summary.deaths.len(), 1);
        let views_of = |robot: usize| {
            summary
                .team_bytes
                .iter()
                .find(|t| t.robot == robot)
                .and_then(|t| t.by_type.get("plan_view"))
                .map_or(0, |t| t.messages)
        };
        assert!(
            views_of(1) >= 1,
            "robot 1 took the lead: {:?}",
            summary.team_bytes
        );
        assert_eq!(views_of(2), 0, "robot 2 follows");
        assert_eq!(
            views_of(0),
            u64::from(kill_tick > warm_up),
            "robot 0 sent its first view only if it lived to"
        );
        let (events, disagreeing) = plan_disagreement(&without_robot_0(&summary.plans));
        assert!(events >= 2, "robots 1 and 2 planned: {:?}", summary.plans);
        assert_eq!(disagreeing, 0, "robots 1 and 2 agree: {:?}", summary.plans);
    }
}

#[test]
fn every_message_is_counted_by_type_and_weighed_as_encoded() {
    let layout = layouts(13, 1, (18, 18))[0];
    let spec = scenario_for(&field(), Team::HeRe, &layout);
    let summary = episode::run(
        spec.build(layout.seed),
        &noisy(Consensus::Leader, layout.seed),
    )
    .unwrap()
    .summary;
    assert_eq!(summary.team_bytes.len(), 3, "{:?}", summary.team_bytes);
    for robot in &summary.team_bytes {
        let kinds = &robot.by_type;
        assert_eq!(
            kinds.values().map(|t| t.messages).sum::<u64>(),
            robot.messages
        );
        assert_eq!(kinds.values().map(|t| t.bytes).sum::<u64>(), robot.bytes);
        assert_eq!(kinds["hello"].messages, 1);
        // The hello, weighed here on its own: the robot's first message, at tick 0.
        let hello = TeamMessage {
            sender: robot.robot as u32,
            seq: 0,
            stamp: Stamp {
                tick: 0,
                monotonic_ns: protocol::clock::monotonic_ns(),
            },
            body: TeamBody::Hello {
                policy: "hybrid-q".into(),
            },
        };
        assert_eq!(kinds["hello"].bytes, hello.encode().unwrap().len() as u64);
        let digests = summary
            .plans
            .iter()
            .filter(|p| p.robot == robot.robot)
            .count();
        assert_eq!(kinds["plan_digest"].messages, digests as u64);
        // A digest message: a few bytes of header and stamp, and the 8-byte digest.
        let per_digest = kinds["plan_digest"].bytes / kinds["plan_digest"].messages;
        assert!(
            (9..=40).contains(&per_digest),
            "{per_digest} bytes per digest"
        );
        assert_eq!(
            kinds.contains_key("plan_view"),
            robot.robot == 0,
            "{kinds:?}"
        );
    }
    let leader = &summary.team_bytes[0].by_type["plan_view"];
    // Up to 18 objects at 4 bytes (fewer once some are deposited), a 3-byte bitmap, 3
    // robots at 7 bytes, the grid step and three lengths: 31 to 103 bytes, and a header
    // of sender, seq and stamp (at most 24 bytes).
    let per_view = leader.bytes / leader.messages;
    assert!((31..=103 + 24).contains(&per_view), "{leader:?}");
}
