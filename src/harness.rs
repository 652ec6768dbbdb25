//! A harness that runs real teams: one world-server and N robot-agent processes, each
//! test in its own namespace, started by `forage_lab::launcher`. Every child is ended by
//! pid when the harness drops, and the namespace's shared-memory files are checked and
//! removed.

use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use forage_lab::launcher::{self, Binaries, Output};
use protocol::Namespace;
use serde_json::Value;

/// Generous wall-clock bounds: the machine may be loaded by parallel tests.
pub const EPISODE_DEADLINE: Duration = Duration::from_secs(240);

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// A namespace no other test (or run) uses.
pub fn unique_namespace(test: &str) -> String {
    let n = NEXT.fetch_add(1, Ordering::SeqCst);
    let short: String = test
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(16)
        .collect();
    format!("t{}-{n}-{short}", std::process::id())
}

/// The workspace's binaries, next to this test executable.
pub fn binaries() -> Binaries {
    Binaries::find().unwrap_or_else(|e| {
        panic!("{e}: run the tests with `cargo test --workspace`, which builds them")
    })
}

pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

/// A team of real processes in one namespace.
pub struct Team {
    pub namespace: String,
    processes: launcher::Team,
    /// Where the world-server writes its summary (removed when the team is dropped).
    summary_file: PathBuf,
    world_exit: Option<ExitStatus>,
}

impl Team {
    /// Starts the world-server with `world_args` and the robots whose ids are in `robots`,
    /// with their default policy.
    pub fn start(test: &str, world_args: &[&str], robots: &[usize]) -> Self {
        Self::start_with(test, world_args, robots, &[])
    }

    /// Like `start`, with `robot_args` for every robot-agent.
    pub fn start_with(
        test: &str,
        world_args: &[&str],
        robots: &[usize],
        robot_args: &[&str],
    ) -> Self {
        let namespace = unique_namespace(test);
        let ns = Namespace::new(&namespace).expect("a valid namespace");
        let mut processes = launcher::Team::new(binaries(), ns, Output::Inherit);
        let summary_file = std::env::temp_dir().join(format!("{namespace}-summary.json"));
        let summary_arg = summary_file.to_string_lossy().into_owned();
        let mut args = world_args.to_vec();
        args.extend(["--summary-file", &summary_arg]);
        processes.start_world(&args).expect("spawn world-server");
        let mut team = Self {
            namespace,
            processes,
            summary_file,
            world_exit: None,
        };
        for &id in robots {
            team.start_robot(id, robot_args);
        }
        team
    }

    pub fn start_robot(&mut self, id: usize, extra: &[&str]) {
        self.processes
            .start_robot(id, extra)
            .expect("spawn robot-agent");
    }

    /// Starts robot `id` again once its process has exited (it was killed, say).
    pub fn respawn_robot(&mut self, id: usize, extra: &[&str]) {
        self.wait_robot(id, Duration::from_secs(10));
        self.processes
            .respawn_robot(id, extra)
            .expect("respawn robot-agent");
    }

    /// The secret the launcher handed (or would hand) robot `id`'s process: a test that
    /// poses as the real robot `id` stamps it into its commands.
    pub fn robot_secret(&self, id: usize) -> protocol::messages::RobotSecret {
        self.processes
            .robot_secret(id)
            .expect("a robot id within the protocol's limit")
    }

    pub fn robot_pid(&self, id: usize) -> u32 {
        self.processes.robot(id).expect("robot started").id()
    }

    pub fn signal_robot(&mut self, id: usize, signal: i32) {
        let pid = self.robot_pid(id);
        self.processes
            .signal_robot(id, signal)
            .unwrap_or_else(|e| panic!("kill({pid}, {signal}): {e}"));
    }

    /// Sends `signal` to the world-server by pid.
    pub fn signal_world(&mut self, signal: i32) {
        self.processes
            .signal_world(signal)
            .unwrap_or_else(|e| panic!("signal {signal} to the world-server: {e}"));
    }

    /// Whether the world-server is stopped (SIGSTOP has taken effect): its state in
    /// `/proc/PID/stat` is `T`.
    pub fn world_is_stopped(&self) -> bool {
        let Some(pid) = self.processes.world_pid() else {
            return false;
        };
        std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .ok()
            .and_then(|stat| {
                // pid (comm) STATE …: the state follows the last ')'.
                let after = stat.rsplit_once(')')?.1;
                after.split_whitespace().next().map(|s| s == "T")
            })
            .unwrap_or(false)
    }

    /// Waits for the world-server to end and returns its exit status and JSON summary.
    pub fn wait_summary(&mut self) -> (ExitStatus, Value) {
        assert!(self.world_exit.is_none(), "world running");
        let status = self
            .processes
            .wait_world(EPISODE_DEADLINE)
            .expect("wait world-server")
            .unwrap_or_else(|| panic!("world-server did not finish within {EPISODE_DEADLINE:?}"));
        self.world_exit = Some(status);
        let text = std::fs::read_to_string(&self.summary_file)
            .unwrap_or_else(|e| panic!("no summary at {}: {e}", self.summary_file.display()));
        let summary: Value = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("summary is not JSON ({e}): {text}"));
        (status, summary)
    }

    /// Waits for robot `id` to exit by itself, within `timeout`.
    pub fn wait_robot(&mut self, id: usize, timeout: Duration) -> Option<ExitStatus> {
        self.processes.wait_robot(id, timeout).expect("wait robot")
    }

    /// Waits for every robot to exit by itself; returns their statuses (None: killed by us).
    pub fn wait_all_robots(&mut self) -> Vec<Option<ExitStatus>> {
        (0..self.processes.robot_slots())
            .map(|id| self.wait_robot(id, Duration::from_secs(30)))
            .collect()
    }

    /// Ends every child, then returns the namespace's leftover iceoryx2 files, except the
    /// per-domain management segment that iceoryx2 keeps by design (removed here).
    pub fn shutdown(mut self) -> Vec<PathBuf> {
        // Once the episode is over, robots leave by themselves, removing their own shared
        // memory. Give them the time to, rather than ending them mid-way.
        let grace = if self.world_exit.is_some() {
            Duration::from_secs(10)
        } else {
            Duration::ZERO
        };
        self.processes.end(grace);
        let namespace = self.processes.namespace();
        let leftovers = protocol::ipc::namespace_files(namespace);
        protocol::ipc::remove_namespace_files(namespace).expect("remove the namespace's files");
        leftovers
            .into_iter()
            .filter(|p| !p.to_string_lossy().ends_with(".global_mgmt"))
            .collect()
    }
}

pub fn robots(summary: &Value) -> &Vec<Value> {
    summary["robots"].as_array().expect("robots array")
}

pub fn deposited_by_robots(summary: &Value) -> u64 {
    robots(summary)
        .iter()
        .map(|r| r["objects_deposited"].as_u64().unwrap())
        .sum()
}

/// Each robot's announced plan digests, in order.
pub fn plan_sequences(summary: &Value) -> Vec<Vec<String>> {
    let mut sequences = vec![Vec::new(); robots(summary).len()];
    for record in summary["plans"].as_array().expect("plans array") {
        let robot = record["robot"].as_u64().unwrap() as usize;
        let digest = record["digest"].as_str().unwrap();
        let tick = record["tick"].as_u64().unwrap();
        sequences[robot].push(format!("{digest}@{tick}"));
    }
    sequences
}

impl Drop for Team {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.summary_file);
    }
}
