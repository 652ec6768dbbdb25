//! `--record FILE`: the recording's file, written once a tick from the referee's frames.
//! A failed write is logged and ends the recording, never the episode.

use protocol::recording::{self, Frame, RecordingWriter};
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use tracing::{info, warn};
use world_server::recording::WorldSetup;

use crate::cli::Setup;

pub struct Recorder {
    path: PathBuf,
    writer: Option<RecordingWriter<BufWriter<File>>>,
}

impl Recorder {
    /// The recording `--record` asks for: a new file, or (resuming) the one there, whose
    /// header must be of this episode.
    pub fn open(setup: &Setup) -> Result<Option<Recorder>, String> {
        let Some(to) = &setup.record else {
            return Ok(None);
        };
        let flag = |e: &dyn std::fmt::Display| format!("--record {}: {e}", to.path.display());
        let writer = if setup.resume.is_some() && to.path.exists() {
            let (writer, header) = recording::append_file(&to.path).map_err(|e| flag(&e))?;
            let scenario = &setup.scenario;
            if (header.scenario_name.as_str(), header.seed)
                != (scenario.name.as_str(), scenario.seed)
            {
                return Err(flag(&format!(
                    "the recording there is of scenario `{}`, seed {}: not this episode's \
                     (`{}`, seed {})",
                    header.scenario_name, header.seed, scenario.name, scenario.seed
                )));
            }
            writer
        } else {
            let world = WorldSetup {
                scenario: setup.scenario.clone(),
                pace: setup.clock.pace(),
                link_faults: setup.link_faults.clone(),
                switch_goal: setup.switch_goal.map(|s| (s.goal, s.from_tick)),
            };
            let header = world
                .header("world-server", to.world_args.clone(), to.robot_args.clone())
                .map_err(|e| flag(&e))?;
            recording::create_file(&to.path, &header).map_err(|e| flag(&e))?
        };
        Ok(Some(Recorder {
            path: to.path.clone(),
            writer: Some(writer),
        }))
    }

    /// Writes and flushes a tick's frames.
    pub fn write_tick(&mut self, frames: impl IntoIterator<Item = Frame>) {
        let Some(writer) = &mut self.writer else {
            return;
        };
        if let Err(e) = writer.write_tick(frames) {
            warn!("--record {}: {e}; recording stopped", self.path.display());
            self.writer = None;
        }
    }

    /// Writes the last frames and the summary.
    pub fn finish(mut self, frames: impl IntoIterator<Item = Frame>, summary_json: String) {
        let ended = Frame::Ended { summary_json };
        self.write_tick(frames.into_iter().chain([ended]));
        if let Some(writer) = &self.writer {
            info!(
                bytes = writer.bytes(),
                "recorded the episode to {}",
                self.path.display()
            );
        }
    }
}
