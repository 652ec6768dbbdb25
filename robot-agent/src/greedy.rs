//! The greedy baseline policy: every picker forages for the nearest free object.
//!
//! It is think-alike: every robot computes the whole team's assignment from the same
//! sensation, so no claim messages are needed. Claims are resolved deterministically by
//! a global greedy matching: repeatedly the closest (robot, object) pair, ties broken by
//! robot id, then object id. A P2 robot also claims the nearest free object within
//! reach of its first, to take both in one trip. Flexible S/P1 robots switch to P1 and
//! pick; fixed sweepers have no greedy use and park outside the deposit zone.
//! It stays in the project as the comparison baseline for the brain.

use protocol::{Capability, Command, ObjectState, Role, Sensation};

use crate::policy::{Activity, Decision, Intent, Policy};
use crate::task::{self, Progress, Task};
use geometry::distance;

#[derive(Debug, Default)]
pub struct Greedy {
    /// This robot's claim at the last decision, for [`Policy::intent`].
    last_claim: Option<Claim>,
}

/// The objects a robot is going for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Claim {
    pub objects: Vec<usize>,
}

impl Policy for Greedy {
    fn name(&self) -> &'static str {
        "greedy"
    }

    fn decide(&mut self, sensation: &Sensation, me: usize) -> Decision {
        let claims = assign(sensation);
        let plan_digest = digest(&claims);
        let command = command_for(sensation, me, claims[me].as_ref());
        self.last_claim = claims[me].clone();
        Decision::quiet(command, plan_digest)
    }

    fn intent(&self) -> Intent {
        let objects = self
            .last_claim
            .as_ref()
            .map_or(Vec::new(), |c| c.objects.clone());
        let activity = if objects.is_empty() {
            Activity::Idle
        } else {
            Activity::Fetching
        };
        Intent {
            heading_for: objects.clone(),
            claimed: objects,
            plans_made: 0,
            activity,
        }
    }
}

/// How many objects robot `robot` will pick per trip once it is free, if it forages.
pub(crate) fn picking_capacity(sensation: &Sensation, robot: usize) -> usize {
    let view = &sensation.robots[robot];
    match Capability::from_code(view.capability) {
        Some(Capability::SweepOrPick1) => 1,
        Some(Capability::S) | None => 0,
        Some(_) => Role::from_code(view.role).map_or(0, Role::capacity),
    }
}

/// The whole team's claims, identical for every robot that sees the same sensation.
pub fn assign(sensation: &Sensation) -> Vec<Option<Claim>> {
    let robots = sensation.robots();
    let objects = sensation.objects();
    let seekers: Vec<usize> = (0..robots.len())
        .filter(|&r| robots[r].alive == 1 && robots[r].carrying == 0)
        .filter(|&r| picking_capacity(sensation, r) > 0)
        .collect();
    let mut free: Vec<bool> = objects
        .iter()
        .map(|o| o.state == ObjectState::Free as u8)
        .collect();

    let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
    for &r in &seekers {
        for (o, object) in objects.iter().enumerate() {
            if free[o] {
                pairs.push((distance(robots[r].position, object.position), r, o));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));

    let mut claims: Vec<Option<Claim>> = vec![None; robots.len()];
    for (_, robot, object) in pairs {
        if claims[robot].is_some() || !free[object] {
            continue;
        }
        free[object] = false;
        let mut claim = vec![object];
        if picking_capacity(sensation, robot) >= 2 {
            if let Some(partner) = nearest_free(sensation, &free, object) {
                free[partner] = false;
                claim.push(partner);
            }
        }
        claims[robot] = Some(Claim { objects: claim });
    }
    claims
}

/// The nearest free object close enough to `object` to be picked together with it.
fn nearest_free(sensation: &Sensation, free: &[bool], object: usize) -> Option<usize> {
    let objects = sensation.objects();
    let here = objects[object].position;
    (0..objects.len())
        .filter(|&o| free[o])
        .map(|o| (distance(here, objects[o].position), o))
        .filter(|&(d, _)| d <= sensation.info.reach)
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, o)| o)
}

fn digest(claims: &[Option<Claim>]) -> u64 {
    protocol::digest::of_words(claims.iter().flat_map(|claim| {
        let objects = claim.as_ref().map_or(&[][..], |c| c.objects.as_slice());
        std::iter::once(objects.len() as u64).chain(objects.iter().map(|&o| o as u64))
    }))
}

