//! world-server: the foraging field as a process.
//!
//! A thin shell around the `world_server` library: it parses the command line and the
//! scenario, then runs the world over iceoryx2 (see `server.rs`) and prints the episode
//! summary as JSON on stdout. Logs go to stderr.
//!
//! Exit codes: 0 completed, 1 the episode failed (time limit, or no robot left),
//! 2 bad input or an IPC failure, 130 interrupted.
//!
//! `--remove-namespace-files` runs no episode: it removes the namespace's iceoryx2 files
//! (`protocol::ipc::remove_namespace_files`) and exits 0, or 2 if one could not go.

mod cli;
mod server;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    telemetry::init("info,iceoryx2=warn");
    if cli.removes_namespace_files() {
        return remove_namespace_files(&cli);
    }
    let setup = match cli.setup() {
        Ok(setup) => setup,
        Err(message) => {
            eprintln!("world-server: {message}");
            return ExitCode::from(2);
        }
    };
    match server::run(&setup) {
        Ok(outcome) => {
            let json = outcome.summary.to_json();
            println!("{json}");
            if let Some(path) = &setup.summary_file {
                if let Err(e) = std::fs::write(path, format!("{json}\n")) {
                    eprintln!(
                        "world-server: cannot write summary to {}: {e}",
                        path.display()
                    );
                    return ExitCode::from(2);
                }
            }
            ExitCode::from(outcome.exit_code())
        }
        Err(error) => {
            eprintln!("world-server: {error}");
            ExitCode::from(2)
        }
    }
}

/// `--remove-namespace-files`: what a launch script runs once its team has ended.
fn remove_namespace_files(cli: &cli::Cli) -> ExitCode {
    let namespace = match cli.namespace() {
        Ok(namespace) => namespace,
        Err(message) => {
            eprintln!("world-server: {message}");
            return ExitCode::from(2);
        }
    };
    match protocol::ipc::remove_namespace_files(&namespace) {
        Ok(removed) => {
            tracing::debug!(%namespace, removed, "removed the namespace's iceoryx2 files");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("world-server: namespace {namespace}: {e}");
            ExitCode::from(2)
        }
    }
}
