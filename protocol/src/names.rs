//! Namespaces, service names and node names.
//!
//! A namespace isolates one team completely: it prefixes every service and node name,
//! and it is also the iceoryx2 file prefix, so that several teams (or parallel tests)
//! never see each other's services, nodes or shared-memory files.

use std::fmt;

use crate::limits::{MAX_NAMESPACE_LEN, MAX_ROBOTS};

/// A validated namespace: 1..=48 bytes of ASCII letters, digits and `-`.
///
/// No `_`: the namespace's iceoryx2 file prefix is `iox2_NS_`, and with `_` allowed the
/// prefix of namespace `a` would also be the start of namespace `a_b`'s files, so that
/// cleaning up after `a` would remove `a_b`'s.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Namespace(String);

/// Why a namespace was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NamespaceError {
    #[error("namespace must not be empty")]
    Empty,
    #[error("namespace `{0}` is longer than {MAX_NAMESPACE_LEN} bytes")]
    TooLong(String),
    #[error("namespace `{0}` may only hold ASCII letters, digits and `-`")]
    BadCharacter(String),
}

impl Namespace {
    /// The environment variable a process reads when no `--namespace` is given.
    pub const ENV_VAR: &'static str = "THINKALIKE_NAMESPACE";
    /// The namespace used when neither flag nor environment variable is set.
    pub const DEFAULT: &'static str = "thinkalike";

    pub fn new(name: &str) -> Result<Self, NamespaceError> {
        if name.is_empty() {
            return Err(NamespaceError::Empty);
        }
        if name.len() > MAX_NAMESPACE_LEN {
            return Err(NamespaceError::TooLong(name.to_owned()));
        }
        let allowed = |c: char| c.is_ascii_alphanumeric() || c == '-';
        if !name.chars().all(allowed) {
            return Err(NamespaceError::BadCharacter(name.to_owned()));
        }
        Ok(Self(name.to_owned()))
    }

    /// The namespace from a command-line value, else the environment, else the default.
    pub fn resolve(flag: Option<&str>) -> Result<Self, NamespaceError> {
        match flag {
            Some(name) => Self::new(name),
            None => match std::env::var(Self::ENV_VAR) {
                Ok(name) => Self::new(&name),
                Err(_) => Self::new(Self::DEFAULT),
            },
        }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The iceoryx2 file prefix: every shared-memory and node file of the team starts with it
    /// (set in `ipc::config`; `ipc::namespace_files` finds the team's files by it).
    pub fn file_prefix(&self) -> String {
        format!("iox2_{}_", self.0)
    }

    /// World → robots: the sensation of every tick.
    pub fn sensation_service(&self) -> String {
        format!("{}/sensation", self.0)
    }

    /// World → robots: "a new sensation is out" (wakes the robots' waits).
    pub fn sensation_event(&self) -> String {
        format!("{}/sensation-ready", self.0)
    }

    /// Robot `id` → world: its commands. One service per robot, with one publisher at most.
    pub fn command_service(&self, id: usize) -> String {
        format!("{}/robot/{id}/command", self.0)
    }

    /// Robots → world: "a command is out" (wakes the world's `timed_wait`).
    pub fn command_event(&self) -> String {
        format!("{}/command-ready", self.0)
    }

    /// Robots ↔ robots: the minimal team channel.
    pub fn team_service(&self) -> String {
        format!("{}/team", self.0)
    }

    pub fn world_node(&self) -> String {
        format!("{}/world", self.0)
    }

    pub fn robot_node(&self, id: usize) -> String {
        format!("{}/robot/{id}", self.0)
    }

    /// The robot id a node name belongs to, if it is a robot node of this namespace.
    pub fn robot_of_node(&self, node_name: &str) -> Option<usize> {
        let rest = node_name.strip_prefix(self.0.as_str())?;
        let id: usize = rest.strip_prefix("/robot/")?.parse().ok()?;
        (id < MAX_ROBOTS).then_some(id)
    }
}

impl fmt::Display for Namespace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_plain_names_and_rejects_the_rest() {
        assert!(Namespace::new("team-1-a").is_ok());
        // `_` would let one namespace's file prefix start another's (`a` and `a_b`).
        assert!(matches!(
            Namespace::new("team_1"),
            Err(NamespaceError::BadCharacter(_))
        ));
        assert_eq!(Namespace::new(""), Err(NamespaceError::Empty));
        assert!(matches!(
            Namespace::new("a/b"),
            Err(NamespaceError::BadCharacter(_))
        ));
        assert!(matches!(
            Namespace::new(&"x".repeat(MAX_NAMESPACE_LEN + 1)),
            Err(NamespaceError::TooLong(_))
        ));
    }

    #[test]
    fn robot_nodes_round_trip_and_foreign_nodes_do_not_match() {
        let ns = Namespace::new("t1").unwrap();
        assert_eq!(ns.robot_of_node(&ns.robot_node(7)), Some(7));
        assert_eq!(ns.robot_of_node("t1/world"), None);
        assert_eq!(ns.robot_of_node("t10/robot/7"), None);
        assert_eq!(ns.robot_of_node("t1/robot/999"), None);
    }
}
