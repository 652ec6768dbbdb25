//! How a team of brains agrees on one plan when their perceptions differ
//! (`--consensus`): the paper's setting assumes identical perception and needs no
//! agreement at all.
//!
//! - `none`: each robot plans on its own view (the paper's think-alike, section III).
//! - `filter`: each robot tracks every object by id and filters its position over time,
//!   and holds roles against single misreads, so that small noise maps to the same
//!   entities; it sends nothing more than `none`.
//! - `leader`: the lowest-id live robot decides when the team relearns and sends the
//!   view it plans on; every robot plans on that view (bit for bit the same input, so
//!   the same plan). Its own perception is filtered as in `filter`. If the leader dies,
//!   the next robot alive leads from the tick its death is seen. With a noise-free
//!   perception model there is nothing to tell: it is `none`, bit for bit, at no cost.

/// A consensus mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Consensus {
    None,
    Filter,
    Leader,
}

impl Default for Consensus {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Consensus {
    pub const ALL: [Consensus; 3] = [Consensus::None, Consensus::Filter, Consensus::Leader];
    /// The default: the mode that measures best under noise (docs/RESULTS.md), and the
    /// same as `none` without noise, bit for bit.
    pub const DEFAULT: Consensus = Consensus::Leader;

    /// The name `--consensus` takes.
    pub const fn label(self) -> &'static str {
        match self {
            Consensus::None => "none",
            Consensus::Filter => "filter",
            Consensus::Leader => "leader",
        }
    }

    /// The mode named `label`, or an error naming the flag and the modes there are.
    pub fn from_label(label: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|c| c.label() == label)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|c| c.label()).collect();
                format!(
                    "--consensus: `{label}` is not a mode; expected one of: {}",
                    names.join(", ")
                )
            })
    }

    /// Whether the robot filters its perception over time.
    pub fn filters(self) -> bool {
        self != Consensus::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_round_trip_through_their_labels_and_unknown_ones_are_named() {
        for mode in Consensus::ALL {
            assert_eq!(Consensus::from_label(mode.label()), Ok(mode));
        }
        let error = Consensus::from_label("vote").unwrap_err();
        assert!(
            error.contains("--consensus") && error.contains("`vote`"),
            "{error}"
        );
        assert!(error.contains("none, filter, leader"), "{error}");
    }
}
