//! In-process episodes: the world-server's lockstep loop and one robot-agent per robot,
//! over the in-memory transport.
//!
//! Nothing here re-implements the processes: the world and its rules of admission are
//! `world_server::referee::Referee`, the same the world-server runs over iceoryx2, each
//! robot is a `robot_agent::agent::Agent` with its own policy (its own brain, its own
//! perception and noise RNG), and messages travel through `protocol::transport::memory`
//! with the same validation as over iceoryx2. A lockstep run of the processes and an
//! in-process run of the same scenario and seed therefore reach the same ticks, deposits
//! and plan digests (a multi-process test checks this).
//!
//! Beyond the summary, an in-process run observes what each robot intends
//! (`Policy::intent`), for the noise study's conflict measures and the scale study's time
//! use: see [`Conduct`] (`crate::conduct`), and its course over time, `crate::course`.

use std::time::Instant;

use brain::q_learning::Budget;
use brain::sensation::NoiseModel;
use protocol::faults::{FaultyRobotLink, LinkFaults};
use protocol::recording::{Frame, Header, RecordingWriter};
use protocol::team::TeamGoal;
use protocol::transport::{memory, RobotLink, WorldLink};
use robot_agent::agent::{Agent, Turn};
use robot_agent::consensus::Consensus;
use robot_agent::hybrid_q::PlannerKind;
use robot_agent::noise_flags::NoiseFlags;
use robot_agent::policy::Intent;
use robot_agent::registry::{self, PolicyOptions};
use world_server::recording::WorldSetup;
use world_server::referee::{Pace, Referee};
use world_server::scenario::Scenario;
use world_server::summary::Summary;

use crate::conduct::ConductObserver;
pub use crate::conduct::{plan_disagreement, Conduct};
use crate::course::Interval;

/// How every robot of a team is configured: the robot-agent's flags, as values.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotConfig {
    pub policy: String,
    /// Learning budget T_b, in episodes per plan.
    pub budget: u32,
    /// The team's shared brain seed.
    pub brain_seed: u64,
    pub noise: NoiseModel,
    /// How the brains agree on a plan under noise (hybrid-q's `--consensus`).
    pub consensus: Consensus,
}

impl Default for RobotConfig {
    /// The robot-agent's defaults, so that `team.sh` and `forage-lab episode` agree.
    fn default() -> Self {
        Self {
            policy: "hybrid-q".into(),
            budget: 400,
            brain_seed: 0,
            noise: NoiseModel::default(),
            consensus: Consensus::default(),
        }
    }
}

impl RobotConfig {
    /// The policy options of robot `robot`, as robot-agent builds them from its flags.
    /// In-process, plans are computed inline: the episodes already run in parallel, and
    /// every planner adopts the same plan at the same tick.
    pub fn options(&self, robot: usize) -> PolicyOptions {
        let mut options = PolicyOptions::new(robot);
        options.planner = PlannerKind::Inline;
        options.brain.learning.budget = Budget::Episodes(self.budget);
        options.brain.learning.seed = self.brain_seed;
        options.brain.noise = self.noise;
        options.consensus = self.consensus;
        options
    }

    /// The same configuration as robot-agent flags (after `--id` and `--namespace`).
    pub fn robot_agent_args(&self) -> Vec<String> {
        [
            ("--policy", self.policy.clone()),
            ("--budget", self.budget.to_string()),
            ("--brain-seed", self.brain_seed.to_string()),
            ("--consensus", self.consensus.label().to_owned()),
        ]
        .into_iter()
        .flat_map(|(flag, value)| [flag.to_owned(), value])
        .chain(NoiseFlags::args(&self.noise))
        .collect()
    }
}

/// An episode's summary (as world-server prints it), the robots' conduct, and its course
/// over time if it was asked for ([`EpisodeOptions::timeline_every_s`]).
#[derive(Debug, Clone)]
pub struct EpisodeReport {
    pub summary: Summary,
    pub conduct: Conduct,
    pub timeline: Vec<Interval>,
}

/// Runs one episode in lockstep to its end (completion, time limit, or team lost).
pub fn run(scenario: Scenario, robots: &RobotConfig) -> Result<EpisodeReport, String> {
    run_switching_goal(scenario, robots, None)
}

