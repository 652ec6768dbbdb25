//! `forage-lab latency`: what a tick costs across processes, against the raw iceoryx2
//! floor of the same machine, measured side by side in one run.
//!
//! Each repeat runs, one after the other:
//! 1. **the raw floor**: two probe processes (`forage-lab latency-probe`) exchanging a
//!    Sensation and a Command over the team's own services (`protocol::ipc::floor`),
//!    `--ticks` times, profiled: once with the team's own wake-up (look for up to
//!    `--spin-us`, by default `protocol::ipc::DEFAULT_SPIN_US`, then sleep until the
//!    event: stages `raw` and `raw_round_trip`), once woken by events alone
//!    (`raw_event`, `raw_event_round_trip`). With `--spin-us 0` the team too is woken by
//!    events alone, the event pair is its raw floor, and the first pair is not run;
//!    With `--robots` N > 1 it also runs **the team's floor**: a ping and N echoes, the
//!    ping waiting for every echo's answer as a lockstep world waits for its robots, with
//!    the team's wake-up (`raw_team`, `raw_team_round_trip`): N + 1 processes, as many as
//!    the team, and no work in any. On a machine with fewer cores than that, this is the
//!    part of a flight that is waiting for a core.
//! 2. **the team, profiled**: a world-server and `--robots` robot-agents, every one with
//!    `--profile`;
//! 3. **the team, not profiled**, for the profile's own cost (2 and 3 swap places every
//!    other repeat, so that neither always runs first);
//! 4. **the team profiled by turns** (`--profile-by-turns`, [`PROFILE_TURN_TICKS`]):
//!    profiled for a turn of ticks, not for the next, and so on, into `repeat-K/turns/`;
//!    the world times each kind of turn. Profiled and unprofiled ticks then share one
//!    episode and one state of the machine, which runs 2 and 3 cannot: on a shared
//!    machine their speeds drift apart by more than the profile costs;
//! 5. **the same episode in-process** (`episode::run`), for what crossing processes
//!    costs a lockstep tick: the process tick period minus the in-process one.
//!
//! In realtime (`--speedup`) the clock sets the tick rate, so 3, 4 and 5 are left out
//! and the figures of interest are the flights and each robot's deadlines.
//!
//! `--out` gets `repeat-K/` (each repeat's profile: parts, trace, latency.csv and .md),
//! and over all repeats: `trace.json` (every process of every repeat, on the shared
//! clock), `latency.csv` (every stage), `latency.md` (the stages, then the repeats side by
//! side with their medians) and `latency.json`, the JSON line printed on stdout.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use telemetry::profile::{self, Report};
use world_server::scenario::ScenarioSpec;

use crate::episode::{self, RobotConfig};
use crate::output::{self, markdown_table};
use crate::processes::{self, ExtraFlags};

mod probes;

use probes::run_probes;
pub use probes::{probe, probe_process, Probe};

/// The ticks of a turn in the run profiled by turns: long enough that the switches cost
/// nothing, short enough for a dozen turns of each kind in an episode of the default
/// field.
pub const PROFILE_TURN_TICKS: u64 = 64;

/// What to measure.
#[derive(Debug, Clone)]
pub struct LatencyStudy {
    /// The field, with its robots already the team's.
    pub field: ScenarioSpec,
    pub seed: u64,
    /// At most this many ticks (the episode's time limit); it may complete earlier.
    pub ticks: u64,
    pub policy: String,
    pub budget: u32,
    /// Realtime at this speedup, or lockstep.
    pub speedup: Option<f64>,
    pub repeats: usize,
    /// The team's wake-up: how long its processes look before they sleep, µs (0: woken
    /// by events alone). The raw pair the ratios divide by waits the same way.
    pub spin_us: u64,
}

/// One repeat's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Repeat {
    pub ticks: u64,
    pub status: String,
    pub sensation_p50_us: f64,
    pub sensation_p99_us: f64,
    pub command_p99_us: f64,
    pub tick_p50_us: f64,
    pub tick_p99_us: f64,
    pub raw_p50_us: f64,
    pub raw_p99_us: f64,
    pub raw_round_trip_p50_us: f64,
    pub raw_round_trip_mean_us: f64,
    pub raw_event_p99_us: f64,
    pub raw_event_round_trip_p50_us: f64,
    pub raw_event_round_trip_mean_us: f64,
    /// The team's floor (N echoes; with one robot, the pair's floor).
    pub raw_team_p50_us: f64,
    pub raw_team_p99_us: f64,
    pub raw_team_round_trip_mean_us: f64,
    pub ticks_per_s: f64,
    pub ticks_per_s_unprofiled: f64,
    pub ticks_per_s_in_process: f64,
    /// The run profiled by turns: ticks per second in its profiled turns, and in the
    /// others.
    pub ticks_per_s_profiled_turns: f64,
    pub ticks_per_s_unprofiled_turns: f64,
    /// The profile's cost, %: the median over the run's unprofiled turns, each against
    /// the profiled turns around it.
    pub profiling_cost_pct_by_turns: f64,
    /// Realtime: ticks stepped without a robot's command, over every robot.
    pub missed_deadlines: u64,
}

