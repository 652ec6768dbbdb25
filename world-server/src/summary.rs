//! The episode summary: one JSON document printed by world-server (and `forage-lab
//! episode`) when an episode ends.

use std::collections::BTreeMap;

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
    /// Objects it deposited since it last rejoined, if it ever did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deposits_since_rejoin: Option<usize>,
    pub alive: bool,
    pub final_position: [f32; 2],
}

/// Where the objects are at the end, by their state: every object is in exactly one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectCensus {
    pub free: usize,
    pub carried: usize,
    pub deposited: usize,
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

/// Commands the world dropped, by reason (see `world_server::referee::Rejected`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct CommandRejections {
    /// Failed validation (a field out of range, a robot not in the arena, …).
    pub invalid: u64,
    /// Not from robot K's process: the wrong secret, or (with no secrets) not the
    /// publisher bound to robot K.
    pub impostor: u64,
    /// For a robot already declared dead.
    pub dead_robot: u64,
    /// Stamped with a tick older than the world accepts: in lockstep any tick before the
    /// current one, in realtime more than `referee::stamp_bound_ticks` behind (the lockstep timeout in wall time).
    pub stale_tick: u64,
    /// Stamped with a tick the world has not reached yet.
    pub future_tick: u64,
}

impl CommandRejections {
    pub fn total(&self) -> u64 {
        self.invalid + self.impostor + self.dead_robot + self.stale_tick + self.future_tick
    }
}

/// Team messages the world dropped, by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct TeamRejections {
    /// Could not be decoded, or failed validation (a bad sender, a robot switching goals).
    pub invalid: u64,
    /// A goal switch heard when its `from_tick` was already past.
    pub past_from_tick: u64,
}

impl TeamRejections {
    pub fn total(&self) -> u64 {
        self.invalid + self.past_from_tick
    }
}

/// A goal switch the world heard announced on the team channel in time.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GoalSwitchRecord {
    /// "time" or "energy".
    pub goal: String,
    pub from_tick: u64,
    /// The world's tick when it heard the announcement.
    pub heard_tick: u64,
}

/// The lossy links an episode ran with (`--link-faults`), and the command faults the
/// world injected (the sensations' are the robots').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkFaultRecord {
    /// The fault specification, as `--link-faults` takes it.
    pub faults: String,
    pub commands: protocol::faults::FaultCounts,
}

/// A robot declared dead that came back (a respawned process, or one that resumed after
/// a stop), from the tick's next on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejoinRecord {
    pub robot: usize,
    /// The tick it rejoined after: every robot sees it alive from tick + 1 on.
    pub tick: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub completed: bool,
    /// "completed", "timed_out", "team_lost" or "interrupted".
    pub status: String,
    pub objects_total: usize,
    /// Deposits counted (each object once, unless something went wrong).
    pub objects_deposited: usize,
    /// The objects' states at the end (a deposit counted twice, or an object lost,
    /// shows against `objects_deposited` and `objects_total`).
    #[serde(default)]
    pub object_census: ObjectCensus,
    pub sim_time_s: f64,
    pub ticks: u64,
    pub wall_time_s: f64,
    /// Ticks per wall-clock second from the first step to the last, start-up left out:
    /// the world-server's rate (not written in-process).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ticks_per_s: Option<f64>,
    /// World-server processes restarted from a snapshot during the episode.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub world_restarts: u64,
    pub seed: u64,
    /// "lockstep", "realtime" or "in-process".
    pub clock: String,
    pub policy: String,
    pub robots: Vec<RobotSummary>,
    pub deaths: Vec<DeathRecord>,
    /// The lossy links, if the episode had them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_faults: Option<LinkFaultRecord>,
    /// Robots declared dead that rejoined, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rejoins: Vec<RejoinRecord>,
    /// Actions the rules refused (out of reach, not free, busy, …).
    pub refused_actions: u64,
    /// Received messages dropped, every reason together: the sum of
    /// `rejected_commands` and `rejected_team_messages`.
    pub invalid_messages: u64,
    /// Commands dropped, by reason.
    #[serde(default)]
    pub rejected_commands: CommandRejections,
    /// Team messages dropped, by reason.
    #[serde(default)]
    pub rejected_team_messages: TeamRejections,
    /// Team messages the world never received: gaps in a sender's sequence numbers (the
    /// channel overwrites its oldest message when a buffer is full). Messages lost after
    /// a sender's last received one cannot be seen.
    #[serde(default)]
    pub team_messages_lost: u64,
    /// The goal switches announced in time, in the order heard.
    #[serde(default)]
    pub goal_switches: Vec<GoalSwitchRecord>,
    /// A digest of every final position, bit for bit: equal digests, equal end states.
    pub state_digest: String,
    /// Every plan digest the robots announced (think-alike robots announce equal ones).
    #[serde(default)]
    pub plans: Vec<PlanRecord>,
    /// What each robot said on the team channel, as the world heard it, by robot id.
    #[serde(default)]
    pub team_bytes: Vec<TeamBytes>,
}

/// One robot's team-channel traffic: messages and encoded bytes, in all and by type.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TeamBytes {
    pub robot: usize,
    pub messages: u64,
    pub bytes: u64,
    /// By message type (`TeamBody::kind`): `hello`, `plan_digest`, `plan_view`, `bids`.
    pub by_type: BTreeMap<String, Traffic>,
}

/// Messages and their encoded bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Traffic {
    pub messages: u64,
    pub bytes: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

impl Summary {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary always serializes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_without_the_newer_fields_still_reads() {
        let old = r#"{"scenario": "s", "completed": true, "status": "completed",
            "objects_total": 1, "objects_deposited": 1, "sim_time_s": 1.0, "ticks": 20,
            "wall_time_s": 0.5, "seed": 1, "clock": "lockstep", "policy": "greedy",
            "robots": [], "deaths": [], "refused_actions": 0, "invalid_messages": 0,
            "state_digest": "00"}"#;
        let summary: Summary = serde_json::from_str(old).unwrap();
        assert_eq!(summary.rejected_commands, CommandRejections::default());
        assert_eq!(summary.team_messages_lost, 0);
        assert!(summary.goal_switches.is_empty() && summary.plans.is_empty());
        let partial: CommandRejections = serde_json::from_str(r#"{"impostor": 2}"#).unwrap();
        assert_eq!(partial.total(), 2);
    }
}