/// As [`run`], with the world announcing a team goal switch from tick `from_tick` on
/// (`world-server --switch-goal TICK:GOAL`): `switch` is `(goal, from_tick)`,
/// `from_tick` at least 2.
pub fn run_switching_goal(
    scenario: Scenario,
    robots: &RobotConfig,
    switch: Option<(TeamGoal, u64)>,
) -> Result<EpisodeReport, String> {
    let options = EpisodeOptions {
        switch,
        ..EpisodeOptions::default()
    };
    run_with(scenario, robots, &options)
}

/// What an in-process episode does besides the paper's setting: what the processes'
/// flags do.
#[derive(Debug, Clone, Default)]
pub struct EpisodeOptions {
    /// `world-server --switch-goal`: `(goal, from_tick)`, `from_tick` at least 2.
    pub switch: Option<(TeamGoal, u64)>,
    /// `--link-faults` of the world and of every robot: lossy links.
    pub link_faults: LinkFaults,
    /// Replace the world by one resumed from its snapshot at this tick, as a world-server
    /// restarted with `--resume` (the robots go on as they were).
    pub resume_world_at: Option<u64>,
    /// `(robot, tick)`: the robot dies before it answers this tick, and says nothing more
    /// (a robot-agent killed, and declared dead by the world at once).
    pub kill: Option<(usize, u64)>,
    /// `forage-lab episode --timeline-every`: the episode's course in intervals of this
    /// many seconds of simulated time ([`crate::course`]).
    pub timeline_every_s: Option<f64>,
}

/// As [`run`], with `options`.
pub fn run_with(
    scenario: Scenario,
    robots: &RobotConfig,
    options: &EpisodeOptions,
) -> Result<EpisodeReport, String> {
    run_inner(scenario, robots, options, None)
}

/// The world's setup of an in-process episode.
fn world_setup(scenario: Scenario, options: &EpisodeOptions) -> WorldSetup {
    WorldSetup {
        scenario,
        pace: Pace::Lockstep,
        link_faults: options.link_faults.clone(),
        switch_goal: options.switch,
    }
}

/// The header of an in-process episode's recording: the world's setup, and the robots'
/// flags as robot-agent takes them. `command_line` is the recording program's flags.
pub fn recording_header(
    scenario: &Scenario,
    robots: &RobotConfig,
    options: &EpisodeOptions,
    command_line: Vec<String>,
) -> Result<Header, String> {
    let mut robot_args = robots.robot_agent_args();
    if !options.link_faults.is_none() {
        robot_args.extend(["--link-faults".to_owned(), options.link_faults.to_string()]);
    }
    world_setup(scenario.clone(), options)
        .header("forage-lab episode", command_line, Some(robot_args))
        .map_err(|e| format!("the recording's header: {e}"))
}

/// As [`run_with`], recording the episode to `writer` (its header written: see
/// [`recording_header`]), tick by tick.
pub fn run_recorded<W: std::io::Write>(
    scenario: Scenario,
    robots: &RobotConfig,
    options: &EpisodeOptions,
    writer: &mut RecordingWriter<W>,
) -> Result<EpisodeReport, String> {
    let mut write = |frames: Vec<Frame>| writer.write_tick(frames).map_err(|e| e.to_string());
    let report = run_inner(scenario, robots, options, Some(&mut write))?;
    writer.flush().map_err(|e| e.to_string())?;
    Ok(report)
}

/// Writes a tick's frames.
type TickWriter<'a> = &'a mut dyn FnMut(Vec<Frame>) -> Result<(), String>;

