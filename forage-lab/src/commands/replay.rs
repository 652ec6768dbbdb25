//! `forage-lab replay`'s flags and its report: one JSON line on stdout, and the first
//! difference (if any) as the last line on stderr.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use forage_lab::replay::{self, Outcome};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording (`team.sh --record FILE`, `forage-lab episode --record FILE`).
    file: PathBuf,
    /// Also re-simulate the world from the recording's header, feed it the recorded
    /// commands and compare every sensation and state digest.
    #[arg(long)]
    world: bool,
    /// The robots' flags (as robot-agent takes them after --id), for a recording whose
    /// header names none (a world-server started by hand), ended by ';'.
    #[arg(long, num_args = 0.., value_terminator = ";", allow_hyphen_values = true,
          value_name = "ARGS")]
    robot_args: Option<Vec<String>>,
}

/// Replays; `Ok(true)` if everything was identical.
pub fn run_replay(args: &ReplayArgs) -> Result<bool, String> {
    let outcome = replay::run(&args.file, args.world, args.robot_args.clone())?;
    let (checked, divergence) = match &outcome {
        Outcome::Identical(checked) => (checked, None),
        Outcome::Differs(checked, divergence) => (checked, Some(divergence)),
    };
    let mut line = serde_json::to_value(checked).map_err(|e| e.to_string())?;
    line["identical"] = divergence.is_none().into();
    line["file"] = args.file.display().to_string().into();
    if let Some(divergence) = divergence {
        line["difference"] = divergence.to_string().into();
    }
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}").map_err(|e| format!("stdout: {e}"))?;
    if let Some(divergence) = divergence {
        let _ = writeln!(std::io::stderr(), "forage-lab replay: {divergence}");
    }
    Ok(divergence.is_none())
}
