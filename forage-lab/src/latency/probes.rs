//! The raw floor's probes (`forage-lab latency-probe`): a ping where the world stands and
//! echoes where robots do, each its own process, over the team's own iceoryx2 services
//! (`protocol::ipc::floor`), profiled like a team's processes.

use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use protocol::bounds::{within, OutOfRange};
use protocol::limits::MAX_ROBOTS;
use protocol::Namespace;
use telemetry::profile;

use crate::launcher;

/// How long a probe pair may take before it is abandoned.
const PROBE_TIMEOUT: Duration = Duration::from_secs(300);

/// The probe processes: `echoes` echoes and a ping of `rounds` rounds, looking for up to
/// `spin_us` before they sleep, profiled into `dir`.
pub(super) fn run_probes(
    rounds: u64,
    spin_us: u64,
    echoes: usize,
    dir: &Path,
    tag: &str,
) -> Result<(), String> {
    let namespace = Namespace::new(&format!("lab-{}-{tag}-raw", std::process::id()))
        .map_err(|e| e.to_string())?;
    // The forage-lab binary beside the team's (not necessarily this executable: a test).
    let binaries = launcher::Binaries::find()?;
    let me = binaries.world_server.with_file_name("forage-lab");
    if !me.is_file() {
        return Err(format!(
            "{} is not built (run `cargo build --release`)",
            me.display()
        ));
    }
    let mut probes = Probes {
        namespace: namespace.clone(),
        children: Vec::new(),
    };
    let roles = (0..echoes)
        .map(|robot| ("echo", robot))
        .chain([("ping", 0)]);
    for (role, robot) in roles {
        let child = launcher::command(&me)
            .args([
                "latency-probe",
                "--role",
                role,
                "--namespace",
                namespace.as_str(),
            ])
            .arg("--robot")
            .arg(robot.to_string())
            .arg("--echoes")
            .arg(echoes.to_string())
            .arg("--rounds")
            .arg(rounds.to_string())
            .arg("--spin-us")
            .arg(spin_us.to_string())
            .arg("--profile")
            .arg(dir)
            .env(telemetry::ENV_VAR, "error")
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start the {role} probe: {e}"))?;
        probes.children.push(child);
    }
    let deadline = Instant::now() + PROBE_TIMEOUT;
    let roles = std::iter::repeat_n("echo", echoes).chain(["ping"]);
    for (child, role) in probes.children.iter_mut().zip(roles) {
        match launcher::wait_until(child, deadline) {
            Ok(Some(status)) if status.success() => {}
            Ok(Some(status)) => return Err(format!("the {role} probe failed: {status}")),
            Ok(None) => return Err(format!("the {role} probe took over {PROBE_TIMEOUT:?}")),
            Err(e) => return Err(format!("waiting for the {role} probe: {e}")),
        }
    }
    Ok(())
}

/// The probe processes of one repeat: killed, reaped and their namespace's files removed
/// when dropped, however the repeat ended.
struct Probes {
    namespace: Namespace,
    children: Vec<Child>,
}

impl Drop for Probes {
    fn drop(&mut self) {
        for child in &mut self.children {
            if matches!(child.try_wait(), Ok(None)) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
        let _ = protocol::ipc::remove_namespace_files(&self.namespace);
    }
}

/// A probe's process, as its profile names it: `raw ping`, `raw echo (events)`, `raw
/// team echo 2`, ….
pub fn probe_process(role: &str, spin_us: u64, robot: usize, echoes: usize) -> profile::Process {
    if echoes > 1 {
        let (name, order) = match role {
            "echo" => (format!("raw team echo {robot}"), 5 + robot as u32),
            _ => (format!("raw team {role}"), 4),
        };
        return profile::Process::Other { name, order };
    }
    let woken = if spin_us > 0 { "" } else { " (events)" };
    profile::Process::Other {
        name: format!("raw {role}{woken}"),
        order: u32::from(role == "echo") + if spin_us > 0 { 0 } else { 2 },
    }
}

/// One probe of the raw floor: its role, and where it stands.
#[derive(Debug, Clone)]
pub struct Probe {
    /// `ping` (where the world stands) or `echo` (where robot `robot` does).
    pub role: String,
    pub namespace: String,
    pub rounds: u64,
    pub spin_us: u64,
    pub robot: usize,
    /// How many echoes the ping waits for: 1 for the pair's floor, N for a team's.
    pub echoes: usize,
}

/// `forage-lab latency-probe`: one side of the raw floor, in its own process.
pub fn probe(probe: &Probe) -> Result<(), String> {
    let namespace = Namespace::new(&probe.namespace).map_err(|e| format!("--namespace: {e}"))?;
    let bounded = |e: OutOfRange| e.to_string();
    within("--echoes", probe.echoes, 1..=MAX_ROBOTS).map_err(bounded)?;
    within("--robot", probe.robot, 0..=MAX_ROBOTS - 1).map_err(bounded)?;
    let spin = Duration::from_micros(probe.spin_us);
    let (one_way, round_trip) = match (probe.echoes > 1, probe.spin_us > 0) {
        (true, _) => ("raw_team", "raw_team_round_trip"),
        (false, true) => ("raw", "raw_round_trip"),
        (false, false) => ("raw_event", "raw_event_round_trip"),
    };
    let (rounds, echoes, robot) = (probe.rounds, probe.echoes, probe.robot);
    match probe.role.as_str() {
        "ping" => protocol::ipc::floor::ping(&namespace, rounds, echoes, spin, |sent, back| {
            profile::flight(round_trip, sent, back)
        })
        .map_err(|e| e.to_string()),
        "echo" => protocol::ipc::floor::echo(&namespace, robot, spin, |sent, taken| {
            profile::flight(one_way, sent, taken)
        })
        .map(|_| ())
        .map_err(|e| e.to_string()),
        other => Err(format!("--role: `{other}` is not \"ping\" or \"echo\"")),
    }
}