fn run_inner(
    scenario: Scenario,
    robots: &RobotConfig,
    options: &EpisodeOptions,
    mut record: Option<TickWriter<'_>>,
) -> Result<EpisodeReport, String> {
    let started = Instant::now();
    let team = scenario.robots.len();
    let tick_s = scenario.physics.tick_s as f64;
    let mut referee = world_setup(scenario, options).referee(record.is_some());
    let (mut world_link, links) = memory::bus(team);
    let mut links: Vec<FaultyRobotLink<memory::MemoryRobot>> = links
        .into_iter()
        .enumerate()
        .map(|(id, link)| FaultyRobotLink::new(link, id, options.link_faults.clone()))
        .collect();
    let mut agents: Vec<Agent> = (0..team)
        .map(|id| {
            let policy = registry::by_name(&robots.policy, &robots.options(id))
                .map_err(|e| format!("policy: {e}"))?;
            Ok(Agent::new(id, policy))
        })
        .collect::<Result<_, String>>()?;
    let mut observer = ConductObserver::new(options.timeline_every_s);
    let mut killed: Option<usize> = None;
    while !referee.status().is_over() {
        if options.resume_world_at == Some(referee.tick()) {
            let snapshot = referee.snapshot().map_err(|e| e.to_string())?;
            referee = Referee::resume(&snapshot).map_err(|e| e.to_string())?;
            if record.is_some() {
                referee.start_recording();
            }
        }
        if let Some((robot, tick)) = options.kill {
            if referee.tick() == tick && robot < team {
                referee.declare_dead(robot, "killed");
                killed = Some(robot);
            }
        }
        if let Some(message) = referee.announcement() {
            // Before the tick's sensation, as the world-server announces.
            world_link.send_team(&message).map_err(|e| e.to_string())?;
        }
        let sensation = referee.publish(0);
        world_link
            .publish_sensation(&sensation)
            .map_err(|e| e.to_string())?;
        take_turns(&mut agents, &mut links, killed)?;
        referee.record_team(world_link.team_messages().map_err(|e| e.to_string())?);
        for (robot, command) in world_link.receive_commands().map_err(|e| e.to_string())? {
            // A rejected command (an answer to another tick, say) is counted by the
            // referee by its reason, as over iceoryx2. In memory no process can pose as
            // another robot: commands carry no secret and no identity check is made.
            let _ = referee.admit(robot, &command);
        }
        observer.observe(&sensation, &intents(&agents), tick_s);
        referee.step();
        if observer.keeps_course() {
            observer.stepped(referee.world().object_census(), tick_s);
        }
        if let Some(write) = &mut record {
            write(referee.take_recorded().collect())?;
        }
    }
    // Tell the robots the episode is over, as the server does; they leave.
    world_link
        .publish_sensation(&referee.publish(0))
        .map_err(|e| e.to_string())?;
    take_turns(&mut agents, &mut links, killed)?;
    referee.record_team(world_link.team_messages().map_err(|e| e.to_string())?);
    let frames: Vec<Frame> = referee.take_recorded().collect();
    let summary = referee.finish(started.elapsed().as_secs_f64(), "in-process");
    if let Some(write) = &mut record {
        let summary_json = serde_json::to_string(&summary).map_err(|e| e.to_string())?;
        write(
            frames
                .into_iter()
                .chain([Frame::Ended { summary_json }])
                .collect(),
        )?;
    }
    let (conduct, timeline) = observer.finish();
    Ok(EpisodeReport {
        summary,
        conduct,
        timeline,
    })
}