/// Robot `me`'s command, following its claim: deliver what it holds first, switch a
/// flexible sweeper to picking, pick the claim, or park when there is none.
pub(crate) fn command_for(sensation: &Sensation, me: usize, claim: Option<&Claim>) -> Command {
    let robot = &sensation.robots[me];
    if robot.busy_s > 0.0 || sensation.status().is_over() {
        return Command::drive(me, [0.0, 0.0]);
    }
    let mut task = if robot.carrying > 0 {
        Task::CarryToDeposit
    } else if Capability::from_code(robot.capability) == Some(Capability::SweepOrPick1)
        && robot.role == Role::S as u8
    {
        Task::SwitchRole { role: Role::P1 }
    } else if let Some(claim) = claim {
        Task::Pick {
            objects: claim.objects.clone(),
        }
    } else {
        Task::GoTo {
            target: task::parking_spot(sensation, me),
            tolerance: 0.05,
        }
    };
    match task::step(&mut task, sensation, me) {
        (_, Progress::Done) if task == Task::CarryToDeposit => {
            task::step(&mut Task::Drop, sensation, me).0
        }
        (command, _) => command,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use protocol::Action;

    #[test]
    fn claims_are_disjoint_and_the_closest_pair_goes_first() {
        let s = sensation(
            &[([1.0, 1.0], Capability::P1), ([1.2, 1.0], Capability::P1)],
            &[[1.5, 1.0], [8.0, 8.0]],
        );
        let claims = assign(&s);
        assert_eq!(claims[1].as_ref().unwrap().objects, vec![0]);
        assert_eq!(claims[0].as_ref().unwrap().objects, vec![1]);
    }

    #[test]
    fn p2_robots_claim_a_partner_within_reach() {
        let s = sensation(
            &[([1.0, 1.0], Capability::P2)],
            &[[2.0, 2.0], [2.2, 2.1], [4.0, 2.0]],
        );
        assert_eq!(assign(&s)[0].as_ref().unwrap().objects, vec![0, 1]);
    }

    #[test]
    fn every_robot_computes_the_same_plan_from_the_same_sensation() {
        let s = sensation(
            &[
                ([1.0, 1.0], Capability::P2),
                ([9.0, 1.0], Capability::P2),
                ([5.0, 9.0], Capability::SweepOrPick1),
            ],
            &[[2.0, 2.0], [8.0, 2.0], [5.0, 8.0], [3.0, 3.0]],
        );
        let digests: Vec<u64> = (0..3)
            .map(|me| Greedy::default().decide(&s, me).plan_digest)
            .collect();
        assert!(digests.iter().all(|&d| d == digests[0]));
    }

    #[test]
    fn a_robot_picks_when_in_reach_and_delivers_when_carrying() {
        let mut s = sensation(&[([2.0, 2.0], Capability::P1)], &[[2.25, 2.0]]);
        assert_eq!(
            Greedy::default().decide(&s, 0).command.action,
            Action::Pick as u8
        );
        s.robots[0].carrying = 1;
        s.objects[0].state = ObjectState::Carried as u8;
        let heading = Greedy::default().decide(&s, 0).command.velocity;
        assert!(heading[0] > 0.0 && heading[1] > 0.0, "towards the deposit");
        s.robots[0].position = [5.2, 5.1];
        assert_eq!(
            Greedy::default().decide(&s, 0).command.action,
            Action::Drop as u8
        );
    }

    #[test]
    fn flexible_robots_switch_to_p1_and_fixed_sweepers_park() {
        let s = sensation(
            &[
                ([5.0, 5.0], Capability::SweepOrPick1),
                ([5.5, 5.0], Capability::S),
            ],
            &[[2.0, 2.0]],
        );
        let flexible = Greedy::default().decide(&s, 0).command;
        assert_eq!(flexible.action, Action::SwitchRole as u8);
        assert_eq!(flexible.role, Role::P1 as u8);
        assert!(assign(&s)[1].is_none());
        let parked = Greedy::default().decide(&s, 1).command;
        assert_eq!(parked.action, Action::Move as u8);
    }
}
