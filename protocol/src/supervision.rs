//! What the supervisor tells other tools about a team's processes: one event per line of
//! its `--events` file (JSON), each stamped on the host's shared clock (`clock`), so that
//! a fault injector knows the pids it may signal and when each process ended.

use serde::{Deserialize, Serialize};

/// What happened to a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    Started,
    Exited,
    /// Started again by the restart policy (after its `Started`).
    Restarted,
}

/// One line of the events file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SupervisorEvent {
    /// `clock::monotonic_ns` when it happened.
    pub t_ns: u64,
    /// `world-server`, `robot 0`, ….
    pub process: String,
    pub event: EventKind,
    pub pid: u32,
    /// How it ended (`exit code 0`, `signal 9`), for `Exited`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ending: Option<String>,
}

impl SupervisorEvent {
    /// The event as one line of JSON.
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("an event always serializes")
    }

    /// Every event of an events file's text, in order; lines that are not events (a
    /// line cut short by a killed writer) are skipped.
    pub fn parse_all(text: &str) -> Vec<SupervisorEvent> {
        text.lines()
            .filter_map(|line| serde_json::from_str(line).ok())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_round_trip_and_torn_lines_are_skipped() {
        let event = SupervisorEvent {
            t_ns: 42,
            process: "robot 1".into(),
            event: EventKind::Exited,
            pid: 7,
            ending: Some("signal 9".into()),
        };
        let text = format!("{}\n{{\"t_ns\": 4", event.to_line());
        assert_eq!(SupervisorEvent::parse_all(&text), vec![event]);
    }
}
