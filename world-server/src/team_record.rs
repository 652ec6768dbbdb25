//! What the world keeps of the team channel: the policies the robots announced, every
//! plan digest, the goal switches announced in time, the messages dropped (by reason),
//! the messages lost (gaps in each sender's sequence numbers) and each robot's traffic
//! (messages and encoded bytes, by type), for the summary. The
//! world-server and the in-process experiments record through this same type, so their
//! summaries agree.

use std::collections::BTreeMap;

use protocol::team::{TeamBody, TeamMessage};

use crate::summary::{GoalSwitchRecord, PlanRecord, TeamBytes, TeamRejections};

/// The most messages one gap in a sender's sequence counts as lost: far more than a
/// team could send between two reads of the world (robots send a few per plan).
const MAX_GAP: u64 = 1 << 16;

#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub struct TeamRecord {
    policies: Vec<String>,
    plans: Vec<PlanRecord>,
    goal_switches: Vec<GoalSwitchRecord>,
    rejected: TeamRejections,
    /// Each sender's next expected sequence number.
    next_seq: BTreeMap<u32, u64>,
    /// Messages missing from the senders' sequences.
    lost: u64,
    /// Each robot's traffic, by robot id.
    traffic: BTreeMap<u32, TeamBytes>,
}

impl TeamRecord {
    /// Records one received message (or the reason it could not be decoded), heard while
    /// the world is at tick `tick`; returns the reason if it is dropped.
    ///
    /// A goal switch whose `from_tick` is not after `tick` is dropped: the robots may have
    /// answered that tick already, and would switch at different ticks.
    pub fn record(
        &mut self,
        message: Result<TeamMessage, String>,
        tick: u64,
    ) -> Result<(), String> {
        let message = message.inspect_err(|_| self.rejected.invalid += 1)?;
        self.sequence(message.sender, message.seq);
        self.count(&message);
        match message.body {
            TeamBody::Hello { policy } => {
                if !self.policies.contains(&policy) {
                    self.policies.push(policy);
                }
            }
            TeamBody::PlanDigest { digest } => self.plans.push(PlanRecord {
                robot: message.sender as usize,
                tick: message.stamp.tick,
                digest: format!("{digest:016x}"),
            }),
            TeamBody::SetGoal { from_tick, .. } if from_tick <= tick => {
                self.rejected.past_from_tick += 1;
                return Err(format!(
                    "a goal switch from tick {from_tick} heard at tick {tick}: already past"
                ));
            }
            TeamBody::SetGoal { goal, from_tick } => self.goal_switches.push(GoalSwitchRecord {
                goal: goal.label().to_owned(),
                from_tick,
                heard_tick: tick,
            }),
            TeamBody::PlanView { .. } | TeamBody::Bids { .. } => {}
        }
        Ok(())
    }

    /// Adds a robot's message to its traffic: its encoded size, as it crossed the
    /// channel (a decoded message encodes to the very bytes it was decoded from).
    fn count(&mut self, message: &TeamMessage) {
        if message.sender == protocol::team::WORLD_SENDER {
            return;
        }
        let bytes = message.encode().map_or(0, |b| b.len() as u64);
        let robot = self
            .traffic
            .entry(message.sender)
            .or_insert_with(|| TeamBytes {
                robot: message.sender as usize,
                ..TeamBytes::default()
            });
        robot.messages += 1;
        robot.bytes += bytes;
        let kind = robot
            .by_type
            .entry(message.body.kind().to_owned())
            .or_default();
        kind.messages += 1;
        kind.bytes += bytes;
    }

    /// Each robot's traffic so far, by robot id (robots that said nothing are absent).
    pub fn team_bytes(&self) -> Vec<TeamBytes> {
        self.traffic.values().cloned().collect()
    }

    /// Notes sequence number `seq` of `sender`: the numbers it skipped were lost. A number
    /// lower than expected (a duplicate, or a sender that started over) loses nothing.
    fn sequence(&mut self, sender: u32, seq: u64) {
        let expected = self.next_seq.entry(sender).or_insert(0);
        if seq >= *expected {
            // A gap larger than any channel could lose is no loss but a bogus number (a
            // spoofed `u64::MAX`): it counts at most `MAX_GAP`, so the count stays meaningful.
            let gap = (seq - *expected).min(MAX_GAP);
            self.lost = self.lost.saturating_add(gap);
            *expected = seq.saturating_add(1);
        }
    }

    /// Records a batch heard at tick `tick`; returns the reasons of the messages dropped.
    pub fn record_all(
        &mut self,
        messages: Vec<Result<TeamMessage, String>>,
        tick: u64,
    ) -> Vec<String> {
        messages
            .into_iter()
            .filter_map(|m| self.record(m, tick).err())
            .collect()
    }

    /// Team messages dropped so far, every reason together.
    pub fn invalid(&self) -> u64 {
        self.rejected.total()
    }

    /// Team messages dropped so far, by reason.
    pub fn rejections(&self) -> &TeamRejections {
        &self.rejected
    }

    /// Team messages lost so far (gaps in the senders' sequences).
    pub fn lost(&self) -> u64 {
        self.lost
    }

    /// The announced policies, joined by "+", or "unknown" if no robot said hello.
    pub fn policy_label(&self) -> String {
        if self.policies.is_empty() {
            "unknown".to_owned()
        } else {
            self.policies.join("+")
        }
    }