/// Every robot's turn, but the `killed` one's.
fn take_turns<L: RobotLink>(
    agents: &mut [Agent],
    links: &mut [L],
    killed: Option<usize>,
) -> Result<(), String>
where
    L::Error: std::fmt::Display,
{
    for (agent, link) in agents.iter_mut().zip(links.iter_mut()) {
        if killed == Some(agent.id()) {
            continue;
        }
        // Without timeouts in-process, a robot only leaves when the episode is over, and
        // its policy stays for the report.
        let _turn: Turn = agent.turn(link).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn intents(agents: &[Agent]) -> Vec<Intent> {
    agents.iter().map(|a| a.policy().intent()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_agent::policy::Activity;

    #[test]
    fn robot_config_round_trips_through_robot_agent_flags() {
        let config = RobotConfig {
            noise: NoiseModel {
                position_sigma: 0.05,
                miss_probability: 0.1,
                role_misread_probability: 0.0,
                ..NoiseModel::default()
            },
            ..RobotConfig::default()
        };
        let args = config.robot_agent_args();
        let at = args.iter().position(|a| a == "--noise-sigma").unwrap();
        assert_eq!(args[at + 1], "0.05");
        assert_eq!(config.options(2).brain.noise, config.noise);
    }

    fn here(seed: u64) -> Scenario {
        let spec = world_server::scenario::ScenarioSpec::from_toml(include_str!(
            "../../scenarios/here.toml"
        ))
        .unwrap();
        spec.build(seed)
    }

    /// Every field of a summary but the wall-clock ones, the restart count and the
    /// robots' hellos: each robot says hello again to a resumed world, and that traffic
    /// is real.
    fn comparable(summary: &Summary) -> serde_json::Value {
        let mut value = serde_json::to_value(summary).unwrap();
        for field in ["wall_time_s", "world_restarts"] {
            value.as_object_mut().unwrap().remove(field);
        }
        for robot in value["team_bytes"].as_array_mut().unwrap() {
            let hello = robot["by_type"].as_object_mut().unwrap().remove("hello");
            let hello = hello.expect("every robot says hello");
            for count in ["messages", "bytes"] {
                let total = robot[count].as_u64().unwrap() - hello[count].as_u64().unwrap();
                robot[count] = total.into();
            }
        }
        value
    }

    #[test]
    fn a_world_resumed_from_its_snapshot_goes_on_exactly_as_the_uninterrupted_one() {
        let robots = RobotConfig::default();
        for (seed, tick) in [(3, 1), (5, 250), (8, 600)] {
            let uninterrupted = run(here(seed), &robots).unwrap();
            let options = EpisodeOptions {
                resume_world_at: Some(tick),
                ..EpisodeOptions::default()
            };
            let resumed = run_with(here(seed), &robots, &options).unwrap();
            assert!(uninterrupted.summary.ticks > tick, "seed {seed}");
            assert_eq!(resumed.summary.world_restarts, 1);
            assert_eq!(
                comparable(&resumed.summary),
                comparable(&uninterrupted.summary),
                "seed {seed}, resumed at tick {tick}: the same ticks, deposits, plans and end state"
            );
        }
    }

    #[test]
    fn lossy_links_repeat_and_the_team_still_completes() {
        let robots = RobotConfig::default();
        let options = EpisodeOptions {
            link_faults: LinkFaults::parse("drop=0.2,seed=4").unwrap(),
            ..EpisodeOptions::default()
        };
        let first = run_with(here(5), &robots, &options).unwrap();
        let second = run_with(here(5), &robots, &options).unwrap();
        assert!(first.summary.completed, "{:?}", first.summary.status);
        assert_eq!(comparable(&first.summary), comparable(&second.summary));
        let faults = first.summary.link_faults.as_ref().unwrap();
        assert!(faults.commands.dropped > 0, "{faults:?}");
        let clean = run(here(5), &robots).unwrap();
        assert_ne!(clean.summary.state_digest, first.summary.state_digest);
    }

    #[test]
    fn a_timeline_is_the_conducts_totals_interval_by_interval_and_changes_nothing() {
        let robots = RobotConfig::default();
        let options = EpisodeOptions {
            timeline_every_s: Some(7.0),
            ..EpisodeOptions::default()
        };
        let plain = run(here(3), &robots).unwrap();
        let timed = run_with(here(3), &robots, &options).unwrap();
        assert_eq!(comparable(&timed.summary), comparable(&plain.summary));
        assert!(plain.timeline.is_empty(), "only when asked for");
        let rows = &timed.timeline;
        let sim_time_s = timed.summary.sim_time_s;
        assert_eq!(rows.len(), (sim_time_s / 7.0).ceil() as usize);
        let last_s = rows.last().unwrap().end_s;
        assert!(
            (last_s - sim_time_s).abs() < 1e-3,
            "{last_s} against {sim_time_s}"
        );
        // Each row's mean robots over its interval add up to the episode's robot-seconds.
        let mut total = [0.0; Activity::ALL.len()];
        let mut start_s = 0.0;
        for row in rows {
            for (sum, robots) in total.iter_mut().zip(row.robots) {
                *sum += robots * (row.end_s - start_s);
            }
            start_s = row.end_s;
        }
        for (timeline, conduct) in total.iter().zip(timed.conduct.team_time_use()) {
            let close = (timeline - conduct).abs() <= 1e-6 * conduct.max(1.0);
            assert!(
                close,
                "{total:?} against {:?}",
                timed.conduct.team_time_use()
            );
        }
        let [free, carried, deposited] = rows.last().unwrap().objects;
        assert_eq!((free, carried), (0, 0), "a completed episode");
        assert_eq!(deposited, timed.summary.objects_deposited);
        let plans = timed.conduct.plans_made.iter().max().copied();
        assert_eq!(Some(rows.last().unwrap().plans_made), plans);
    }
}
