//! The decision policy interface shared by every robot behaviour.

use protocol::team::{TeamBody, TeamMessage};
use protocol::{Command, Sensation};

/// What a policy decided for one sensation.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    pub command: Command,
    /// The digest of the team plan this decision follows. Think-alike robots that see
    /// the same sensation compute the same digest.
    pub plan_digest: u64,
    /// What to tell the team, sent before the command: every robot has heard it by the
    /// time it decides the next tick (in lockstep the world publishes the next tick only
    /// once every command is in).
    pub say: Vec<TeamBody>,
}

impl Decision {
    /// A decision that tells the team nothing.
    pub fn quiet(command: Command, plan_digest: u64) -> Self {
        Self {
            command,
            plan_digest,
            say: Vec::new(),
        }
    }
}

/// A robot's decision process: sensation in, command out. Implementations must be
/// deterministic functions of their inputs and their own seeded state.
pub trait Policy: Send {
    /// The name used by `--policy`.
    fn name(&self) -> &'static str;

    /// Decides robot `me`'s command for `sensation`, which has been validated.
    fn decide(&mut self, sensation: &Sensation, me: usize) -> Decision;

    /// A message from another robot on the team channel (validated). A policy must act
    /// on a message stamped with tick t only when it decides a tick after t: in lockstep
    /// every robot has heard it by then, whatever the order the processes ran in.
    fn hear(&mut self, _message: &TeamMessage) {}

    /// The world restarted from a snapshot older than the last tick answered, at tick
    /// `resumed_at`: what the policy expected next may never come (the default ignores
    /// it).
    fn world_rewound(&mut self, _resumed_at: u64) {}

    /// Switches the team objective from tick `from_tick` on. Policies without an
    /// objective ignore it.
    fn switch_goal(&mut self, _goal: protocol::team::TeamGoal, _from_tick: u64) {}

    /// What the robot intends right now, for the experiments' conflict measures. It is
    /// an observation only: nothing is sent, and decisions never depend on it.
    fn intent(&self) -> Intent {
        Intent::default()
    }

    /// The objects of each entity of the plan the robot follows (the paper's NP
    /// clusters), for people watching (`forage-lab view`); none without a plan. An
    /// observation only, as [`Policy::intent`].
    fn plan_entities(&self) -> Vec<Vec<usize>> {
        Vec::new()
    }
}

/// A robot's intentions at one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Intent {
    /// The objects its current trip goes for.
    pub heading_for: Vec<usize>,
    /// Every object its remaining plan would pick, the current trip included.
    pub claimed: Vec<usize>,
    /// Plans made so far (the first plan and every relearning).
    pub plans_made: u32,
    /// What the robot is doing this tick, as far as its policy knows.
    pub activity: Activity,
}

/// What a robot spends a tick on, for time-use accounts. Picking, carrying and dropping
/// are seen in the sensation; the rest only the policy knows.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Activity {
    /// No plan yet, or a new one still being learned.
    Planning,
    /// Driving to objects to pick them.
    Fetching,
    /// Carrying objects to the deposit, or dropping them.
    Delivering,
    /// Pushing, or lining up to push, with the plow.
    Sweeping,
    /// Switching roles.
    Switching,
    /// Waiting for a sweep to bring a pile it is to collect.
    WaitingForSweep,
    /// Nothing left to do in the plan.
    #[default]
    Idle,
}

impl Activity {
    pub const ALL: [Activity; 7] = [
        Activity::Planning,
        Activity::Fetching,
        Activity::Delivering,
        Activity::Sweeping,
        Activity::Switching,
        Activity::WaitingForSweep,
        Activity::Idle,
    ];

    /// Where this activity stands in [`Activity::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn label(self) -> &'static str {
        match self {
            Activity::Planning => "planning",
            Activity::Fetching => "fetching",
            Activity::Delivering => "delivering",
            Activity::Sweeping => "sweeping",
            Activity::Switching => "switching",
            Activity::WaitingForSweep => "waiting_for_sweep",
            Activity::Idle => "idle",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_activitys_index_is_its_place_in_all() {
        for (at, activity) in Activity::ALL.into_iter().enumerate() {
            assert_eq!(activity.index(), at, "{activity:?}");
        }
    }
}
