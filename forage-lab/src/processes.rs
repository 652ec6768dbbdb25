//! The same episode as real processes: one world-server and one robot-agent per robot,
//! in lockstep over iceoryx2, in a namespace of their own (what `team.sh` does).
//!
//! The binaries are taken from the directory of the running forage-lab (build them with
//! `cargo build --release`, which builds every binary of the workspace). A binary older
//! than the sources it is built from is refused: it would run other code than the
//! in-process episode it is compared with. Every child is ended by pid, and the
//! namespace's shared-memory files are removed, whatever happens.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use world_server::scenario::ScenarioSpec;
use world_server::summary::Summary;

use crate::episode::RobotConfig;

/// How long a process episode may take before it is abandoned.
const EPISODE_TIMEOUT: Duration = Duration::from_secs(600);

/// Whether the process binaries are there and built from the current sources.
pub fn check_binaries() -> Result<(), String> {
    binaries().map(|_| ())
}

/// The world-server and robot-agent binaries next to this executable.
fn binaries() -> Result<(PathBuf, PathBuf), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate forage-lab: {e}"))?;
    let dir = exe.parent().ok_or("forage-lab has no directory")?;
    // Test binaries live one level deeper, in deps/.
    let candidates = [dir.to_path_buf(), dir.join("..")];
    for dir in candidates {
        let world = dir.join("world-server");
        let agent = dir.join("robot-agent");
        if world.is_file() && agent.is_file() {
            check_not_stale(&world, &["protocol/src", "world-server/src"])?;
            check_not_stale(&agent, &["protocol/src", "brain/src", "robot-agent/src"])?;
            return Ok((world, agent));
        }
    }
    Err(format!(
        "world-server and robot-agent are not built next to {} (run `cargo build --release`)",
        exe.display()
    ))
}

/// Refuses `binary` if a file in the source directories it is built from (relative to the
/// workspace) changed after it was built. Where the source tree is not around (an
/// installed forage-lab), there is nothing to check.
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

fn modified(path: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The most recently modified file under `dir`, with its time.
fn newest_file(dir: &Path) -> Option<(PathBuf, std::time::SystemTime)> {
    let mut newest: Option<(PathBuf, std::time::SystemTime)> = None;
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

/// Starts `command` (the binary `bin`) with its output silenced and only errors logged.
fn spawn_quiet(mut command: Command, bin: &Path) -> Result<Child, String> {
    command
        .env("THINKALIKE_LOG", "error")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))
}

/// Children ended by pid when dropped, and the namespace's files removed.
struct Team {
    namespace: String,
    children: Vec<Child>,
    files: Vec<PathBuf>,
}

impl Drop for Team {
    fn drop(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(2);
        for child in &mut self.children {
            while Instant::now() < deadline && matches!(child.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(20));
            }
            if matches!(child.try_wait(), Ok(None)) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
        remove_namespace_files(&self.namespace);
        for file in &self.files {
            let _ = std::fs::remove_file(file);
        }
    }
}

/// Removes `iox2_<namespace>_*` from /dev/shm and /tmp/iceoryx2, once every process of
/// the namespace has ended.
fn remove_namespace_files(namespace: &str) {
    let prefix = format!("iox2_{namespace}_");
    let mut dirs = vec![PathBuf::from("/dev/shm")];
    let mut i = 0;
    if Path::new("/tmp/iceoryx2").is_dir() {
        dirs.push(PathBuf::from("/tmp/iceoryx2"));
    }
    while i < dirs.len() {
        if let Ok(entries) = std::fs::read_dir(&dirs[i]) {
            for entry in entries.flatten() {
                let path = entry.path();
                let name = entry.file_name().to_string_lossy().into_owned();
                if path.is_dir() && dirs[i] != Path::new("/dev/shm") {
                    dirs.push(path);
                } else if name.starts_with(&prefix) {
                    let _ = std::fs::remove_file(&path);
                }
            }
        }
        i += 1;
    }
}

/// Runs the episode of `spec` and `seed` as processes and returns world-server's summary.
pub fn run(
    spec: &ScenarioSpec,
    seed: u64,
    robots: &RobotConfig,
    tag: &str,
) -> Result<Summary, String> {
    let (world_bin, agent_bin) = binaries()?;
    let namespace = format!("lab-{}-{tag}", std::process::id());
    let scratch = std::env::temp_dir();
    let scenario_file = scratch.join(format!("{namespace}.toml"));
    let summary_file = scratch.join(format!("{namespace}.json"));
    let text = toml::to_string(spec).map_err(|e| format!("cannot write the scenario: {e}"))?;
    crate::output::write(&scenario_file, &text)?;
    let mut team = Team {
        namespace: namespace.clone(),
        children: Vec::new(),
        files: vec![scenario_file.clone(), summary_file.clone()],
    };
    let mut world = Command::new(&world_bin);
    world
        .args(["--scenario", &scenario_file.to_string_lossy()])
        .args(["--seed", &seed.to_string(), "--namespace", &namespace])
        .args(["--expect-robots", &spec.robots.len().to_string()])
        .args(["--summary-file", &summary_file.to_string_lossy()]);
    team.children.push(spawn_quiet(world, &world_bin)?);
    for id in 0..spec.robots.len() {
        let mut agent = Command::new(&agent_bin);
        agent
            .args(["--id", &id.to_string(), "--namespace", &namespace])
            .args(robots.robot_agent_args());
        team.children.push(spawn_quiet(agent, &agent_bin)?);
    }
    let started = Instant::now();
    loop {
        match team.children[0].try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if started.elapsed() > EPISODE_TIMEOUT => {
                return Err(format!("the process episode took over {EPISODE_TIMEOUT:?}"))
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(format!("waiting for world-server: {e}")),
        }
    }
    let text = crate::read_input(&summary_file)?;
    serde_json::from_str(&text).map_err(|e| format!("world-server's summary: {e}"))
}
