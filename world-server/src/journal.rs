//! What the referee records of an episode, while a recording is on: the frames of
//! `protocol::recording`, in the order the referee meets them, until its shell writes
//! them out (once a tick). Pure: the file is the shell's.

use protocol::recording::{Frame, SensationRecord};
use protocol::Sensation;

/// Frames not yet written, and the last sensation recorded.
#[derive(Debug, Default)]
pub struct Journal {
    frames: Vec<Frame>,
    /// The `(epoch, tick)` of the last sensation recorded: each is recorded once, however
    /// often the shell re-sends it.
    last_sensation: Option<(u16, u64)>,
}

impl Journal {
    pub fn push(&mut self, frame: Frame) {
        self.frames.push(frame);
    }

    /// Records a published sensation, the first time its tick is published.
    pub fn sensation(&mut self, sensation: &Sensation) {
        let at = (sensation.epoch, sensation.stamp.tick);
        if self.last_sensation != Some(at) {
            self.last_sensation = Some(at);
            self.frames
                .push(Frame::Sensation(SensationRecord::from(sensation)));
        }
    }

    /// The frames recorded since the last drain, oldest first.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Frame> {
        self.frames.drain(..)
    }
}
