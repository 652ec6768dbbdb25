//! world-server: the foraging field as a process.
//!
//! A thin shell around the `world_server` library: it parses the command line and the
//! scenario, then runs the world over iceoryx2 (see `server/`) and prints the episode
//! summary as JSON on stdout. Logs go to stderr.
//!
//! Exit codes: 0 completed, 1 the episode failed (time limit, or no robot left),
//! 2 bad input (a flag, the scenario) or a summary that could not be written, 5 an IPC
//! failure during the run, 130 interrupted. Every failure is one line on stderr, `world-server: …`,
//! naming the flag or key, the value and what is allowed (a malformed command line too:
//! `--help` gives the usage).
//!
//! `--check` runs no episode: it checks the scenario and every flag exactly as a run
//! would (`cli::Cli::setup`, which touches no iceoryx2), prints one line on stderr and
//! exits 0, or 2 with the error. It creates no iceoryx2 node and no shared memory.
//!
//! The summary: with `--summary-file F` it is first written to F atomically (to a
//! temporary file in F's directory, then renamed onto F: a reader finds the whole summary
//! or none), then printed on stdout. Whether F's directory takes files is checked before
//! the episode starts. If F still cannot be written at the end, the exit code is 2
//! whatever the episode's outcome, stderr says why in one line, and the summary on stdout
//! says so too: its `status` is `"summary_file_failed"`, `episode_status` holds the
//! episode's own status (`"completed"`, `"timed_out"`, …; `completed` is unchanged) and
//! `summary_file_error` the reason. If stdout cannot be written, the exit code is 2 too.
//!
//! Shared memory: the world's iceoryx2 node is dropped when `server::run` returns, on
//! every path; if no other node of the namespace is left then (the world ended last, or
//! failed to start with nobody else there), the namespace's files go too
//! (`protocol::ipc::remove_namespace_files`), so that a world-server run by hand leaves
//! nothing in /dev/shm. Otherwise the launcher removes them once every process is gone.
//!
//! `--remove-namespace-files` runs no episode: it removes the namespace's iceoryx2 files
//! (`protocol::ipc::remove_namespace_files`) and exits 0, or 2 if one could not go.

mod cli;
mod server;

use std::io::{self, Write};
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;
use protocol::Namespace;
use serde::Serialize;
use telemetry::profile::RunMeta;
use world_server::summary::Summary;

fn main() -> ExitCode {
    let cli = match parse_command_line() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    let profile = match cli.profile() {
        Ok(profile) => profile,
        Err(message) => return fail(&message),
    };
    let profiled = telemetry::init_profiled("info,iceoryx2=warn", profile);
    if cli.removes_namespace_files() {
        return remove_namespace_files(&cli);
    }
    let setup = match cli.setup() {
        Ok(setup) => setup,
        Err(message) => return fail(&message),
    };
    if cli.checks_only() {
        let scenario = &setup.scenario;
        let _ = writeln!(
            io::stderr(),
            "world-server: check passed: scenario `{}`, seed {}, {} robots, {} objects, {}",
            scenario.name,
            scenario.seed,
            scenario.robots.len(),
            scenario.objects.len(),
            setup.clock.label()
        );
        return ExitCode::SUCCESS;
    }
    let recorder = match server::Recorder::open(&setup) {
        Ok(recorder) => recorder,
        Err(message) => return fail(&message),
    };
    let result = server::run(&setup, recorder);
    // The world's node is gone by now, whatever happened.
    remove_files_if_last(&setup.namespace);
    if let (Some(profiled), Ok(outcome)) = (profiled, &result) {
        if let Err(e) = profiled.finish(run_meta(&setup, outcome)) {
            tracing::warn!("--profile: {e}");
        }
    }
    match result {
        Ok(outcome) => report(&setup, &outcome),
        // Not bad input: the run failed, and a supervisor may try again.
        Err(error) => {
            let _ = writeln!(io::stderr(), "world-server: {error}");
            ExitCode::from(5)
        }
    }
}

/// The run's parameters and deadlines, for the profile's report.
fn run_meta(setup: &cli::Setup, outcome: &server::Outcome) -> RunMeta {
    let summary = &outcome.summary;
    let clock = match setup.clock {
        cli::Clock::Lockstep => "lockstep".to_owned(),
        cli::Clock::Realtime { speedup } => format!("realtime, speedup {speedup}"),
    };
    let ticks_per_s = summary
        .ticks_per_s
        .map_or_else(|| "-".to_owned(), |t| format!("{t:.0}"));
    let meta = RunMeta::default()
        .with("scenario", &setup.scenario.name)
        .with("seed", setup.scenario.seed)
        .with("robots", setup.scenario.robots.len())
        .with("objects", setup.scenario.objects.len())
        .with("clock", clock)
        .with("policies", &summary.policy)
        .with("status", &summary.status)
        .with("ticks", summary.ticks)
        .with("wall_time_s", format!("{:.3}", summary.wall_time_s))
        .with("ticks_per_s", ticks_per_s);
    let figure = |value: Option<f64>| value.map_or_else(|| "-".to_owned(), |v| format!("{v:.1}"));
    let meta = match &outcome.turns {
        Some(turns) => {
            let (profiled, unprofiled) = turns.rates();
            meta.with("profile_by_turns", setup.profile_turns.unwrap_or_default())
                .with("ticks_per_s_profiled_turns", figure(profiled))
                .with("ticks_per_s_unprofiled_turns", figure(unprofiled))
                .with("profile_cost_pct_by_turns", figure(turns.median_cost_pct()))
        }
        None => meta,
    };
    RunMeta {
        deadlines: match setup.clock {
            cli::Clock::Lockstep => Vec::new(),
            cli::Clock::Realtime { .. } => outcome.deadlines.clone(),
        },
        ..meta
    }
}

