//! World side of the link faults: [`CommandSchedule`] decides at which tick each admitted
//! command applies, if at all. Every command still reaches the world (lockstep hears every
//! answer); a tick with no command for a robot is "no change": the world keeps that
//! robot's last drive.

use serde::{Deserialize, Serialize};

use super::spec::{Direction, Fault, FaultCounts, LinkFaults, HISTORY_TICKS};
use crate::validate::ValidCommand;

/// Which of several commands due for a robot at one tick applies: the higher precedence,
/// then the later arrival. A duplicate's copy only fills a tick nothing else fills; a
/// reordered command arrived after the next one, so it wins over it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
enum Precedence {
    Copy,
    InOrder,
    Reordered,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Pending {
    due: u64,
    precedence: Precedence,
    /// The admission's number: later arrivals win at equal precedence.
    arrival: u64,
    command: ValidCommand,
}

impl Pending {
    fn outranks(&self, other: &Pending) -> bool {
        (self.precedence, self.arrival) > (other.precedence, other.arrival)
    }
}

/// The world's command faults: which admitted command applies at which tick.
///
/// Each robot has a ring of [`HISTORY_TICKS`] slots indexed by due tick, each holding
/// the one command that would win there: a loser can never win later, since a slot's
/// winner only changes to a command that outranks it. Memory is thus at most
/// `robots × HISTORY_TICKS` commands. It serializes: a world snapshot keeps the commands
/// still on their way.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CommandSchedule {
    faults: LinkFaults,
    slots: Vec<[Option<Pending>; HISTORY_TICKS]>,
    arrivals: u64,
    counts: FaultCounts,
}

impl CommandSchedule {
    pub fn new(robots: usize, faults: LinkFaults) -> Self {
        Self {
            faults,
            slots: (0..robots).map(|_| std::array::from_fn(|_| None)).collect(),
            arrivals: 0,
            counts: FaultCounts::default(),
        }
    }

    /// Takes robot `robot`'s admitted command while the world collects commands for
    /// `tick_now` (the tick it steps next), draws its fault for `(Command, robot,
    /// command.stamp.tick)` and schedules it. It would apply at its own tick, or at
    /// `tick_now` if that is later (realtime admits stamps a few ticks old); a delay,
    /// duplicate or reorder counts from there. `tick_now` never decreases.
    ///
    /// # Panics
    ///
    /// If `robot` is not below the schedule's number of robots (the world admits no
    /// command of a robot outside its arena).
    pub fn admit(&mut self, robot: usize, tick_now: u64, command: ValidCommand) -> Fault {
        let fault = self
            .faults
            .draw(Direction::Command, robot, command.stamp.tick);
        self.schedule(robot, tick_now, command, fault);
        fault
    }

    /// Schedules a command under a given fault.
    fn schedule(&mut self, robot: usize, tick_now: u64, command: ValidCommand, fault: Fault) {
        self.counts.record(fault);
        let base = command.stamp.tick.max(tick_now);
        let arrival = self.arrivals;
        self.arrivals += 1;
        for (offset, precedence) in placements(fault).into_iter().flatten() {
            let pending = Pending {
                due: base + offset,
                precedence,
                arrival,
                command: command.clone(),
            };
            self.offer(robot, pending);
        }
    }

    /// Keeps `pending` in its slot if it wins there. A slot holding another tick holds
    /// one at least [`HISTORY_TICKS`] older, already stepped: it is stale.
    fn offer(&mut self, robot: usize, pending: Pending) {
        let slot = &mut self.slots[robot][ring_index(pending.due)];
        let keep_old = slot
            .as_ref()
            .is_some_and(|old| old.due == pending.due && !pending.outranks(old));
        if !keep_old {
            *slot = Some(pending);
        }
    }

    /// What applies when the world steps `tick`, indexed by robot: `None` is "no change"
    /// (the world keeps the robot's last drive). Taken once; what was due earlier and
    /// never taken is dropped.
    pub fn due(&mut self, tick: u64) -> Vec<Option<ValidCommand>> {
        self.slots
            .iter_mut()
            .map(|ring| take_due(&mut ring[ring_index(tick)], tick))
            .collect()
    }