impl Repeat {
    /// The lockstep cost of crossing processes, µs per tick: the unprofiled process tick
    /// period minus the in-process one.
    pub fn crossing_us(&self) -> f64 {
        1e6 / self.ticks_per_s_unprofiled - 1e6 / self.ticks_per_s_in_process
    }

    /// The profile's cost, µs per tick: the profiled tick period minus the unprofiled one.
    pub fn profiling_us_per_tick(&self) -> f64 {
        1e6 / self.ticks_per_s - 1e6 / self.ticks_per_s_unprofiled
    }

    /// The same from the run profiled by turns. Its cost is 1 − (unprofiled tick period /
    /// profiled tick period): the profiled period's share that the profile takes.
    pub fn profiling_us_per_tick_by_turns(&self) -> f64 {
        self.profiling_cost_pct_by_turns / 100.0 * 1e6 / self.ticks_per_s_profiled_turns
    }
}

/// The JSON line: medians over the repeats.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub robots: usize,
    pub policy: String,
    pub clock: String,
    /// The team's and the raw pair's wake-up, µs of looking before they sleep (0: events
    /// alone).
    pub spin_us: u64,
    pub repeats: usize,
    pub ticks: u64,
    pub sensation_p99_us: f64,
    pub raw_p99_us: f64,
    pub ratio_p99: f64,
    pub ticks_per_s: f64,
    pub ticks_per_s_unprofiled: f64,
    pub ticks_per_s_in_process: f64,
    pub raw_round_trip_p50_us: f64,
    /// The mean round trip: a tick period is a mean, so it is compared with this.
    pub raw_round_trip_mean_us: f64,
    pub raw_event_p99_us: f64,
    pub raw_event_round_trip_p50_us: f64,
    pub raw_event_round_trip_mean_us: f64,
    /// The team's floor: a ping and `robots` echoes, the team's wake-up.
    pub raw_team_p99_us: f64,
    /// Sensation p99 over the team floor's p99.
    pub ratio_p99_team: f64,
    pub raw_team_round_trip_mean_us: f64,
    pub crossing_us_per_tick: f64,
    /// Crossing per tick over the mean raw round trip (same wake-up mechanism).
    pub crossing_over_round_trip: f64,
    /// Crossing per tick over the mean raw round trip woken by events alone.
    pub crossing_over_event_round_trip: f64,
    pub profiling_overhead_pct: f64,
    /// The same, from the run profiled by turns (each repeat's median over its turns).
    pub profiling_overhead_pct_by_turns: f64,
    /// The profile's cost per tick over the messages of a tick (a sensation and a
    /// command per robot).
    pub profiling_us_per_message: f64,
    /// The same from the run profiled by turns (one episode: not the two runs' drift).
    pub profiling_us_per_message_by_turns: f64,
    pub missed_deadlines: u64,
}

/// Runs the study into `out`, prints nothing, returns the medians.
pub fn run(study: &LatencyStudy, out: &Path) -> Result<Outcome, String> {
    processes::check_binaries()?;
    let out = output::prepare(out)?;
    let mut repeats = Vec::new();
    let mut part_dirs = Vec::new();
    for index in 1..=study.repeats {
        let dir = out.join(format!("repeat-{index}"));
        // A profile directory of an earlier run would mix in its parts.
        let _ = std::fs::remove_dir_all(&dir);
        let repeat = run_repeat(study, index, &dir)?;
        part_dirs.push(dir.join(profile::PARTS_DIR));
        repeats.push(repeat);
    }
    let outcome = medians(study, &repeats);
    let table = repeats_markdown(&repeats, &outcome);
    profile::merge_into(&part_dirs, &out, &table)?;
    let json = serde_json::to_string(&outcome).map_err(|e| e.to_string())?;
    output::write(&out.join("latency.json"), &(json + "\n"))?;
    Ok(outcome)
}