    /// The goal switches heard in time, in the order heard.
    pub fn goal_switches(&self) -> &[GoalSwitchRecord] {
        &self.goal_switches
    }

    /// The plan digests, ordered by (tick, robot): robots announce in whatever order
    /// they run, and the record must not depend on it.
    pub fn into_plans(mut self) -> Vec<PlanRecord> {
        self.plans.sort_by_key(|p| (p.tick, p.robot));
        self.plans
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::team::{TeamGoal, WORLD_SENDER};
    use protocol::Stamp;

    fn numbered(sender: u32, seq: u64, tick: u64, body: TeamBody) -> Result<TeamMessage, String> {
        Ok(TeamMessage {
            sender,
            seq,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body,
        })
    }

    fn message(sender: u32, tick: u64, body: TeamBody) -> Result<TeamMessage, String> {
        numbered(sender, 0, tick, body)
    }

    fn digest(sender: u32, seq: u64) -> Result<TeamMessage, String> {
        numbered(sender, seq, 0, TeamBody::PlanDigest { digest: seq })
    }

    fn set_goal(seq: u64, from_tick: u64) -> Result<TeamMessage, String> {
        let goal = TeamGoal::Energy;
        numbered(WORLD_SENDER, seq, 0, TeamBody::SetGoal { goal, from_tick })
    }

    #[test]
    fn hellos_name_the_policy_and_digests_are_ordered_by_tick_and_robot() {
        let mut record = TeamRecord::default();
        let greedy = || TeamBody::Hello {
            policy: "greedy".into(),
        };
        let dropped = record.record_all(
            vec![
                message(1, 0, greedy()),
                message(0, 0, greedy()),
                numbered(1, 1, 5, TeamBody::PlanDigest { digest: 2 }),
                numbered(0, 1, 5, TeamBody::PlanDigest { digest: 2 }),
                numbered(0, 2, 1, TeamBody::PlanDigest { digest: 1 }),
                Err("garbled".into()),
            ],
            5,
        );
        assert_eq!(dropped, vec!["garbled".to_owned()]);
        assert_eq!(record.invalid(), 1);
        assert_eq!(record.rejections().invalid, 1);
        assert_eq!(record.lost(), 0);
        assert_eq!(record.policy_label(), "greedy");
        let plans = record.into_plans();
        let order: Vec<(u64, usize)> = plans.iter().map(|p| (p.tick, p.robot)).collect();
        assert_eq!(order, vec![(1, 0), (5, 0), (5, 1)]);
    }

    #[test]
    fn gaps_in_a_senders_sequence_are_counted_as_lost() {
        let mut record = TeamRecord::default();
        // Robot 0: 0, 1, then 4 (2 and 3 lost); robot 1 starts at 2 (0 and 1 lost); the
        // world: 0 then 1. Each sender's sequence is its own.
        record.record_all(vec![digest(0, 0), digest(0, 1), digest(1, 2)], 0);
        assert_eq!(record.lost(), 2);
        record.record_all(vec![digest(0, 4), set_goal(0, 10), set_goal(1, 10)], 0);
        assert_eq!(record.lost(), 4);
        // A duplicate or an older number loses nothing and does not move the sequence
        // back; the next in line is 5.
        record.record_all(vec![digest(0, 4), digest(0, 3), digest(0, 5)], 0);
        assert_eq!(record.lost(), 4);
        record.record_all(vec![digest(0, 9)], 0);
        assert_eq!(record.lost(), 7, "6, 7 and 8");
        // Numbers near the top do not overflow the count: one gap counts `MAX_GAP` at most.
        record.record_all(vec![digest(2, u64::MAX), digest(2, u64::MAX)], 0);
        assert_eq!(record.lost(), 7 + MAX_GAP);
        // An undecodable message has no sender: it is invalid, not a gap.
        record.record_all(vec![Err("garbled".into())], 0);
        assert_eq!(record.rejections().invalid, 1);
    }

    #[test]
    fn a_goal_switch_is_kept_if_heard_before_its_tick_and_dropped_if_past() {
        let mut record = TeamRecord::default();
        let dropped =
            record.record_all(vec![set_goal(0, 40), set_goal(1, 30), set_goal(2, 31)], 30);
        assert_eq!(dropped.len(), 1, "{dropped:?}");
        assert!(dropped[0].contains("already past"), "{dropped:?}");
        assert_eq!(
            record.rejections(),
            &TeamRejections {
                invalid: 0,
                past_from_tick: 1
            }
        );
        assert_eq!(record.invalid(), 1);
        assert_eq!(record.lost(), 0, "a dropped switch was still received");
        let kept: Vec<(u64, u64)> = record
            .goal_switches()
            .iter()
            .map(|g| (g.from_tick, g.heard_tick))
            .collect();
        assert_eq!(kept, vec![(40, 30), (31, 30)]);
        assert_eq!(record.goal_switches()[0].goal, "energy");
    }

    #[test]
    fn a_bogus_sequence_number_counts_at_most_one_gap() {
        let mut record = TeamRecord::default();
        record.record_all(vec![digest(3, 0), digest(3, u64::MAX)], 0);
        assert_eq!(record.lost(), MAX_GAP);
    }
}
