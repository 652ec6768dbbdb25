//! What the world keeps of the team channel: the policies the robots announced and every
//! plan digest, for the summary. The world-server and the in-process experiments record
//! through this same type, so their summaries agree.

use protocol::team::{TeamBody, TeamMessage};

use crate::summary::PlanRecord;

#[derive(Debug, Default, Clone)]
pub struct TeamRecord {
    policies: Vec<String>,
    plans: Vec<PlanRecord>,
    /// Team messages that could not be decoded.
    invalid: u64,
}

impl TeamRecord {
    /// Records one received message (or the reason it could not be decoded).
    pub fn record(&mut self, message: Result<TeamMessage, String>) -> Result<(), String> {
        match message? {
            TeamMessage {
                body: TeamBody::Hello { policy },
                ..
            } => {
                if !self.policies.contains(&policy) {
                    self.policies.push(policy);
                }
            }
            TeamMessage {
                sender,
                stamp,
                body: TeamBody::PlanDigest { digest },
            } => self.plans.push(PlanRecord {
                robot: sender as usize,
                tick: stamp.tick,
                digest: format!("{digest:016x}"),
            }),
            TeamMessage {
                body: TeamBody::SetGoal { .. },
                ..
            } => {} // for the robots
        }
        Ok(())
    }

    /// Records a batch; returns the reasons of the messages dropped.
    pub fn record_all(&mut self, messages: Vec<Result<TeamMessage, String>>) -> Vec<String> {
        let dropped: Vec<String> = messages
            .into_iter()
            .filter_map(|m| self.record(m).err())
            .collect();
        self.invalid += dropped.len() as u64;
        dropped
    }

    /// Team messages dropped so far.
    pub fn invalid(&self) -> u64 {
        self.invalid
    }

    /// The announced policies, joined by "+", or "unknown" if no robot said hello.
    pub fn policy_label(&self) -> String {
        if self.policies.is_empty() {
            "unknown".to_owned()
        } else {
            self.policies.join("+")
        }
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
    use protocol::Stamp;

    fn message(sender: u32, tick: u64, body: TeamBody) -> Result<TeamMessage, String> {
        Ok(TeamMessage {
            sender,
            stamp: Stamp {
                tick,
                monotonic_ns: 0,
            },
            body,
        })
    }

    #[test]
    fn hellos_name_the_policy_and_digests_are_ordered_by_tick_and_robot() {
        let mut record = TeamRecord::default();
        let dropped = record.record_all(vec![
            message(
                1,
                0,
                TeamBody::Hello {
                    policy: "greedy".into(),
                },
            ),
            message(
                0,
                0,
                TeamBody::Hello {
                    policy: "greedy".into(),
                },
            ),
            message(1, 5, TeamBody::PlanDigest { digest: 2 }),
            message(0, 5, TeamBody::PlanDigest { digest: 2 }),
            message(0, 1, TeamBody::PlanDigest { digest: 1 }),
            Err("garbled".into()),
        ]);
        assert_eq!(dropped, vec!["garbled".to_owned()]);
        assert_eq!(record.invalid(), 1);
        assert_eq!(record.policy_label(), "greedy");
        let plans = record.into_plans();
        let order: Vec<(u64, usize)> = plans.iter().map(|p| (p.tick, p.robot)).collect();
        assert_eq!(order, vec![(1, 0), (5, 0), (5, 1)]);
    }
}