fn run_repeat(study: &LatencyStudy, index: usize, dir: &Path) -> Result<Repeat, String> {
    let tag = format!("lat{index}");
    let spin = study.spin_us;
    let woken_by_events = spin == 0;
    if !woken_by_events {
        run_probes(study.ticks, spin, 1, dir, &format!("{tag}s"))?;
    }
    run_probes(study.ticks, 0, 1, dir, &format!("{tag}e"))?;
    let team_size = study.field.robots.len();
    // The team's floor: a ping and N echoes, with the team's wake-up.
    let team_floor = team_size > 1;
    if team_floor {
        run_probes(study.ticks, spin, team_size, dir, &format!("{tag}t"))?;
    }
    let robots = RobotConfig {
        policy: study.policy.clone(),
        budget: study.budget,
        brain_seed: 0,
        ..RobotConfig::default()
    };
    let mut clock = Vec::new();
    if let Some(speedup) = study.speedup {
        clock = vec![
            "--realtime".into(),
            "--speedup".into(),
            speedup.to_string().into(),
        ];
    }
    let wake_up: Vec<std::ffi::OsString> = vec!["--spin-us".into(), spin.to_string().into()];
    let profiled = ExtraFlags {
        world: [
            clock.clone(),
            wake_up.clone(),
            vec!["--profile".into(), dir.as_os_str().to_owned()],
        ]
        .concat(),
        robot: [
            wake_up.clone(),
            vec!["--profile".into(), dir.as_os_str().to_owned()],
        ]
        .concat(),
    };
    let turns_dir = dir.join("turns");
    let turn_flags = |profile: &Path| -> Vec<std::ffi::OsString> {
        vec![
            "--profile".into(),
            profile.as_os_str().to_owned(),
            "--profile-by-turns".into(),
            PROFILE_TURN_TICKS.to_string().into(),
        ]
    };
    let by_turns = ExtraFlags {
        world: [wake_up.clone(), turn_flags(&turns_dir)].concat(),
        robot: [wake_up.clone(), turn_flags(&turns_dir)].concat(),
    };
    let plain = ExtraFlags {
        world: [clock, wake_up.clone()].concat(),
        robot: wake_up,
    };
    let spec = &study.field;
    let run = |flags: &ExtraFlags, what: &str| {
        processes::run_with(spec, study.seed, &robots, &format!("{tag}{what}"), flags)
    };
    // In realtime the clock sets the ticks per second: only the profiled run is made.
    let lockstep = study.speedup.is_none();
    let (with_profile, without) = if !lockstep {
        (run(&profiled, "p")?, None)
    } else if index % 2 == 1 {
        let a = run(&profiled, "p")?;
        (a, Some(run(&plain, "u")?))
    } else {
        let b = run(&plain, "u")?;
        (run(&profiled, "p")?, Some(b))
    };
    let (profiled_turns, unprofiled_turns, turn_cost) = if lockstep {
        let turned = run(&by_turns, "t")?;
        let turns = profile::merge(&turns_dir)?;
        // A run that ended otherwise (a robot declared dead on a loaded host, say) is not
        // the same episode: its figures are left out of this repeat, not the study.
        let comparable = turned.status == with_profile.status && turned.ticks == with_profile.ticks;
        let parameter = |name: &str| {
            turns
                .parameters
                .iter()
                .find(|(n, _)| n == name)
                .and_then(|(_, v)| v.parse::<f64>().ok())
                .filter(|_| comparable)
                .unwrap_or(f64::NAN)
        };
        (
            parameter("ticks_per_s_profiled_turns"),
            parameter("ticks_per_s_unprofiled_turns"),
            parameter("profile_cost_pct_by_turns"),
        )
    } else {
        (f64::NAN, f64::NAN, f64::NAN)
    };
    let ticks_per_s_in_process = if lockstep {
        let started = Instant::now();
        let in_process = episode::run(spec.build(study.seed), &robots)?;
        in_process.summary.ticks as f64 / started.elapsed().as_secs_f64()
    } else {
        f64::NAN
    };
    let report = profile::merge(dir)?;
    let stage = |name: &str| report.stage(name).cloned();
    let figure =
        |name: &str, f: fn(&profile::StageStats) -> f64| stage(name).map_or(f64::NAN, |s| f(&s));
    // The pair's floor with the team's wake-up; with one robot the team's floor is the
    // pair's.
    let (raw_one_way, raw_round_trip) = if woken_by_events {
        ("raw_event", "raw_event_round_trip")
    } else {
        ("raw", "raw_round_trip")
    };
    let (team_one_way, team_round_trip) = if team_floor {
        ("raw_team", "raw_team_round_trip")
    } else {
        (raw_one_way, raw_round_trip)
    };
    Ok(Repeat {
        ticks: with_profile.ticks,
        status: with_profile.status.clone(),
        sensation_p50_us: figure("sensation", |s| s.p50_us),
        sensation_p99_us: figure("sensation", |s| s.p99_us),
        command_p99_us: figure("command", |s| s.p99_us),
        tick_p50_us: figure("tick", |s| s.p50_us),
        tick_p99_us: figure("tick", |s| s.p99_us),
        raw_p50_us: figure(raw_one_way, |s| s.p50_us),
        raw_p99_us: figure(raw_one_way, |s| s.p99_us),
        raw_round_trip_p50_us: figure(raw_round_trip, |s| s.p50_us),
        raw_round_trip_mean_us: figure(raw_round_trip, |s| s.mean_us),
        raw_event_p99_us: figure("raw_event", |s| s.p99_us),
        raw_event_round_trip_p50_us: figure("raw_event_round_trip", |s| s.p50_us),
        raw_event_round_trip_mean_us: figure("raw_event_round_trip", |s| s.mean_us),
        raw_team_p50_us: figure(team_one_way, |s| s.p50_us),
        raw_team_p99_us: figure(team_one_way, |s| s.p99_us),
        raw_team_round_trip_mean_us: figure(team_round_trip, |s| s.mean_us),
        ticks_per_s: with_profile.ticks_per_s.unwrap_or(f64::NAN),
        ticks_per_s_unprofiled: without.and_then(|s| s.ticks_per_s).unwrap_or(f64::NAN),
        ticks_per_s_in_process,
        ticks_per_s_profiled_turns: profiled_turns,
        ticks_per_s_unprofiled_turns: unprofiled_turns,
        profiling_cost_pct_by_turns: turn_cost,
        missed_deadlines: missed(&report),
    })
}

