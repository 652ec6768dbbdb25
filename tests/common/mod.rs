//! A harness that runs real teams: one world-server and N robot-agent processes, each
//! test in its own namespace. Every child is ended by pid when the harness drops, and
//! the namespace's shared-memory files are checked and removed.

#![allow(dead_code)] // each test file uses a different part of the harness

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Generous wall-clock bounds: the machine may be loaded by parallel tests.
pub const EPISODE_DEADLINE: Duration = Duration::from_secs(240);

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// A command whose process is killed if this test process dies first, so that even an
/// aborted test run leaves no orphans.
fn child_command(program: PathBuf) -> Command {
    let mut command = Command::new(program);
    // SAFETY: prctl is async-signal-safe and touches only the child being spawned.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    command
}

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

/// The directory holding the workspace's binaries (next to this test executable).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(Path::parent)
        .expect("target profile dir")
        .to_path_buf()
}

pub fn binary(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.exists(),
        "{} is missing: run the tests with `cargo test --workspace`, which builds it",
        path.display()
    );
    path
}

pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

/// A team of real processes in one namespace.
pub struct Team {
    pub namespace: String,
    world: Option<Child>,
    robots: Vec<Option<Child>>,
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
        let world = child_command(binary("world-server"))
            .args(["--namespace", &namespace])
            .args(world_args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn world-server");
        let max = robots.iter().max().map_or(0, |m| m + 1);
        let mut team = Self {
            namespace,
            world: Some(world),
            robots: (0..max).map(|_| None).collect(),
            world_exit: None,
        };
        for &id in robots {
            team.start_robot(id, robot_args);
        }
        team
    }

    pub fn start_robot(&mut self, id: usize, extra: &[&str]) {
        if self.robots.len() <= id {
            self.robots.resize_with(id + 1, || None);
        }
        let child = child_command(binary("robot-agent"))
            .args(["--id", &id.to_string(), "--namespace", &self.namespace])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn robot-agent");
        self.robots[id] = Some(child);
    }

    pub fn robot_pid(&self, id: usize) -> u32 {
        self.robots[id].as_ref().expect("robot started").id()
    }

    pub fn signal_robot(&mut self, id: usize, signal: i32) {
        let pid = self.robot_pid(id) as i32;
        // SAFETY: plain kill(2) on a child we spawned and have not reaped.
        let rc = unsafe { libc::kill(pid, signal) };
        assert_eq!(rc, 0, "kill({pid}, {signal})");
        if signal == libc::SIGKILL {
            // Reap it at once, as a shell would: no zombie lingers.
            let _ = self.robots[id].as_mut().unwrap().wait();
        }
    }

    /// Waits for the world-server to end and returns its exit status and JSON summary.
    pub fn wait_summary(&mut self) -> (ExitStatus, Value) {
        let mut world = self.world.take().expect("world running");
        let deadline = Instant::now() + EPISODE_DEADLINE;
        let status = loop {
            if let Some(status) = world.try_wait().expect("wait world-server") {
                break status;
            }
            if Instant::now() > deadline {
                let _ = world.kill();
                let _ = world.wait();
                panic!("world-server did not finish within {EPISODE_DEADLINE:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        self.world_exit = Some(status);
        let mut stdout = String::new();
        use std::io::Read;
        world
            .stdout
            .take()
            .expect("piped stdout")
            .read_to_string(&mut stdout)
            .expect("read summary");
        let summary: Value = serde_json::from_str(&stdout)
            .unwrap_or_else(|e| panic!("summary is not JSON ({e}): {stdout}"));
        (status, summary)
    }

    /// Waits for robot `id` to exit by itself, within `timeout`.
    pub fn wait_robot(&mut self, id: usize, timeout: Duration) -> Option<ExitStatus> {
        let child = self.robots[id].as_mut()?;
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Some(status) = child.try_wait().expect("wait robot") {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }

    /// Waits for every robot to exit by itself; returns their statuses (None: killed by us).
    pub fn wait_all_robots(&mut self) -> Vec<Option<ExitStatus>> {
        (0..self.robots.len())
            .map(|id| self.wait_robot(id, Duration::from_secs(30)))
            .collect()
    }

    fn end_children(&mut self) {
        let children = self
            .world
            .iter_mut()
            .chain(self.robots.iter_mut().flatten());
        for child in children {
            if child.try_wait().ok().flatten().is_none() {
                // SIGCONT first, so that a stopped child can die.
                // SAFETY: plain kill(2) on our own, unreaped child.
                unsafe { libc::kill(child.id() as i32, libc::SIGCONT) };
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }

    /// Ends every child, then returns the namespace's leftover iceoryx2 files, except the
    /// per-domain management segment that iceoryx2 keeps by design (removed here).
    pub fn shutdown(mut self) -> Vec<PathBuf> {
        if self.world.is_none() {
            // The episode is over: robots leave by themselves once they see it, removing
            // their own shared memory. Give them the time to, rather than killing them
            // mid-way (which leaves their files behind).
            let deadline = Instant::now() + Duration::from_secs(10);
            for id in 0..self.robots.len() {
                self.wait_robot(id, deadline.saturating_duration_since(Instant::now()));
            }
        }
        self.end_children();
        let leftovers = leftovers(&self.namespace);
        remove_files(&leftovers);
        leftovers
            .into_iter()
            .filter(|p| !p.to_string_lossy().ends_with(".global_mgmt"))
            .collect()
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.end_children();
        remove_files(&leftovers(&self.namespace));
    }
}

/// Every iceoryx2 file of `namespace`, in /dev/shm and under /tmp/iceoryx2.
pub fn leftovers(namespace: &str) -> Vec<PathBuf> {
    let prefix = format!("iox2_{namespace}_");
    let mut found = Vec::new();
    collect(Path::new("/dev/shm"), &prefix, &mut found);
    collect(Path::new("/tmp/iceoryx2"), &prefix, &mut found);
    found
}

fn collect(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, prefix, found);
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        }
    }
}

fn remove_files(paths: &[PathBuf]) {
    for path in paths {
        let _ = std::fs::remove_file(path);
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
