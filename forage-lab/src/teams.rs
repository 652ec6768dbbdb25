//! The paper's team configurations (section V) and the greedy baseline, as robot lists.

use world_server::scenario::{RobotSpec, ScenarioSpec};

/// A three-robot team of the paper, or the greedy baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Team {
    /// Homogeneous, single role: 3 × P2.
    HoSr,
    /// Heterogeneous, fixed roles: 2 × P2 + 1 S.
    HeFr,
    /// Heterogeneous, role emergence: 2 × P2 + 1 S/P1.
    HeRe,
    /// HeRe's robots under the greedy baseline policy.
    Greedy,
}

impl Team {
    pub const ALL: [Team; 4] = [Team::HoSr, Team::HeFr, Team::HeRe, Team::Greedy];

    pub fn label(self) -> &'static str {
        match self {
            Team::HoSr => "HoSr",
            Team::HeFr => "HeFr",
            Team::HeRe => "HeRe",
            Team::Greedy => "greedy",
        }
    }

    /// Parses a label (case-insensitive), or says which exist.
    pub fn parse(label: &str) -> Result<Team, String> {
        Team::ALL
            .into_iter()
            .find(|t| t.label().eq_ignore_ascii_case(label))
            .ok_or_else(|| {
                format!("unknown team `{label}`; expected one of: HoSr, HeFr, HeRe, greedy")
            })
    }

    pub fn capabilities(self) -> [&'static str; 3] {
        match self {
            Team::HoSr => ["P2", "P2", "P2"],
            Team::HeFr => ["P2", "P2", "S"],
            Team::HeRe | Team::Greedy => ["P2", "P2", "S/P1"],
        }
    }

    /// The policy every robot of the team runs.
    pub fn policy(self) -> &'static str {
        match self {
            Team::Greedy => "greedy",
            _ => "hybrid-q",
        }
    }

    /// The scenario with its robots replaced by this team (starting in the deposit).
    pub fn apply(self, spec: &ScenarioSpec) -> ScenarioSpec {
        let mut spec = spec.clone();
        spec.robots = self
            .capabilities()
            .iter()
            .map(|c| RobotSpec {
                capability: (*c).to_owned(),
                start: None,
            })
            .collect();
        spec
    }
}

pub use world_server::scenario::fields::default_field;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_round_trip_and_teams_have_the_papers_robots() {
        for team in Team::ALL {
            assert_eq!(Team::parse(team.label()), Ok(team));
            assert_eq!(team.apply(&default_field()).robots.len(), 3);
        }
        assert_eq!(Team::parse("here"), Ok(Team::HeRe));
        assert!(Team::parse("HeXX")
            .unwrap_err()
            .contains("HoSr, HeFr, HeRe"));
    }
}