fn missed(report: &Report) -> u64 {
    report.deadlines.iter().map(|d| d.missed).sum()
}

fn medians(study: &LatencyStudy, repeats: &[Repeat]) -> Outcome {
    let m = |f: fn(&Repeat) -> f64| {
        crate::stats::finite_quantile(repeats.iter().map(f), 0.5).unwrap_or(f64::NAN)
    };
    let robots = study.field.robots.len();
    let profiling_us = m(Repeat::profiling_us_per_tick);
    let tps = m(|r| r.ticks_per_s);
    let tps_plain = m(|r| r.ticks_per_s_unprofiled);
    Outcome {
        robots,
        policy: study.policy.clone(),
        clock: match study.speedup {
            None => "lockstep".into(),
            Some(s) => format!("realtime x{s}"),
        },
        spin_us: study.spin_us,
        repeats: repeats.len(),
        ticks: repeats.iter().map(|r| r.ticks).max().unwrap_or(0),
        sensation_p99_us: m(|r| r.sensation_p99_us),
        raw_p99_us: m(|r| r.raw_p99_us),
        ratio_p99: m(|r| r.sensation_p99_us / r.raw_p99_us),
        ticks_per_s: tps,
        ticks_per_s_unprofiled: tps_plain,
        ticks_per_s_in_process: m(|r| r.ticks_per_s_in_process),
        raw_round_trip_p50_us: m(|r| r.raw_round_trip_p50_us),
        raw_round_trip_mean_us: m(|r| r.raw_round_trip_mean_us),
        raw_event_p99_us: m(|r| r.raw_event_p99_us),
        raw_event_round_trip_p50_us: m(|r| r.raw_event_round_trip_p50_us),
        raw_event_round_trip_mean_us: m(|r| r.raw_event_round_trip_mean_us),
        raw_team_p99_us: m(|r| r.raw_team_p99_us),
        ratio_p99_team: m(|r| r.sensation_p99_us / r.raw_team_p99_us),
        raw_team_round_trip_mean_us: m(|r| r.raw_team_round_trip_mean_us),
        crossing_us_per_tick: m(Repeat::crossing_us),
        crossing_over_round_trip: m(|r| r.crossing_us() / r.raw_round_trip_mean_us),
        crossing_over_event_round_trip: m(|r| r.crossing_us() / r.raw_event_round_trip_mean_us),
        profiling_overhead_pct: m(|r| 100.0 * (1.0 - r.ticks_per_s / r.ticks_per_s_unprofiled)),
        profiling_overhead_pct_by_turns: m(|r| r.profiling_cost_pct_by_turns),
        profiling_us_per_message: profiling_us / (2 * robots) as f64,
        profiling_us_per_message_by_turns: m(Repeat::profiling_us_per_tick_by_turns)
            / (2 * robots) as f64,
        missed_deadlines: repeats.iter().map(|r| r.missed_deadlines).sum(),
    }
}

