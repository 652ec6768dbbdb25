//! The same episode as real processes: one world-server and one robot-agent per robot,
//! in lockstep over iceoryx2, in a namespace of their own (what `team.sh` does).
//!
//! The binaries are taken from the directory of the running forage-lab (build them with
//! `cargo build --release`, which builds every binary of the workspace). A binary older
//! than the sources it is built from is refused: it would run other code than the
//! in-process episode it is compared with. The team is started by [`crate::launcher`]:
//! every child is ended by pid, and the namespace's shared-memory files are removed,
//! whatever happens.

use std::path::PathBuf;
use std::time::Duration;

use protocol::Namespace;
use world_server::scenario::ScenarioSpec;
use world_server::summary::Summary;

use crate::episode::RobotConfig;
use crate::launcher::{Binaries, Output, Team};

/// How long a process episode may take before it is abandoned.
const EPISODE_TIMEOUT: Duration = Duration::from_secs(600);

/// How long robots have to leave by themselves once the world-server is done.
const ROBOTS_LEAVE: Duration = Duration::from_secs(2);

/// Whether the process binaries are there and built from the current sources.
pub fn check_binaries() -> Result<(), String> {
    binaries().map(|_| ())
}

/// The world-server and robot-agent binaries next to this executable, if fresh.
fn binaries() -> Result<Binaries, String> {
    let binaries = Binaries::find().map_err(|e| format!("{e} (run `cargo build --release`)"))?;
    binaries.check_fresh()?;
    Ok(binaries)
}

/// Scratch files removed when dropped.
struct Scratch(Vec<PathBuf>);

impl Drop for Scratch {
    fn drop(&mut self) {
        for file in &self.0 {
            let _ = std::fs::remove_file(file);
        }
    }
}

/// Flags added to the processes' own: the world-server's and every robot-agent's.
#[derive(Debug, Clone, Default)]
pub struct ExtraFlags {
    pub world: Vec<std::ffi::OsString>,
    pub robot: Vec<std::ffi::OsString>,
}

/// Runs the episode of `spec` and `seed` as processes and returns world-server's summary.
pub fn run(
    spec: &ScenarioSpec,
    seed: u64,
    robots: &RobotConfig,
    tag: &str,
) -> Result<Summary, String> {
    run_with(spec, seed, robots, tag, &ExtraFlags::default())
}

/// As [`run`], with `extra` flags for the processes (`--profile`, `--realtime`, …).
pub fn run_with(
    spec: &ScenarioSpec,
    seed: u64,
    robots: &RobotConfig,
    tag: &str,
    extra: &ExtraFlags,
) -> Result<Summary, String> {
    let binaries = binaries()?;
    let namespace = format!("lab-{}-{tag}", std::process::id());
    let namespace = Namespace::new(&namespace).map_err(|e| format!("{e}"))?;
    let scratch = std::env::temp_dir();
    let scenario_file = scratch.join(format!("{namespace}.toml"));
    let summary_file = scratch.join(format!("{namespace}.json"));
    let text = toml::to_string(spec).map_err(|e| format!("cannot write the scenario: {e}"))?;
    let _scratch = Scratch(vec![scenario_file.clone(), summary_file.clone()]);
    crate::output::write(&scenario_file, &text)?;
    let mut team = Team::new(binaries, namespace, Output::Quiet);
    let seed = seed.to_string();
    let expect_robots = spec.robots.len().to_string();
    team.start_world(
        &[
            "--scenario".as_ref(),
            scenario_file.as_os_str(),
            "--seed".as_ref(),
            seed.as_ref(),
            "--expect-robots".as_ref(),
            expect_robots.as_ref(),
            "--summary-file".as_ref(),
            summary_file.as_os_str(),
        ]
        .into_iter()
        .chain(extra.world.iter().map(|f| f.as_ref()))
        .collect::<Vec<&std::ffi::OsStr>>(),
    )?;
    let mut robot_args: Vec<std::ffi::OsString> = robots
        .robot_agent_args()
        .into_iter()
        .map(Into::into)
        .collect();
    robot_args.extend(extra.robot.iter().cloned());
    for id in 0..spec.robots.len() {
        team.start_robot(id, &robot_args)?;
    }
    match team.wait_world(EPISODE_TIMEOUT) {
        Ok(Some(_)) => {}
        Ok(None) => return Err(format!("the process episode took over {EPISODE_TIMEOUT:?}")),
        Err(e) => return Err(format!("waiting for world-server: {e}")),
    }
    team.end(ROBOTS_LEAVE);
    let text = crate::read_input(&summary_file)?;
    serde_json::from_str(&text).map_err(|e| format!("world-server's summary: {e}"))
}