    /// Forgets every pending command of `robot` (one declared dead).
    pub fn forget(&mut self, robot: usize) {
        if let Some(ring) = self.slots.get_mut(robot) {
            ring.fill(None);
        }
    }

    /// The commands waiting to apply, stale ones included (at most
    /// `robots × HISTORY_TICKS`).
    pub fn pending(&self) -> usize {
        self.slots.iter().flatten().flatten().count()
    }

    pub fn robots(&self) -> usize {
        self.slots.len()
    }

    pub fn faults(&self) -> &LinkFaults {
        &self.faults
    }

    /// The faults drawn so far (a duplicate's copy or a delayed command that lost at its
    /// tick still counts: it was injected).
    pub fn counts(&self) -> FaultCounts {
        self.counts
    }
}

/// Where a command under `fault` goes: up to two (ticks after its base tick, precedence).
fn placements(fault: Fault) -> [Option<(u64, Precedence)>; 2] {
    match fault {
        Fault::None => [Some((0, Precedence::InOrder)), None],
        Fault::Drop => [None, None],
        Fault::Delay(ticks) => [Some((ticks, Precedence::InOrder)), None],
        Fault::Duplicate => [Some((0, Precedence::InOrder)), Some((1, Precedence::Copy))],
        Fault::Reorder => [Some((1, Precedence::Reordered)), None],
    }
}

fn ring_index(tick: u64) -> usize {
    (tick % HISTORY_TICKS as u64) as usize
}