/// The command line, or the exit code: 0 after `--help` or `--version`, else 2 after one
/// line naming the problem.
fn parse_command_line() -> Result<cli::Cli, ExitCode> {
    match cli::Cli::try_parse() {
        Ok(cli) => Ok(cli),
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            Err(ExitCode::SUCCESS)
        }
        Err(e) => Err(fail(&telemetry::one_line_with_range(&e, cli::flag_range))),
    }
}

fn fail(message: &str) -> ExitCode {
    // Not eprintln!: it panics when stderr is closed.
    let _ = writeln!(io::stderr(), "world-server: {message}");
    ExitCode::from(2)
}

/// Removes the namespace's iceoryx2 files if no node of it is left (the world's own was
/// dropped): see [`protocol::ipc::remove_namespace_files_if_unused`].
fn remove_files_if_last(namespace: &Namespace) {
    match protocol::ipc::remove_namespace_files_if_unused(namespace) {
        Ok(Some(removed)) => {
            tracing::debug!(%namespace, removed, "last of the namespace: removed its files")
        }
        Ok(None) => {}
        Err(e) => tracing::warn!(%namespace, "removing the namespace's files: {e}"),
    }
}

/// The summary as `--summary-file` could not get it: the episode's summary, marked.
#[derive(Serialize)]
struct UnwrittenSummary<'a> {
    #[serde(flatten)]
    summary: &'a Summary,
    episode_status: &'a str,
    summary_file_error: &'a str,
}

/// Writes the summary (to the file, then stdout) and returns the exit code.
fn report(setup: &cli::Setup, outcome: &server::Outcome) -> ExitCode {
    let json = outcome.summary.to_json();
    let mut failure = None;
    let printed = match &setup.summary_file {
        Some(path) => match write_atomically(path, format!("{json}\n").as_bytes(), false) {
            Ok(()) => json,
            Err(e) => {
                let error = format!(
                    "--summary-file {}: cannot write the summary: {e}",
                    path.display()
                );
                let mut marked = outcome.summary.clone();
                marked.status = "summary_file_failed".into();
                let unwritten = UnwrittenSummary {
                    summary: &marked,
                    episode_status: &outcome.summary.status,
                    summary_file_error: &error,
                };
                failure = Some(error.clone());
                serde_json::to_string_pretty(&unwritten).unwrap_or(json)
            }
        },
        None => json,
    };
    let mut stdout = io::stdout().lock();
    if let Err(e) = writeln!(stdout, "{printed}").and_then(|()| stdout.flush()) {
        return fail(&format!("cannot print the summary on stdout: {e}"));
    }
    match failure {
        Some(error) => fail(&error),
        None => ExitCode::from(outcome.exit_code()),
    }
}

/// Writes `bytes` to `path` atomically: to a temporary file in the same directory, synced,
/// then renamed onto `path`. The temporary file does not outlive a failure. With
/// `replace_stale` (snapshots: one writer at a time), the temporary file's name holds no
/// pid, so that one left by a world-server killed mid-write is found and removed first;
/// otherwise it is this process's own, and a file there already is an error.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8], replace_stale: bool) -> io::Result<()> {
    let temp = if replace_stale {
        cli::beside_shared(path, "tmp")
    } else {
        cli::beside(path, "tmp")
    }
    .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "names no file"))?;
    if replace_stale {
        match std::fs::remove_file(&temp) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    // A new file only: never through a link or a file someone put there.
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temp)
        .and_then(|mut file| {
            file.write_all(bytes)?;
            file.sync_all()
        })
        .and_then(|()| std::fs::rename(&temp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    written
}

/// `--remove-namespace-files`: what a launch script runs once its team has ended.
fn remove_namespace_files(cli: &cli::Cli) -> ExitCode {
    let namespace = match cli.namespace() {
        Ok(namespace) => namespace,
        Err(message) => return fail(&message),
    };
    match protocol::ipc::remove_namespace_files(&namespace) {
        Ok(removed) => {
            tracing::debug!(%namespace, removed, "removed the namespace's iceoryx2 files");
            ExitCode::SUCCESS
        }
        Err(e) => fail(&format!("namespace {namespace}: {e}")),
    }
}
