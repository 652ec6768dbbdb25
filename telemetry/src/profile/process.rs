//! The names a profile uses: its spans' target, its parts' folder, and which process of
//! a team a part is from.

/// The target of every profile span.
pub const TARGET: &str = "profile";

/// The subdirectory of a profile directory holding the processes' parts.
pub const PARTS_DIR: &str = "parts";

/// Which process of a team a part is from: its track's name and place in the trace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Process {
    World,
    Robot(usize),
    /// Any other process (the raw-floor probes of `forage-lab latency`), placed after
    /// the team, in `order`.
    Other {
        name: String,
        order: u32,
    },
}

impl Process {
    /// The track's name: `world-server`, `robot 0`, ….
    pub fn label(&self) -> String {
        match self {
            Process::World => "world-server".into(),
            Process::Robot(id) => format!("robot {id}"),
            Process::Other { name, .. } => name.clone(),
        }
    }

    /// The part's file name, without `.json`: `world-server`, `robot-0`, ….
    pub fn file_stem(&self) -> String {
        self.label().replace(' ', "-")
    }

    /// The track's place in the trace: the world, then the robots by id, then the others.
    pub fn order(&self) -> u32 {
        match self {
            Process::World => 0,
            Process::Robot(id) => 1 + *id as u32,
            Process::Other { order, .. } => 1_000 + order,
        }
    }
}
