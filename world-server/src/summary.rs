//! The episode summary: one JSON document printed by world-server (and `forage-lab
//! episode`) when an episode ends.

use serde::{Deserialize, Serialize};

/// One robot's part in the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSummary {
    pub id: usize,
    /// The robot-agent's process id, as it reported it; `null` if it never started.
    pub pid: Option<u32>,
    pub capability: String,
    pub roles_taken: Vec<String>,
    pub objects_deposited: usize,
    pub alive: bool,
    pub final_position: [f32; 2],
}

/// A plan digest a robot announced on the team channel, and the tick it was made for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    pub robot: usize,
    pub tick: u64,
    pub digest: String,
}

/// A robot declared dead, when and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeathRecord {
    pub robot: usize,
    pub tick: u64,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub completed: bool,
    /// "completed", "timed_out", "team_lost" or "interrupted".
    pub status: String,
    pub objects_total: usize,
    pub objects_deposited: usize,
    pub sim_time_s: f64,
    pub ticks: u64,
    pub wall_time_s: f64,
    pub seed: u64,
    /// "lockstep", "realtime" or "in-process".
    pub clock: String,
    pub policy: String,
    pub robots: Vec<RobotSummary>,
    pub deaths: Vec<DeathRecord>,
    /// Actions the rules refused (out of reach, not free, busy, …).
    pub refused_actions: u64,
    /// Received messages dropped by validation or identity checks.
    pub invalid_messages: u64,
    /// A digest of every final position, bit for bit: equal digests, equal end states.
    pub state_digest: String,
    /// Every plan digest the robots announced (think-alike robots announce equal ones).
    #[serde(default)]
    pub plans: Vec<PlanRecord>,
}

impl Summary {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary always serializes")
    }
}
