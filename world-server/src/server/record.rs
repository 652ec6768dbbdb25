//! `--record FILE`: the recording's file, written once a tick from the referee's frames.
//! A failed write is logged and ends the recording, never the episode.

use protocol::recording::{self, Frame, RecordingWriter};
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use tracing::{info, warn};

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
            // A restarted world must go on even if its recording cannot: the episode
            // matters more than its record.
            match Self::resumed(setup, &to.path) {
                Ok(writer) => writer,
                Err(e) => {
                    warn!("{}; the episode goes on unrecorded", flag(&e));
                    return Ok(None);
                }
            }
        } else {
            let header = setup
                .world_setup()
                .header("world-server", to.world_args.clone(), to.robot_args.clone())
                .map_err(|e| flag(&e))?;
            recording::create_file(&to.path, &header).map_err(|e| flag(&e))?
        };
        Ok(Some(Recorder {
            path: to.path.clone(),
            writer: Some(writer),
        }))
    }

    /// The recording a restarted world goes on writing: of this episode, cut to its
    /// readable part.
    fn resumed(
        setup: &Setup,
        path: &std::path::Path,
    ) -> Result<RecordingWriter<BufWriter<File>>, String> {
        let (writer, header) = recording::append_file(path).map_err(|e| e.to_string())?;
        let scenario = &setup.scenario;
        if (header.scenario_name.as_str(), header.seed) != (scenario.name.as_str(), scenario.seed) {
            return Err(format!(
                "the recording there is of scenario `{}`, seed {}: not this episode's (`{}`, \
                 seed {})",
                header.scenario_name, header.seed, scenario.name, scenario.seed
            ));
        }
        Ok(writer)
    }

    /// Writes a tick's frames (buffered: see `protocol::recording::FILE_BUFFER`).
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
        if let Some(Err(e)) = self.writer.as_mut().map(RecordingWriter::flush) {
            warn!("--record {}: {e}", self.path.display());
            self.writer = None;
        }
        if let Some(writer) = &self.writer {
            info!(
                bytes = writer.bytes(),
                "recorded the episode to {}",
                self.path.display()
            );
        }
    }
}