/// The slot's command if it is due at `tick`; a later one stays, a stale one goes.
fn take_due(slot: &mut Option<Pending>, tick: u64) -> Option<ValidCommand> {
    match slot.take() {
        Some(pending) if pending.due == tick => Some(pending.command),
        Some(pending) if pending.due > tick => {
            *slot = Some(pending);
            None
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::spec::hash_words;
    use crate::validate::validate_command;
    use crate::Command;

    fn command(robot: usize, tick: u64) -> ValidCommand {
        let mut command = Command::drive(robot, [0.01 * tick as f32, 0.0]);
        command.stamp.tick = tick;
        validate_command(&command, robot, 0).unwrap()
    }

    /// The ticks of the commands that apply at `tick`, by robot.
    fn applied(schedule: &mut CommandSchedule, tick: u64) -> Vec<Option<u64>> {
        let due = schedule.due(tick);
        due.iter()
            .map(|c| c.as_ref().map(|c| c.stamp.tick))
            .collect()
    }

    /// One robot whose command of each tick suffers the given fault (`None`: it sent none).
    fn one_robot(faults: &[(u64, Option<Fault>)], ticks: u64) -> Vec<Option<u64>> {
        let mut schedule = CommandSchedule::new(1, LinkFaults::default());
        (0..ticks)
            .map(|tick| {
                let fault = faults.iter().find(|(t, _)| *t == tick).map(|(_, f)| *f);
                if let Some(fault) = fault.unwrap_or(Some(Fault::None)) {
                    schedule.schedule(0, tick, command(0, tick), fault);
                }
                applied(&mut schedule, tick)[0]
            })
            .collect()
    }

    #[test]
    fn without_faults_every_command_applies_at_its_own_tick() {
        let mut schedule = CommandSchedule::new(3, LinkFaults::default());
        for tick in 0..50 {
            for robot in 0..3 {
                assert_eq!(
                    schedule.admit(robot, tick, command(robot, tick)),
                    Fault::None
                );
            }
            let due = schedule.due(tick);
            assert_eq!(due.len(), 3);
            for (robot, command) in due.into_iter().enumerate() {
                assert_eq!(command, Some(self::command(robot, tick)));
            }
        }
        assert_eq!(schedule.counts(), FaultCounts::default());
        assert_eq!(schedule.robots(), 3);
    }

    #[test]
    fn a_dropped_command_never_applies() {
        let one_dropped = one_robot(&[(2, Some(Fault::Drop))], 5);
        assert_eq!(one_dropped, [Some(0), Some(1), None, Some(3), Some(4)]);
        let mut schedule = CommandSchedule::new(1, LinkFaults::parse("drop=1").unwrap());
        for tick in 0..20 {
            assert_eq!(schedule.admit(0, tick, command(0, tick)), Fault::Drop);
            assert_eq!(applied(&mut schedule, tick), [None]);
        }
        assert_eq!(schedule.counts().dropped, 20);
    }

    #[test]
    fn a_delayed_command_applies_d_ticks_later_unless_a_fresher_one_is_due() {
        // Tick 1's command is 2 ticks late: at tick 3 it meets tick 3's own, fresher.
        let applied = one_robot(&[(1, Some(Fault::Delay(2))), (3, None)], 5);
        assert_eq!(applied, [Some(0), None, Some(2), Some(1), Some(4)]);
        let fresh_wins = one_robot(&[(1, Some(Fault::Delay(2)))], 5);
        assert_eq!(fresh_wins, [Some(0), None, Some(2), Some(3), Some(4)]);
        // Two delayed commands due at one tick: the later sent arrived last.
        let late = [
            (1, Some(Fault::Delay(3))),
            (2, Some(Fault::Delay(2))),
            (4, None),
        ];
        assert_eq!(one_robot(&late, 5), [Some(0), None, None, Some(3), Some(2)]);
        let longest = one_robot(&[(0, Some(Fault::Delay(16))), (16, None)], 18);
        assert_eq!(longest[16], Some(0));
    }

    #[test]
    fn a_duplicate_applies_again_next_tick_only_if_nothing_else_is_due() {
        let copy_loses = one_robot(&[(1, Some(Fault::Duplicate))], 4);
        assert_eq!(copy_loses, [Some(0), Some(1), Some(2), Some(3)]);
        let copy_fills = one_robot(&[(1, Some(Fault::Duplicate)), (2, Some(Fault::Drop))], 4);
        assert_eq!(copy_fills, [Some(0), Some(1), Some(1), Some(3)]);
        let silent = one_robot(&[(1, Some(Fault::Duplicate)), (2, None)], 4);
        assert_eq!(silent, [Some(0), Some(1), Some(1), Some(3)]);
        // A delayed command due at the copy's tick wins over the copy.
        let delayed = [
            (0, Some(Fault::Delay(2))),
            (1, Some(Fault::Duplicate)),
            (2, None),
        ];
        assert_eq!(one_robot(&delayed, 4), [None, Some(1), Some(0), Some(3)]);
    }

    #[test]
    fn a_reordered_command_applies_next_tick_and_wins_there() {
        let applied = one_robot(&[(1, Some(Fault::Reorder))], 4);
        assert_eq!(applied, [Some(0), None, Some(1), Some(3)]);
        // It wins over a delayed command due at the same tick too.
        let over_delayed = [
            (0, Some(Fault::Delay(2))),
            (1, Some(Fault::Reorder)),
            (2, None),
        ];
        assert_eq!(one_robot(&over_delayed, 4), [None, None, Some(1), Some(3)]);
        // Two in a row: each lands one tick late.
        let twice = [(1, Some(Fault::Reorder)), (2, Some(Fault::Reorder))];
        assert_eq!(one_robot(&twice, 4), [Some(0), None, Some(1), Some(2)]);
    }

    #[test]
    fn robots_are_scheduled_apart_and_counted() {
        let mut schedule = CommandSchedule::new(2, LinkFaults::default());
        schedule.schedule(0, 0, command(0, 0), Fault::Delay(1));
        schedule.schedule(1, 0, command(1, 0), Fault::Duplicate);
        assert_eq!(applied(&mut schedule, 0), [None, Some(0)]);
        schedule.schedule(0, 1, command(0, 1), Fault::Reorder);
        schedule.schedule(1, 1, command(1, 1), Fault::Drop);
        assert_eq!(applied(&mut schedule, 1), [Some(0), Some(0)]);
        assert_eq!(applied(&mut schedule, 2), [Some(1), None]);
        let expected = FaultCounts {
            dropped: 1,
            delayed: 1,
            duplicated: 1,
            reordered: 1,
        };
        assert_eq!(schedule.counts(), expected);
        assert_eq!(expected.total(), 4);
    }

    #[test]
    fn a_command_stamped_behind_the_world_counts_from_the_current_tick() {
        let mut schedule = CommandSchedule::new(1, LinkFaults::default());
        schedule.schedule(0, 10, command(0, 8), Fault::None);
        assert_eq!(applied(&mut schedule, 10), [Some(8)]);
        schedule.schedule(0, 11, command(0, 9), Fault::Delay(2));
        assert_eq!(applied(&mut schedule, 11), [None]);
        assert_eq!(applied(&mut schedule, 12), [None]);
        assert_eq!(applied(&mut schedule, 13), [Some(9)]);
    }

    #[test]
    fn commands_never_taken_are_dropped_and_dead_robots_forgotten() {
        let mut schedule = CommandSchedule::new(2, LinkFaults::default());
        schedule.schedule(0, 5, command(0, 5), Fault::None);
        // The world never stepped tick 5 with it: it is stale from then on.
        assert_eq!(applied(&mut schedule, 6), [None, None]);
        assert_eq!(
            applied(&mut schedule, 5 + HISTORY_TICKS as u64),
            [None, None]
        );
        assert_eq!(schedule.pending(), 0);
        schedule.schedule(1, 6, command(1, 6), Fault::Delay(3));
        schedule.schedule(0, 6, command(0, 6), Fault::Delay(3));
        schedule.forget(1);
        assert_eq!(schedule.pending(), 1);
        assert_eq!(applied(&mut schedule, 9), [Some(6), None]);
    }

    #[test]
    fn admitting_draws_the_commands_fault_and_memory_stays_bounded() {
        let faults = LinkFaults::parse(
            "drop=0.1,delay=0.4,delay-ticks=1-16,duplicate=0.2,reorder=0.2,seed=3",
        )
        .unwrap();
        let robots = 4;
        let mut schedule = CommandSchedule::new(robots, faults.clone());
        let mut drawn = FaultCounts::default();
        for tick in 0..3_000 {
            for robot in 0..robots {
                let fault = schedule.admit(robot, tick, command(robot, tick));
                assert_eq!(fault, faults.draw(Direction::Command, robot, tick));
                drawn.record(fault);
            }
            assert!(schedule.pending() <= robots * HISTORY_TICKS);
            // Some ticks the world is not asked (entries go stale): still bounded.
            if tick % 7 != 0 {
                schedule.due(tick);
            }
        }
        assert_eq!(schedule.counts(), drawn);
        assert!(drawn.total() > 2_000);
    }

    /// Every command kept, the winner chosen when due: what the ring must agree with.
    #[derive(Default)]
    struct Reference {
        entries: Vec<(u64, u8, u64, ValidCommand)>,
        arrivals: u64,
    }

    impl Reference {
        fn schedule(&mut self, tick: u64, command: ValidCommand, fault: Fault) {
            let (arrival, t) = (self.arrivals, tick);
            self.arrivals += 1;
            let mut at = |due, rank| self.entries.push((due, rank, arrival, command.clone()));
            match fault {
                Fault::None => at(t, 1),
                Fault::Drop => {}
                Fault::Delay(d) => at(t + d, 1),
                Fault::Duplicate => {
                    at(t, 1);
                    at(t + 1, 0);
                }
                Fault::Reorder => at(t + 1, 2),
            }
        }

        fn due(&mut self, tick: u64) -> Option<u64> {
            let winner = self
                .entries
                .iter()
                .filter(|e| e.0 == tick)
                .max_by_key(|e| (e.1, e.2))
                .map(|e| e.3.stamp.tick);
            self.entries.retain(|e| e.0 > tick);
            winner
        }
    }

    #[test]
    fn the_schedule_agrees_with_keeping_every_command() {
        let faults = LinkFaults::parse(
            "drop=0.15,delay=0.3,delay-ticks=1-5,duplicate=0.2,reorder=0.2,seed=11",
        )
        .unwrap();
        let mut schedule = CommandSchedule::new(1, faults.clone());
        let mut reference = Reference::default();
        for tick in 0..5_000 {
            // Some ticks the robot sends nothing.
            if hash_words([tick]) % 5 != 0 {
                let fault = schedule.admit(0, tick, command(0, tick));
                reference.schedule(tick, command(0, tick), fault);
            }
            assert_eq!(
                applied(&mut schedule, tick)[0],
                reference.due(tick),
                "tick {tick}"
            );
        }
    }
}
