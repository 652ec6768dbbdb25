//! Relearning (Table I, last block): compare the perception at t with the one at t − 1,
//! and raise the re-learning flag on any inconsistency.
//!
//! Inconsistencies: an object displaced beyond the tolerance without being carried (a
//! robot bumped it, a plow pushed it), an object missing (gone, but neither carried nor
//! deposited) or appearing (dropped by a dead robot, or seen again after a missed
//! detection), a robot that died, and a robot whose role changed other than as planned.
//! Position noise below the tolerance raises nothing.

use geometry::distance;
use protocol::Role;

use crate::sensation::View;

#[derive(Debug, Clone, PartialEq)]
pub enum Inconsistency {
    Displaced { object: usize, by: f64 },
    Missing { object: usize },
    Appeared { object: usize },
    RobotDied { robot: usize },
    RoleChanged { robot: usize, to: Role },
}

/// Everything inconsistent between `previous` and `current`. `planned_roles[robot]` is
/// the role the plan expects that robot to hold (or to be switching to).
pub fn inconsistencies(
    previous: &View,
    current: &View,
    planned_roles: &[Role],
    tolerance: f64,
) -> Vec<Inconsistency> {
    let mut found = Vec::new();
    for old in &previous.objects {
        match current.objects.iter().find(|o| o.id == old.id) {
            Some(new) => {
                let by = distance(old.position, new.position);
                if by > tolerance {
                    found.push(Inconsistency::Displaced { object: old.id, by });
                }
            }
            None if !current.taken.contains(&old.id) => {
                found.push(Inconsistency::Missing { object: old.id });
            }
            None => {}
        }
    }
    for new in &current.objects {
        if !previous.objects.iter().any(|o| o.id == new.id) {
            found.push(Inconsistency::Appeared { object: new.id });
        }
    }
    for (old, new) in previous.robots.iter().zip(&current.robots) {
        if old.alive && !new.alive {
            found.push(Inconsistency::RobotDied { robot: new.id });
        }
        let expected = planned_roles.get(new.id).copied();
        if new.alive && new.role != old.role && Some(new.role) != expected {
            found.push(Inconsistency::RoleChanged {
                robot: new.id,
                to: new.role,
            });
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensation::{SeenObject, SeenRobot};
    use protocol::Capability;

    fn view(objects: &[(usize, [f64; 2])], taken: &[usize], roles: &[(Role, bool)]) -> View {
        View {
            tick: 0,
            objects: objects
                .iter()
                .map(|&(id, position)| SeenObject { id, position })
                .collect(),
            taken: taken.to_vec(),
            robots: roles
                .iter()
                .enumerate()
                .map(|(id, &(role, alive))| SeenRobot {
                    id,
                    position: [0.0, 0.0],
                    capability: Capability::SweepOrPick1,
                    role,
                    alive,
                    carrying: 0,
                    busy_s: 0.0,
                })
                .collect(),
            info: Default::default(),
        }
    }

    const ROBOT: [(Role, bool); 1] = [(Role::S, true)];

    #[test]
    fn a_displaced_object_triggers_relearning_but_noise_below_tolerance_does_not() {
        let before = view(&[(0, [1.0, 1.0]), (1, [2.0, 2.0])], &[], &ROBOT);
        let jitter = view(&[(0, [1.01, 0.99]), (1, [2.0, 2.02])], &[], &ROBOT);
        assert!(inconsistencies(&before, &jitter, &[Role::S], 0.05).is_empty());
        let bumped = view(&[(0, [1.3, 1.0]), (1, [2.0, 2.0])], &[], &ROBOT);
        let found = inconsistencies(&before, &bumped, &[Role::S], 0.05);
        assert!(matches!(
            found[..],
            [Inconsistency::Displaced { object: 0, .. }]
        ));
    }

    #[test]
    fn picked_objects_are_expected_but_vanished_or_new_ones_are_not() {
        let before = view(&[(0, [1.0, 1.0]), (1, [2.0, 2.0])], &[], &ROBOT);
        let picked = view(&[(1, [2.0, 2.0])], &[0], &ROBOT);
        assert!(inconsistencies(&before, &picked, &[Role::S], 0.05).is_empty());
        let vanished = view(&[(1, [2.0, 2.0])], &[], &ROBOT);
        assert_eq!(
            inconsistencies(&before, &vanished, &[Role::S], 0.05),
            vec![Inconsistency::Missing { object: 0 }]
        );
        let dropped = view(
            &[(0, [1.0, 1.0]), (1, [2.0, 2.0]), (2, [3.0, 3.0])],
            &[],
            &ROBOT,
        );
        assert_eq!(
            inconsistencies(&before, &dropped, &[Role::S], 0.05),
            vec![Inconsistency::Appeared { object: 2 }]
        );
    }

    #[test]
    fn deaths_and_unplanned_role_changes_trigger_relearning() {
        let before = view(&[], &[], &[(Role::S, true), (Role::P2, true)]);
        let planned_switch = view(&[], &[], &[(Role::P1, true), (Role::P2, true)]);
        assert!(inconsistencies(&before, &planned_switch, &[Role::P1, Role::P2], 0.05).is_empty());
        let surprise = inconsistencies(&before, &planned_switch, &[Role::S, Role::P2], 0.05);
        assert_eq!(
            surprise,
            vec![Inconsistency::RoleChanged {
                robot: 0,
                to: Role::P1
            }]
        );
        let died = view(&[], &[], &[(Role::S, true), (Role::P2, false)]);
        assert_eq!(
            inconsistencies(&before, &died, &[Role::S, Role::P2], 0.05),
            vec![Inconsistency::RobotDied { robot: 1 }]
        );
    }
}
