//! The recording's file: a magic number and format version, then frames, each a
//! little-endian `u32` length, a `u64` FNV-1a checksum of the length's bytes and the
//! payload, and the payload
//! (the [`Header`] first, then [`Frame`]s, through [`crate::codec`]).
//!
//! The writer streams: nothing is held but the frame being written. A reader stops
//! cleanly at the end of the last whole frame, and tells a cut (the file ends inside a
//! frame, as a world killed mid-write leaves it) from corruption (a frame whose checksum
//! or encoding is wrong), naming the byte offset.

use std::fs::{File, OpenOptions};
use std::io::{self, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

use serde::{de::DeserializeOwned, Serialize};

use super::{Frame, Header, FORMAT_VERSION};
use crate::codec::{self, CodecError};
use crate::digest;

/// The file's first bytes.
pub const MAGIC: [u8; 8] = *b"THKLREC\0";
/// The largest frame: a summary of a long, large team's episode fits.
pub const MAX_FRAME_BYTES: usize = 64 << 20;
/// Length and checksum.
const FRAME_HEAD: usize = 12;

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("writing the recording failed: {0}")]
    Io(#[from] io::Error),
    #[error("encoding a frame failed: {0}")]
    Encode(#[from] CodecError),
}

/// Why a recording could not be read (past its readable prefix).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("reading the recording failed: {0}")]
    Io(#[from] io::Error),
    #[error("not a thinkalike recording (it starts with {found:02x?}, not {MAGIC:02x?})")]
    NotARecording { found: Vec<u8> },
    #[error("recording format {found}: this build reads format {FORMAT_VERSION}")]
    Version { found: u16 },
    #[error("frame {frame} at byte {offset}: length {length} is beyond the limit of {MAX_FRAME_BYTES} bytes")]
    TooLarge {
        frame: u64,
        offset: u64,
        length: usize,
    },
    #[error("frame {frame} at byte {offset}: checksum {found:016x}, the frame's is {computed:016x} (corrupt)")]
    Checksum {
        frame: u64,
        offset: u64,
        found: u64,
        computed: u64,
    },
    #[error("frame {frame} at byte {offset}: {source}")]
    Decode {
        frame: u64,
        offset: u64,
        source: CodecError,
    },
    #[error("the recording has no header (it ends at byte {offset})")]
    NoHeader { offset: u64 },
}

/// How the readable part of a recording ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tail {
    /// At a frame boundary: every byte was read.
    Whole,
    /// Inside frame `frame` (counting the header as frame 0), which starts at byte
    /// `offset`: the writer was stopped mid-frame.
    Cut { frame: u64, offset: u64 },
}

/// Streams frames to `out`.
pub struct RecordingWriter<W: Write> {
    out: W,
    bytes: u64,
    frames: u64,
}

impl<W: Write> RecordingWriter<W> {
    /// Writes the magic number, the format version and `header`.
    pub fn new(mut out: W, header: &Header) -> Result<Self, WriteError> {
        out.write_all(&MAGIC)?;
        out.write_all(&FORMAT_VERSION.to_le_bytes())?;
        let mut writer = Self {
            out,
            bytes: (MAGIC.len() + 2) as u64,
            frames: 0,
        };
        writer.put(header)?;
        Ok(writer)
    }

    /// Goes on writing frames at the end of a recording whose readable part (see
    /// [`RecordingReader::readable_len`]) `out` is positioned after.
    pub fn append(out: W, at_byte: u64) -> Self {
        Self {
            out,
            bytes: at_byte,
            frames: 0,
        }
    }

    pub fn write(&mut self, frame: &Frame) -> Result<(), WriteError> {
        self.put(frame)
    }

    /// Writes a tick's frames (through the writer's buffer: see [`create_file`]).
    pub fn write_tick(
        &mut self,
        frames: impl IntoIterator<Item = Frame>,
    ) -> Result<(), WriteError> {
        for frame in frames {
            self.put(&frame)?;
        }
        Ok(())
    }

    fn put<T: Serialize>(&mut self, value: &T) -> Result<(), WriteError> {
        let payload = codec::encode::<_, MAX_FRAME_BYTES>(value)?;
        let length = (payload.len() as u32).to_le_bytes();
        self.out.write_all(&length)?;
        self.out
            .write_all(&checksum(&length, &payload).to_le_bytes())?;
        self.out.write_all(&payload)?;
        self.bytes += (FRAME_HEAD + payload.len()) as u64;
        self.frames += 1;
        Ok(())
    }

    /// Hands everything written to the OS.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        Ok(self.out.flush()?)
    }

    /// Bytes in the file so far (the header included).
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// The output, once the recording is over.
    pub fn into_inner(self) -> W {
        self.out
    }

    /// Frames written by this writer (the header included).
    pub fn frames(&self) -> u64 {
        self.frames
    }
}

/// The file's buffer: the OS gets a recording [`FILE_BUFFER`] bytes at a time (a write
/// a tick cost the world 10 % of its lockstep ticks/s), so a writer killed outright
/// loses at most that much of its end (about 110 ticks of a 3-robot default episode);
/// what reached the file is still a readable prefix.
pub const FILE_BUFFER: usize = 64 << 10;

