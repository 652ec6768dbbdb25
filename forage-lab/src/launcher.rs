//! The one launcher of real teams: forage-lab's process episodes ([`crate::processes`])
//! and the root package's multi-process tests start world-server and robot-agent through
//! it.
//!
//! - [`Binaries`] finds the two binaries next to the running executable (or one directory
//!   up, where test executables live in `deps/`), and can refuse binaries older than the
//!   sources they are built from.
//! - [`Team`] spawns the processes of one namespace (each dies with the thread that
//!   spawned it: `PR_SET_PDEATHSIG`), ends them by pid (SIGTERM, then SIGKILL after a
//!   deadline) and, when dropped, removes the namespace's iceoryx2 files
//!   ([`protocol::ipc::remove_namespace_files`]).
//! - A [`Team`] makes every robot id a per-episode secret (128 bits from the OS), hands
//!   them all to the world-server (`$THINKALIKE_ROBOT_SECRETS`) and robot K's to robot K
//!   alone (`$THINKALIKE_ROBOT_SECRET`), so that the world accepts robot K's commands only
//!   from the process started here as robot K (see `protocol::messages::RobotSecret`).

use std::ffi::OsStr;
use std::io;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant, SystemTime};

use protocol::limits::MAX_ROBOTS;
use protocol::messages::RobotSecret;
use protocol::Namespace;

/// How long a child has to leave after SIGTERM before it is sent SIGKILL.
pub const TERM_DEADLINE: Duration = Duration::from_secs(2);

/// How often a wait for a child looks again.
const POLL: Duration = Duration::from_millis(20);

/// The workspace directories each binary is built from (besides its dependencies from
/// crates.io), relative to the workspace root.
const WORLD_SERVER_SOURCES: &[&str] = &[
    "protocol/src",
    "geometry/src",
    "telemetry/src",
    "world-server/src",
];
const ROBOT_AGENT_SOURCES: &[&str] = &[
    "protocol/src",
    "geometry/src",
    "telemetry/src",
    "brain/src",
    "robot-agent/src",
];

/// The world-server and robot-agent binaries.
#[derive(Debug, Clone)]
pub struct Binaries {
    pub world_server: PathBuf,
    pub robot_agent: PathBuf,
}

impl Binaries {
    /// The binaries next to the running executable, or one directory up (a test
    /// executable runs from `target/<profile>/deps/`). The error names where they were
    /// looked for, without saying how to build them (that depends on the caller).
    pub fn find() -> Result<Self, String> {
        let exe = std::env::current_exe().map_err(|e| format!("cannot locate myself: {e}"))?;
        let dir = exe
            .parent()
            .ok_or("the running executable has no directory")?;
        for dir in [Some(dir), dir.parent()].into_iter().flatten() {
            let binaries = Self {
                world_server: dir.join("world-server"),
                robot_agent: dir.join("robot-agent"),
            };
            if binaries.world_server.is_file() && binaries.robot_agent.is_file() {
                return Ok(binaries);
            }
        }
        Err(format!(
            "world-server and robot-agent are not built next to {}",
            exe.display()
        ))
    }

    /// Refuses a binary if a file in the source directories it is built from changed
    /// after it was built: it would run other code than the caller. Where the source
    /// tree is not around (an installed forage-lab), there is nothing to check.
    pub fn check_fresh(&self) -> Result<(), String> {
        check_not_stale(&self.world_server, WORLD_SERVER_SOURCES)?;
        check_not_stale(&self.robot_agent, ROBOT_AGENT_SOURCES)
    }
}

/// Refuses `binary` if a file in `sources` (relative to the workspace) is newer.
fn check_not_stale(binary: &Path, sources: &[&str]) -> Result<(), String> {
    let built = modified(binary).ok_or_else(|| format!("cannot read {}", binary.display()))?;
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = manifest.parent().unwrap_or(manifest);
    for dir in sources {
        if let Some((file, changed)) = newest_file(&root.join(dir)) {
            if changed > built {
                return Err(format!(
                    "{} is older than {}: it would run other code than this forage-lab \
                     (run `cargo build --release`)",
                    binary.display(),
                    file.display()
                ));
            }
        }
    }
    Ok(())
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The most recently modified file under `dir`, with its time.
fn newest_file(dir: &Path) -> Option<(PathBuf, SystemTime)> {
    let mut newest: Option<(PathBuf, SystemTime)> = None;
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let path = entry.path();
        let candidate = if path.is_dir() {
            newest_file(&path)
        } else {
            modified(&path).map(|t| (path, t))
        };
        if let Some((p, t)) = candidate {
            if newest.as_ref().is_none_or(|(_, best)| t > *best) {
                newest = Some((p, t));
            }
        }
    }
    newest
}

