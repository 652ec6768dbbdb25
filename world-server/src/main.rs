//! world-server: the foraging field as a process.
//!
//! A thin shell around the `world_server` library: it parses the command line and the
//! scenario, then runs the world over iceoryx2 (see `server.rs`) and prints the episode
//! summary as JSON on stdout. Logs go to stderr.
//!
//! Exit codes: 0 completed, 1 the episode failed (time limit, or no robot left),
//! 2 bad input or an IPC failure, 130 interrupted.

mod cli;
mod server;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    init_tracing();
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

fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("THINKALIKE_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,iceoryx2=warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}