fn repeats_markdown(repeats: &[Repeat], outcome: &Outcome) -> String {
    let f = |v: f64| format!("{v:.1}");
    let k = |v: f64| format!("{v:.0}");
    let header = [
        "repeat",
        "ticks",
        "sensation p99",
        "raw p99",
        "team floor p99",
        "raw RT p50",
        "raw RT mean",
        "event RT p50",
        "event RT mean",
        "tick p50",
        "ticks/s profiled",
        "ticks/s",
        "ticks/s in-process",
        "turns: profiled ticks/s",
        "turns: unprofiled ticks/s",
        "turns: cost %",
        "crossing µs/tick",
        "missed",
    ];
    let mut rows: Vec<Vec<String>> = repeats
        .iter()
        .enumerate()
        .map(|(i, r)| {
            vec![
                (i + 1).to_string(),
                r.ticks.to_string(),
                f(r.sensation_p99_us),
                f(r.raw_p99_us),
                f(r.raw_team_p99_us),
                f(r.raw_round_trip_p50_us),
                f(r.raw_round_trip_mean_us),
                f(r.raw_event_round_trip_p50_us),
                f(r.raw_event_round_trip_mean_us),
                f(r.tick_p50_us),
                k(r.ticks_per_s),
                k(r.ticks_per_s_unprofiled),
                k(r.ticks_per_s_in_process),
                k(r.ticks_per_s_profiled_turns),
                k(r.ticks_per_s_unprofiled_turns),
                f(r.profiling_cost_pct_by_turns),
                f(r.crossing_us()),
                r.missed_deadlines.to_string(),
            ]
        })
        .collect();
    let o = outcome;
    rows.push(vec![
        "**median**".into(),
        o.ticks.to_string(),
        f(o.sensation_p99_us),
        f(o.raw_p99_us),
        f(o.raw_team_p99_us),
        f(o.raw_round_trip_p50_us),
        f(o.raw_round_trip_mean_us),
        f(o.raw_event_round_trip_p50_us),
        f(o.raw_event_round_trip_mean_us),
        String::new(),
        k(o.ticks_per_s),
        k(o.ticks_per_s_unprofiled),
        k(o.ticks_per_s_in_process),
        String::new(),
        String::new(),
        f(o.profiling_overhead_pct_by_turns),
        f(o.crossing_us_per_tick),
        o.missed_deadlines.to_string(),
    ]);
    format!(
        "\n## Side by side, per repeat (µs)\n\n{robots} robots, policy {policy}, {clock}. \
         \"raw\" is the floor: a Sensation-sized sample between two processes over the \
         team's own iceoryx2 services, with the team's wake-up ({wake_up}); \"event\" \
         the same woken by events alone; \"team floor\" a ping and {robots} echoes (the \
         team's processes, no work in any), the team's wake-up. RT = round trip. Crossing = the process tick period (not profiled) minus the \
         in-process one.\n\n{table}\n\
         Medians: sensation p99 / raw p99 = {ratio:.2}, / team floor p99 = {ratio_team:.2}; \
         crossing / raw RT mean = \
         {crossing:.2}, / event RT mean = {event:.2}; profiling costs {pct:.1} % of \
         ticks/s, {msg:.2} µs per message (runs side by side); {turns:.1} % within one \
         episode profiled by turns of {turn_ticks} ticks (the median over its unprofiled \
         turns, each against the profiled turns around it).\n",
        robots = o.robots,
        policy = o.policy,
        clock = o.clock,
        wake_up = if o.spin_us == 0 {
            "woken by events alone".to_string()
        } else {
            format!("look for up to {} µs, then sleep until the event", o.spin_us)
        },
        table = markdown_table(&header, &rows),
        ratio = o.ratio_p99,
        ratio_team = o.ratio_p99_team,
        crossing = o.crossing_over_round_trip,
        event = o.crossing_over_event_round_trip,
        pct = o.profiling_overhead_pct,
        msg = o.profiling_us_per_message,
        turns = o.profiling_overhead_pct_by_turns,
        turn_ticks = PROFILE_TURN_TICKS,
    )
}
