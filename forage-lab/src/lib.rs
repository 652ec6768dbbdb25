//! forage-lab: thinkalike's experiments, as a library behind the `forage-lab` command.
//!
//! - [`episode`]: in-process episodes on the processes' own code (world, agents,
//!   policies), over the in-memory transport, and what the robots' intentions show in them
//!   ([`conduct`]); [`processes`] runs the same episode as real
//!   processes, for comparison, started by [`launcher`] (which the multi-process tests
//!   use too).
//! - [`teams`]: the paper's team configurations (HoSr, HeFr, HeRe) and the greedy
//!   baseline; [`course`]: an in-process episode's course over time.
//! - The experiments: [`fig5`] (team configurations), [`allocation`] (Figs. 6 and 7:
//!   Least Workload against brute force and the exact allocator), [`anytime`] (plan
//!   quality against the learning budget) and [`noise`] (the think-alike assumption under
//!   perception noise).
//! - Their plumbing: [`parallel`] (episodes across cores, with a progress bar),
//!   [`stats`], [`plot`] (PNG and SVG with a built-in font) and [`output`] (CSV, JSON and
//!   Markdown files).
//! - Recordings: [`replay`] (a recording run again, proving it reproduces the run) and
//!   [`view`] (an episode's page and paths, for people).
//! - The brain's tools on plain files: [`schedule`], [`cluster`], [`plan`] and
//!   [`brain_report`].

pub mod allocation;
pub mod anytime;
pub mod brain_report;
pub mod chaos;
pub mod cluster;
pub mod conduct;
pub mod course;
pub mod episode;
pub mod fig5;
pub mod heap;
pub mod latency;
pub mod launcher;
pub mod noise;
pub mod output;
pub mod parallel;
pub mod plan;
pub mod plot;
pub mod processes;
pub mod replay;
pub mod scale;
pub mod schedule;
pub mod stats;
pub mod sweep;
pub mod teams;
pub mod view;

/// Reads a whole input file, naming it in the error.
pub fn read_input(path: &std::path::Path) -> Result<String, String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    // One byte past the limit tells a too large input (or an endless device) apart.
    std::fs::File::open(path)
        .and_then(|file| file.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(format!(
            "{} is larger than {MAX_INPUT_BYTES} bytes, the most an input may be",
            path.display()
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "{} is not UTF-8 text (at byte {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

/// The largest input file read, bytes.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;
