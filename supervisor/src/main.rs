//! supervisor: starts a thinkalike team (one world-server, N robot-agents), watches every
//! process and restarts it per policy — robots with backoff within a limit, the world
//! from its last snapshot — and ends them all, leaving no process and no shared memory.
//! `launch-scripts/team.sh` runs it. A thin binary over [`cli`] (the checked plan),
//! [`policy`] (pure restart decisions) and [`team`] (the tokio shell).
//!
//! Exit code: the world-server's last (0 completed, 1 not), 130 when stopped by SIGINT or
//! SIGTERM, 2 on bad input or a world that failed for good. The world's JSON summary is
//! printed on stdout.

mod cli;
mod policy;
mod team;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn fail(message: &str) -> ExitCode {
    let _ = writeln!(std::io::stderr(), "supervisor: {message}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => return fail(&telemetry::one_line_with_range(&e, cli::flag_range)),
    };
    telemetry::init("info");
    let plan = match cli.plan() {
        Ok(plan) => plan,
        Err(message) => return fail(&message),
    };
    if cli.check {
        return ExitCode::SUCCESS;
    }
    // One thread: every child is spawned from it, so PR_SET_PDEATHSIG holds until it ends.
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(e) => return fail(&format!("cannot start the runtime: {e}")),
    };
    let outcome = match team::Team::new(plan) {
        Ok(team) => runtime.block_on(team.run()),
        Err(message) => return fail(&message),
    };
    match outcome {
        Ok(outcome) => {
            if let Some(summary) = outcome.summary {
                let mut stdout = std::io::stdout().lock();
                let _ = write!(stdout, "{summary}");
                let _ = stdout.flush();
            }
            ExitCode::from(outcome.exit_code)
        }
        Err(message) => fail(&message),
    }
}
