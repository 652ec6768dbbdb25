//! The raw iceoryx2 floor of a tick: two processes exchanging a Sensation and a Command
//! over the team's own services and wake-ups, with nothing else in between (no world, no
//! validation, no policy). What a tick costs above this is the team's own overhead.
//!
//! The [`ping`] side stands where the world-server does: it loans and publishes a
//! [`Sensation`], notifies the sensation event, then looks for the answer for up to
//! `spin` (yielding between looks, as a lockstep world does: `--spin-us`) before it
//! waits on the command event's listener (`timed_wait`). The [`echo`] side stands where a
//! robot does: it looks for a sensation for up to `spin` before it sleeps on the
//! sensation event (`wait_for_sensation`), takes the newest sample, and answers with a
//! [`Command`] (`send_copy`) and a notification. The sensation's stamp carries the
//! round's tick and send time; the command's, the echo's. With a zero `spin` both sides
//! only sleep and are woken by events.
//!
//! With several echoes (`echoes` > 1, echo K standing where robot K does, on robot K's
//! command service) the ping waits for every echo's answer, as a lockstep world waits for
//! every robot's: the floor of a team of that many processes, with no work in any.

use std::time::{Duration, Instant};

use super::{
    command_event, command_service, ipc_error, node, sensation_event, sensation_service,
    spin_until, termination_requested, wait_for_sensation, IpcError,
};
use crate::clock::monotonic_ns;
use crate::messages::{Command, Sensation};
use crate::names::Namespace;
use crate::Stamp;

/// The tick that tells the echo to stop.
const STOP: u64 = u64::MAX;
/// How long the ping waits for the echo to come up, and either side for the other.
const PATIENCE: Duration = Duration::from_secs(30);
/// How often the ping looks again while it waits for an answer.
const RETRY: Duration = Duration::from_millis(20);

