//! The seeded fault layer of lossy links: drops, delays (by ticks), duplicates and
//! reorders sensations and commands at given rates, in-process and over iceoryx2 alike.
//!
//! # The fault model
//!
//! Every message of a link is one `(direction, robot, tick)`: the sensation of tick `t`
//! to robot `k`, or robot `k`'s command answering tick `t`. Each suffers at most one
//! [`Fault`], drawn by [`LinkFaults::draw`] as a pure function of the seed and those three
//! words (splitmix64 over the words, no stateful RNG): the world-server and the
//! robot-agents, deciding in different processes, draw exactly the faults an in-process
//! run draws.
//!
//! - Sensations ([`SensationFaults`], robot side, inside [`FaultyRobotLink`]): robots keep
//!   their last view. A faulty sensation delivers stale *content* (robots and objects)
//!   under the received sensation's stamp, simulated time and episode status, so that the
//!   robot still answers the current tick and lockstep goes on.
//! - Commands ([`CommandSchedule`], world side): every command still reaches the world
//!   (lockstep hears every answer); the schedule decides at which tick it applies, if at
//!   all. A tick with no command for a robot is "no change": the world keeps that robot's
//!   last drive.
//!
//! Nothing here does IO, reads a clock or keeps global state.
//!
//! `spec` holds the fault specification and its draws; `commands` the world side and
//! `sensations` the robot side; all are re-exported here.

mod commands;
mod sensations;
mod spec;

pub use commands::CommandSchedule;
pub use sensations::{Delivered, FaultyRobotLink, SensationFaults};
pub use spec::{
    Direction, Fault, FaultCounts, LinkFaults, HISTORY_TICKS, MAX_DELAY_TICKS, MIN_DELAY_TICKS,
};