/// A command for `program` whose child is sent SIGKILL when the thread that spawned it
/// ends (`PR_SET_PDEATHSIG`), so that even an aborted run leaves no orphans. Spawn from a
/// thread that outlives the child (a [`Team`] ends its children before it is dropped).
pub fn command(program: &Path) -> Command {
    let mut command = Command::new(program);
    // SAFETY: prctl is async-signal-safe and touches only the child being spawned.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) == 0 {
                Ok(())
            } else {
                Err(io::Error::last_os_error())
            }
        });
    }
    command
}

/// Sends `signal` to `child` by pid, unless it was reaped already (its pid may belong to
/// another process by now); reaps it after SIGKILL.
fn signal_child(child: &mut Child, name: &str, signal: i32) -> io::Result<()> {
    if child.try_wait()?.is_some() {
        return Err(io::Error::new(
            io::ErrorKind::NotFound,
            format!("{name} has already exited"),
        ));
    }
    // SAFETY: plain kill(2) on a child we spawned and have not reaped.
    if unsafe { libc::kill(child.id() as i32, signal) } != 0 {
        return Err(io::Error::last_os_error());
    }
    if signal == libc::SIGKILL {
        child.wait()?;
    }
    Ok(())
}

/// Where the children's output goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// Every child logs to this process's stderr with its default filter; stdout is
    /// discarded (a pipe nobody drains while the world runs could fill and stall it): the
    /// world-server's summary goes to `--summary-file`.
    Inherit,
    /// Every child's stdout and stderr are discarded, and only errors are logged
    /// (`THINKALIKE_LOG=error`): the world-server's summary goes to `--summary-file`.
    Quiet,
}

/// The processes of one namespace: at most one world-server and robot-agents by id.
/// Dropping it ends every child still running (SIGTERM, then SIGKILL) and removes the
/// namespace's iceoryx2 files.
#[derive(Debug)]
pub struct Team {
    namespace: Namespace,
    binaries: Binaries,
    output: Output,
    world: Option<Child>,
    robots: Vec<Option<Child>>,
    /// One secret per possible robot id (the world takes as many as its arena has robots).
    secrets: Vec<RobotSecret>,
}

impl Team {
    pub fn new(binaries: Binaries, namespace: Namespace, output: Output) -> Self {
        Self {
            namespace,
            binaries,
            output,
            world: None,
            robots: Vec::new(),
            secrets: RobotSecret::fresh(MAX_ROBOTS),
        }
    }

    /// The secret handed to robot `id`'s process (a test posing as the real robot K, or
    /// as an impostor who lacks it, needs to know it).
    pub fn robot_secret(&self, id: usize) -> Option<RobotSecret> {
        self.secrets.get(id).copied()
    }

    pub fn namespace(&self) -> &Namespace {
        &self.namespace
    }

    fn spawn(&self, mut command: Command, stdout: Stdio) -> Result<Child, String> {
        let program = command.get_program().to_owned();
        match self.output {
            Output::Inherit => command.stdout(stdout).stderr(Stdio::inherit()),
            Output::Quiet => command
                .env(telemetry::ENV_VAR, "error")
                .stdout(Stdio::null())
                .stderr(Stdio::null()),
        };
        command
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", Path::new(&program).display()))
    }

    /// Starts the world-server in this namespace with `args`.
    pub fn start_world<S: AsRef<OsStr>>(&mut self, args: &[S]) -> Result<(), String> {
        assert!(self.world.is_none(), "one world-server per team");
        let mut command = command(&self.binaries.world_server);
        let secrets: Vec<String> = self.secrets.iter().map(RobotSecret::to_hex).collect();
        command
            .arg("--namespace")
            .arg(self.namespace.as_str())
            .args(args)
            .env(RobotSecret::WORLD_ENV, secrets.join(","))
            .env_remove(RobotSecret::ROBOT_ENV);
        self.world = Some(self.spawn(command, Stdio::null())?);
        Ok(())
    }

    /// Starts robot-agent `id` in this namespace with `args`.
    pub fn start_robot<S: AsRef<OsStr>>(&mut self, id: usize, args: &[S]) -> Result<(), String> {
        if self.robots.len() <= id {
            self.robots.resize_with(id + 1, || None);
        }
        assert!(self.robots[id].is_none(), "robot {id} is already started");
        let mut command = command(&self.binaries.robot_agent);
        command
            .args([
                "--id",
                &id.to_string(),
                "--namespace",
                self.namespace.as_str(),
            ])
            .args(args)
            .env_remove(RobotSecret::WORLD_ENV);
        match self.secrets.get(id) {
            Some(secret) => command.env(RobotSecret::ROBOT_ENV, secret.to_hex()),
            None => command.env_remove(RobotSecret::ROBOT_ENV),
        };
        self.robots[id] = Some(self.spawn(command, Stdio::null())?);
        Ok(())
    }

