//! `forage-lab schedule`: allocation of task costs, one JSON line per problem.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use brain::schedule::{self, Allocation, ScheduleError};
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Problem {
    robots: usize,
    costs: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct Solved {
    makespan: f64,
    assignment: Vec<Vec<usize>>,
    micros: f64,
}

#[derive(Debug, Serialize)]
struct Line {
    lpt: Solved,
    exact: Solved,
    #[serde(skip_serializing_if = "Option::is_none")]
    brute: Option<Solved>,
}

fn timed(
    solve: impl Fn(usize, &[f64]) -> Result<Allocation, ScheduleError>,
    problem: &Problem,
) -> Result<Solved, ScheduleError> {
    let start = Instant::now();
    let allocation = solve(problem.robots, &problem.costs)?;
    Ok(Solved {
        makespan: allocation.makespan,
        assignment: allocation.assignment,
        micros: start.elapsed().as_secs_f64() * 1e6,
    })
}

fn solve(problem: &Problem) -> Result<Line, ScheduleError> {
    Ok(Line {
        lpt: timed(schedule::least_workload, problem)?,
        exact: timed(schedule::exact, problem)?,
        brute: if schedule::brute_force_accepts(problem.robots, problem.costs.len()) {
            Some(timed(schedule::brute_force, problem)?)
        } else {
            None
        },
    })
}

/// Solves every line of `input`; output lines keep the input order. Blank lines are
/// skipped. A bad line stops the run with an error naming it; lines before it are out.
pub fn run(input: &Path) -> Result<(), String> {
    let text = crate::read_input(input)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for (number, line) in text.lines().enumerate().map(|(i, l)| (i + 1, l)) {
        if line.trim().is_empty() {
            continue;
        }
        let problem: Problem =
            serde_json::from_str(line).map_err(|e| format!("{}:{number}: {e}", input.display()))?;
        let solved = solve(&problem).map_err(|e| format!("{}:{number}: {e}", input.display()))?;
        let json = serde_json::to_string(&solved).expect("results always serialize");
        writeln!(out, "{json}").map_err(|e| format!("cannot write output: {e}"))?;
    }
    Ok(())
}