/// Runs `rounds` exchanges against `echoes` [`echo`]es in `namespace`, robots 0 to
/// `echoes` − 1 (after a first one that waits for every echo to be up), calling
/// `round_trip(sent_ns, answered_ns)` for each: the sensation's send time and when the
/// last echo's answer was taken. Tells the echoes to stop at the end. `echoes` is in
/// `1..=MAX_ROBOTS` (the caller checks its flags: `forage-lab latency-probe`).
pub fn ping(
    namespace: &Namespace,
    rounds: u64,
    echoes: usize,
    spin: Duration,
    mut round_trip: impl FnMut(u64, u64),
) -> Result<(), IpcError> {
    let node = node(namespace, &namespace.world_node())?;
    let publisher = sensation_service(&node, namespace)?
        .publisher_builder()
        .create()
        .map_err(|e| ipc_error("create the ping's publisher")(&e))?;
    let wake = sensation_event(&node, namespace)?
        .notifier_builder()
        .create()
        .map_err(|e| ipc_error("create the ping's notifier")(&e))?;
    let answers = (0..echoes)
        .map(|robot| {
            command_service(&node, namespace, robot)?
                .subscriber_builder()
                .create()
                .map_err(|e| ipc_error("create the ping's subscriber")(&e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let any_answer = || answers.iter().any(|a| a.has_samples().unwrap_or(true));
    let answered = command_event(&node, namespace)?
        .listener_builder()
        .create()
        .map_err(|e| ipc_error("create the ping's listener")(&e))?;
    let send = |tick: u64| -> Result<u64, IpcError> {
        let mut sensation = Sensation::default();
        let sent_ns = monotonic_ns();
        sensation.stamp = Stamp {
            tick,
            monotonic_ns: sent_ns,
        };
        let sample = publisher
            .loan_uninit()
            .map_err(|e| ipc_error("loan a ping sample")(&e))?;
        sample
            .write_payload(sensation)
            .send()
            .map_err(|e| ipc_error("send a ping")(&e))?;
        wake.notify()
            .map_err(|e| ipc_error("notify the echo")(&e))?;
        Ok(sent_ns)
    };
    // The echoes are told to stop however the rounds end: else each would wait out its
    // patience.
    let mut rounds_run = || -> Result<(), IpcError> {
        let mut heard = vec![false; echoes];
        for tick in 0..=rounds {
            let started = Instant::now();
            let mut resent = started;
            let sent_ns = send(tick)?;
            heard.fill(false);
            let take_answers = |heard: &mut [bool]| -> Result<bool, IpcError> {
                for (answers, heard) in answers.iter().zip(heard.iter_mut()) {
                    while let Some(sample) = answers
                        .receive()
                        .map_err(|e| ipc_error("receive an echo")(&e))?
                    {
                        *heard |= sample.payload().stamp.tick == tick;
                    }
                }
                Ok(heard.iter().all(|&h| h))
            };
            if tick > 0 {
                // Each look takes what came, until every echo answered or the spin is over.
                let mut failed = None;
                spin_until(spin, || {
                    any_answer()
                        && take_answers(&mut heard).unwrap_or_else(|e| {
                            failed = Some(e);
                            true
                        })
                });
                if let Some(e) = failed {
                    return Err(e);
                }
            }
            loop {
                if !heard.iter().all(|&h| h) {
                    answered
                        .timed_wait(|_| {}, RETRY)
                        .map_err(|e| ipc_error("wait for the echo")(&e))?;
                }
                if take_answers(&mut heard)? {
                    // Round 0 only finds the echo up.
                    if tick > 0 {
                        round_trip(sent_ns, monotonic_ns());
                    }
                    break;
                }
                if started.elapsed() > PATIENCE {
                    return Err(IpcError {
                        what: "wait for the echo".into(),
                        detail: format!("no answer to round {tick} in {PATIENCE:?}"),
                    });
                }
                // An echo may have subscribed after the first one: sent again, at most
                // every RETRY (each answer of an echo already up wakes the ping).
                if tick == 0 && resent.elapsed() >= RETRY {
                    send(0)?;
                    resent = Instant::now();
                }
            }
        }
        Ok(())
    };
    let rounds = rounds_run();
    let stopped = send(STOP).map(|_| ());
    rounds.and(stopped)
}

/// Answers a [`ping`] in `namespace` as robot `robot` until it says stop (or a
/// SIGINT/SIGTERM, or nothing for 30 s), calling `flight(sent_ns, taken_ns)` for every
/// sensation of a round: its stamp and when it was taken. Returns the rounds answered.
/// `robot` is below `MAX_ROBOTS` (the caller checks its flags).
pub fn echo(
    namespace: &Namespace,
    robot: usize,
    spin: Duration,
    mut flight: impl FnMut(u64, u64),
) -> Result<u64, IpcError> {
    let node = node(namespace, &namespace.robot_node(robot))?;
    let sensations = sensation_service(&node, namespace)?
        .subscriber_builder()
        .create()
        .map_err(|e| ipc_error("create the echo's subscriber")(&e))?;
    let answers = command_service(&node, namespace, robot)?
        .publisher_builder()
        .create()
        .map_err(|e| ipc_error("create the echo's publisher")(&e))?;
    let answered = command_event(&node, namespace)?
        .notifier_builder()
        .create()
        .map_err(|e| ipc_error("create the echo's notifier")(&e))?;
    let wake = sensation_event(&node, namespace)?
        .listener_builder()
        .create()
        .map_err(|e| ipc_error("create the echo's listener")(&e))?;
    // iceoryx2's SIGINT/SIGTERM handler, in place before the first signal.
    if termination_requested(&node) {
        return Ok(0);
    }
    let mut rounds = 0;
    let mut last_heard = Instant::now();
    loop {
        // Round 0 only finds the ping up: no look before it.
        let look = if rounds > 0 { spin } else { Duration::ZERO };
        if wait_for_sensation(&node, &wake, &sensations, look, RETRY * 5)? {
            return Ok(rounds);
        }
        let mut newest = None;
        while let Some(sample) = sensations
            .receive()
            .map_err(|e| ipc_error("receive a ping")(&e))?
        {
            newest = Some(sample.payload().stamp);
        }
        let Some(stamp) = newest else {
            if last_heard.elapsed() > PATIENCE {
                return Ok(rounds);
            }
            continue;
        };
        let taken_ns = monotonic_ns();
        last_heard = Instant::now();
        if stamp.tick == STOP {
            return Ok(rounds);
        }
        if stamp.tick > 0 {
            flight(stamp.monotonic_ns, taken_ns);
            rounds += 1;
        }
        let mut command = Command::drive(robot, [0.0; 2]);
        command.stamp = Stamp {
            tick: stamp.tick,
            monotonic_ns: monotonic_ns(),
        };
        answers
            .send_copy(command)
            .map_err(|e| ipc_error("send an echo")(&e))?;
        answered
            .notify()
            .map_err(|e| ipc_error("notify the ping")(&e))?;
    }
}