/// A recording file at `path`, new (replacing one there), its header written.
pub fn create_file(
    path: &Path,
    header: &Header,
) -> Result<RecordingWriter<BufWriter<File>>, WriteError> {
    let file = File::create(path)?;
    RecordingWriter::new(BufWriter::with_capacity(FILE_BUFFER, file), header)
}

/// The recording file at `path`, to go on writing at the end of its readable part (a cut
/// last frame is cut off): a restarted world goes on recording its episode. Returns the
/// writer and the file's header.
pub fn append_file(path: &Path) -> Result<(RecordingWriter<BufWriter<File>>, Header), ReadError> {
    let (mut reader, header) = RecordingReader::open(BufReader::new(File::open(path)?))?;
    while reader.next_frame()?.is_some() {}
    let end = reader.readable_len();
    let mut file = OpenOptions::new().write(true).open(path)?;
    file.set_len(end)?;
    file.seek(SeekFrom::Start(end))?;
    Ok((
        RecordingWriter::append(BufWriter::with_capacity(FILE_BUFFER, file), end),
        header,
    ))
}

/// The recording file at `path`, opened for reading.
pub fn open_file(path: &Path) -> Result<(RecordingReader<BufReader<File>>, Header), ReadError> {
    RecordingReader::open(BufReader::new(File::open(path)?))
}

/// Reads a recording frame by frame.
pub struct RecordingReader<R: Read> {
    input: R,
    offset: u64,
    frame: u64,
    tail: Option<Tail>,
}

impl<R: Read> RecordingReader<R> {
    /// Checks the magic number and version and reads the header.
    pub fn open(mut input: R) -> Result<(Self, Header), ReadError> {
        let mut start = [0u8; MAGIC.len() + 2];
        let read = read_up_to(&mut input, &mut start)?;
        if read < MAGIC.len() || start[..MAGIC.len()] != MAGIC {
            return Err(ReadError::NotARecording {
                found: start[..read.min(MAGIC.len())].to_vec(),
            });
        }
        if read < start.len() {
            return Err(ReadError::NoHeader {
                offset: read as u64,
            });
        }
        let found = u16::from_le_bytes([start[8], start[9]]);
        if found != FORMAT_VERSION {
            return Err(ReadError::Version { found });
        }
        let mut reader = Self {
            input,
            offset: start.len() as u64,
            frame: 0,
            tail: None,
        };
        match reader.next_value::<Header>()? {
            Some(header) => Ok((reader, header)),
            None => Err(ReadError::NoHeader {
                offset: reader.offset,
            }),
        }
    }

    /// The next frame, or `None` at the end of the readable part ([`Self::tail`] says
    /// how it ends).
    pub fn next_frame(&mut self) -> Result<Option<Frame>, ReadError> {
        self.next_value()
    }

    /// How the readable part ended, once [`Self::next_frame`] returned `None`.
    pub fn tail(&self) -> Option<Tail> {
        self.tail
    }

    /// Bytes of whole frames read so far: where an appending writer goes on.
    pub fn readable_len(&self) -> u64 {
        self.offset
    }

    fn next_value<T: DeserializeOwned>(&mut self) -> Result<Option<T>, ReadError> {
        if self.tail.is_some() {
            return Ok(None);
        }
        let (frame, offset) = (self.frame, self.offset);
        let mut head = [0u8; FRAME_HEAD];
        let read = read_up_to(&mut self.input, &mut head)?;
        if read == 0 {
            self.tail = Some(Tail::Whole);
            return Ok(None);
        }
        if read < FRAME_HEAD {
            self.tail = Some(Tail::Cut { frame, offset });
            return Ok(None);
        }
        let length = u32::from_le_bytes(head[..4].try_into().expect("4 bytes")) as usize;
        let found = u64::from_le_bytes(head[4..].try_into().expect("8 bytes"));
        if length > MAX_FRAME_BYTES {
            return Err(ReadError::TooLarge {
                frame,
                offset,
                length,
            });
        }
        let mut payload = vec![0u8; length];
        if read_up_to(&mut self.input, &mut payload)? < length {
            self.tail = Some(Tail::Cut { frame, offset });
            return Ok(None);
        }
        let computed = checksum(&head[..4], &payload);
        if computed != found {
            return Err(ReadError::Checksum {
                frame,
                offset,
                found,
                computed,
            });
        }
        let value =
            codec::decode::<T, MAX_FRAME_BYTES>(&payload).map_err(|source| ReadError::Decode {
                frame,
                offset,
                source,
            })?;
        self.offset += (FRAME_HEAD + length) as u64;
        self.frame += 1;
        Ok(Some(value))
    }
}

/// A frame's checksum: of its length's bytes and its payload, so that a damaged length
/// is caught too (unless it points past the end of the file: that reads as a cut).
fn checksum(length: &[u8], payload: &[u8]) -> u64 {
    digest::of_parts(&[length, payload])
}

/// Fills `buffer` as far as the input goes; returns how many bytes it read.
fn read_up_to(input: &mut impl Read, buffer: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buffer.len() {
        match input.read(&mut buffer[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}