    /// Robot `id`'s process, if it was started.
    pub fn robot(&self, id: usize) -> Option<&Child> {
        self.robots.get(id)?.as_ref()
    }

    /// How many robot slots there are (the highest started id + 1).
    pub fn robot_slots(&self) -> usize {
        self.robots.len()
    }

    /// Sends `signal` to robot `id` by pid; a robot sent SIGKILL is reaped at once, as a
    /// shell would, so that no zombie lingers.
    pub fn signal_robot(&mut self, id: usize, signal: i32) -> io::Result<()> {
        let child = self
            .robots
            .get_mut(id)
            .and_then(Option::as_mut)
            .ok_or_else(|| {
                io::Error::new(io::ErrorKind::NotFound, format!("robot {id} not started"))
            })?;
        signal_child(child, &format!("robot {id}"), signal)
    }

    /// The world-server's process id, while it is started.
    pub fn world_pid(&self) -> Option<u32> {
        self.world.as_ref().map(Child::id)
    }

    /// Sends `signal` to the world-server by pid (reaping it after SIGKILL).
    pub fn signal_world(&mut self, signal: i32) -> io::Result<()> {
        let child = self.world.as_mut().ok_or_else(|| {
            io::Error::new(io::ErrorKind::NotFound, "the world-server is not started")
        })?;
        signal_child(child, "the world-server", signal)
    }

    /// Waits up to `timeout` for the world-server to exit; `None` if it is still running.
    pub fn wait_world(&mut self, timeout: Duration) -> io::Result<Option<ExitStatus>> {
        match self.world.as_mut() {
            Some(child) => wait_until(child, Instant::now() + timeout),
            None => Err(io::Error::new(
                io::ErrorKind::NotFound,
                "no world-server started",
            )),
        }
    }

    /// Waits up to `timeout` for robot `id` to exit by itself; `None` if it is still
    /// running (or was never started).
    pub fn wait_robot(&mut self, id: usize, timeout: Duration) -> io::Result<Option<ExitStatus>> {
        match self.robots.get_mut(id).and_then(Option::as_mut) {
            Some(child) => wait_until(child, Instant::now() + timeout),
            None => Ok(None),
        }
    }

    /// Starts robot `id` again, as a supervisor respawns it: its last process must have
    /// exited (it is reaped now).
    pub fn respawn_robot<S: AsRef<OsStr>>(&mut self, id: usize, args: &[S]) -> Result<(), String> {
        if let Some(mut child) = self.robots.get_mut(id).and_then(Option::take) {
            match child.try_wait() {
                Ok(Some(_)) => {}
                _ => {
                    let pid = child.id();
                    self.robots[id] = Some(child);
                    return Err(format!("robot {id} (pid {pid}) is still running"));
                }
            }
        }
        self.start_robot(id, args)
    }

    fn children(&mut self) -> impl Iterator<Item = &mut Child> {
        self.world
            .iter_mut()
            .chain(self.robots.iter_mut().flatten())
    }

    /// Ends every child: gives them `grace` to exit by themselves (robots leave once the
    /// episode is over), then sends SIGCONT (a stopped child could not die) and SIGTERM
    /// (they shut down cleanly, removing their shared memory) to the rest, and after
    /// [`TERM_DEADLINE`] SIGKILL; every child is reaped.
    pub fn end(&mut self, grace: Duration) {
        let deadline = Instant::now() + grace;
        for child in self.children() {
            let _ = wait_until(child, deadline);
        }
        for child in self.children() {
            if matches!(child.try_wait(), Ok(None)) {
                // SAFETY: plain kill(2) on our own, unreaped child.
                unsafe {
                    libc::kill(child.id() as i32, libc::SIGCONT);
                    libc::kill(child.id() as i32, libc::SIGTERM);
                }
            }
        }
        let deadline = Instant::now() + TERM_DEADLINE;
        for child in self.children() {
            if matches!(wait_until(child, deadline), Ok(None)) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.end(Duration::ZERO);
        // Every process of the namespace is gone: its iceoryx2 files can go too.
        let _ = protocol::ipc::remove_namespace_files(&self.namespace);
    }
}

/// Waits for `child` to exit until `deadline`; `None` if it is still running then.
pub fn wait_until(child: &mut Child, deadline: Instant) -> io::Result<Option<ExitStatus>> {
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(Some(status));
        }
        if Instant::now() >= deadline {
            return Ok(None);
        }
        std::thread::sleep(POLL);
    }
}
