//! When the team relearns: Table I's inconsistencies between the perception and the one
//! the plan was made on (`brain::relearn`), as this robot reads them.
//!
//! Relearning triggers: an object missing, appearing, or displaced beyond the tolerance
//! from where the plan saw it (compared with the plan's view, so that slow pushes add up)
//! and out of its entity (farther than the pick radius plus the tolerance from the
//! entity's centre: a nudge within its entity changes nothing the plan relies on; objects
//! the plan itself sweeps are exempt while its sweeps run), a swept pile that came to
//! rest off its target (pushed, still for a second, no sweeper at work near it, and
//! either not where the plan puts it, or the objects gathered there too scattered for
//! the picks the plan counts on: a sweep that did not land), a robot that died, a role
//! changed other than planned (beyond the paper's sizes, a switch the robot's plan makes
//! from the role the plan saw it in counts as planned), and a plan overdue by half its
//! predicted time plus 10 s with objects still out. All of these are read off the common
//! sensation, so think-alike robots trigger together.

use brain::model::PlanAction;
use brain::pipeline::{BrainConfig, TeamPlan};
use brain::regions::beyond_the_paper;
use brain::relearn::{inconsistencies, Inconsistency};
use brain::sensation::View;
use geometry::distance;
use protocol::Role;

use super::gathering::{PUSHED_BEYOND, SWEEPER_CLEAR};
use super::picks::{in_full_picks, pick_radius};
use crate::motion::{to_f32, to_f64};
use crate::settling::Settling;

/// The plan being executed, with what the triggers compare against: the view it was made
/// on, the robots' roles and the time when it was adopted, and until when its sweeps may
/// still be under way.
pub(super) struct Adopted {
    pub(super) team: TeamPlan,
    pub(super) view: View,
    /// Each arena robot's role at adoption, as perceived then.
    pub(super) roles_at_adoption: Vec<Role>,
    pub(super) at_time_s: f64,
    /// Until then, the objects the plan sweeps may be anywhere on their way.
    pub(super) sweeps_due_s: f64,
}

/// When a sweep predicted to end `done_s` after a plan adopted at `start_s` is overdue:
/// half as long again, plus 5 s. Collects wait for a swept entity until then, and swept
/// objects are exempt from the displacement trigger until then.
pub(super) fn sweep_deadline(start_s: f64, done_s: f64) -> f64 {
    start_s + done_s * 1.5 + 5.0
}

/// Whether `view`, at `now`, is inconsistent with the `adopted` plan (or, for what
/// Table I compares tick to tick, with the `previous` view): the team relearns.
pub(super) fn inconsistent(
    adopted: &Adopted,
    previous: Option<&View>,
    view: &View,
    now: f64,
    settling: &Settling,
    config: &BrainConfig,
) -> bool {
    let planned_roles = planned_roles(&adopted.team, view);
    let tolerance = config.relearn_tolerance;
    let sweeping = now < adopted.sweeps_due_s;
    let swept = if sweeping {
        adopted.team.swept_objects()
    } else {
        Vec::new()
    };
    let slack = config.pick_radius_factor * view.info.reach as f64 + tolerance;
    let at_scale = beyond_the_paper(adopted.team.entities.len());
    // Whether an inconsistency other than a displacement is a surprise to the plan.
    let unplanned = |i: &Inconsistency| match *i {
        Inconsistency::RoleChanged { robot, to } => {
            !(at_scale && switched_by_this_plan(adopted, robot, to))
        }
        _ => true,
    };
    let drifted = inconsistencies(&adopted.view, view, &planned_roles, tolerance)
        .into_iter()
        .any(|i| match i {
            Inconsistency::Displaced { object, .. } => {
                !swept.contains(&object)
                    && !where_the_plan_puts_it(&adopted.team, view, object, slack)
            }
            _ => unplanned(&i),
        });
    let radius = pick_radius(config, view.info.reach);
    let landed_off = landed_off(&adopted.team, view, settling, now, slack, radius);
    let changed = previous.is_some_and(|previous| {
        inconsistencies(previous, view, &planned_roles, f64::INFINITY)
            .iter()
            .any(|i| !matches!(i, Inconsistency::Displaced { .. }) && unplanned(i))
    });
    let predicted = adopted.team.plan.predicted_completion_s;
    let overdue = now - adopted.at_time_s > predicted * 1.5 + 10.0;
    let overdue = overdue && !view.objects.is_empty();
    if drifted || landed_off || changed || overdue {
        tracing::debug!(
            tick = view.tick,
            drifted,
            landed_off,
            changed,
            overdue,
            "relearning: {:?}",
            inconsistencies(&adopted.view, view, &planned_roles, tolerance)
        );
    }
    drifted || landed_off || changed || overdue
}

/// Whether a pile the plan sweeps has come to rest where the plan does not put it, or
/// the objects swept onto an entity lie too scattered for the picks the plan counts
/// on: a sweep that did not land. Replanning then lets the team sweep again or fetch
/// the objects as they lie, instead of making each collect pick what it finds.
/// `radius` is NP's pick radius, what one pick takes.
pub(super) fn landed_off(
    team: &TeamPlan,
    view: &View,
    settling: &Settling,
    now: f64,
    slack: f64,
    radius: f32,
) -> bool {
    let seen = |object: usize| {
        view.objects
            .iter()
            .find(|o| o.id == object)
            .map(|o| o.position)
    };
    let settled = |object: usize, origin: [f64; 2]| {
        seen(object).is_some_and(|p| {
            distance(p, origin) > PUSHED_BEYOND as f64
                && settling.at_rest(object, now)
                && !settling.sweeper_at_work_near(p, SWEEPER_CLEAR as f64)
        })
    };
    let sweeps = team.sweeps();
    let strayed = sweeps.iter().any(|&(from, _)| {
        let origin = team.entities[from].center;
        team.object_ids[from]
            .iter()
            .any(|&o| settled(o, origin) && !where_the_plan_puts_it(team, view, o, slack))
    });
    let scattered = sweeps
        .iter()
        .map(|&(_, to)| to)
        .filter(|&to| !sweeps.iter().any(|&(from, _)| from == to))
        .any(|to| {
            let swept: Vec<(usize, [f32; 2])> = team
                .swept_into(to)
                .into_iter()
                .map(|(o, origin)| (o, to_f32(origin)))
                .collect();
            let free: Vec<[f32; 2]> = swept
                .iter()
                .map(|&(o, _)| o)
                .chain(team.object_ids[to].iter().copied())
                .filter_map(|o| seen(o).map(to_f32))
                .collect();
            let all_landed = swept
                .iter()
                .filter(|&&(o, _)| seen(o).is_some())
                .all(|&(o, origin)| settled(o, to_f64(origin)));
            all_landed && !swept.is_empty() && !in_full_picks(&free, radius)
        });
    strayed || scattered
}

/// Each robot's expected role: the plan's, for robots in it; as seen, for the rest.
fn planned_roles(team: &TeamPlan, view: &View) -> Vec<Role> {
    view.robots
        .iter()
        .map(|r| {
            team.robot_ids
                .iter()
                .position(|&id| id == r.id)
                .map_or(r.role, |slot| team.plan.roles[slot])
        })
        .collect()
}

/// Whether `robot`'s switch to `role` is one the adopted plan made: its list switches it
/// to `role`, and it still had the role the plan saw it in when the plan was adopted (a
/// switch made in the meantime, by the plan before, is not one this plan counted on).
///
/// A flexible robot may switch twice in one plan (to S to sweep, then to P1 to collect),
/// and against its final role alone the first switch reads as a surprise: the team
/// relearns the moment the robot obeys. Beyond the paper's sizes such a switch is not an
/// inconsistency: on one layout of 256 objects, 28 of a 16-robot team's 60 relearnings per
/// robot included one, and every relearning there reshuffles sixteen robots' work. At the
/// paper's sizes Table I stands as it was, since dropping the relearning there changed 56
/// of fig5's 200 HeRe episodes, 26 for the better and 30 for the worse (docs/BRAIN.md).
fn switched_by_this_plan(adopted: &Adopted, robot: usize, role: Role) -> bool {
    let planned_from = adopted.view.robots.iter().find(|r| r.id == robot);
    let unmoved_until_adoption =
        planned_from.is_some_and(|r| adopted.roles_at_adoption.get(robot) == Some(&r.role));
    unmoved_until_adoption
        && adopted
            .team
            .tasks_of(robot)
            .contains(&PlanAction::Switch { to: role })
}

/// Whether `object` lies within `slack` of the centre of an entity the plan puts it in:
/// the one it was perceived in, or one its sweeps push it onto. The plan is about
/// entities, so a nudge inside its entity changes nothing the plan relies on (the pick
/// goes to where the object is), and a pile that a sweep landed on its target is where
/// the plan wants it.
fn where_the_plan_puts_it(team: &TeamPlan, view: &View, object: usize, slack: f64) -> bool {
    let Some(position) = view
        .objects
        .iter()
        .find(|o| o.id == object)
        .map(|o| o.position)
    else {
        return false;
    };
    let Some(mut entity) = team.object_ids.iter().position(|ids| ids.contains(&object)) else {
        return false;
    };
    let sweeps = team.sweeps();
    // Follow the object along its sweeps (each entity is swept away at most once).
    for _ in 0..=sweeps.len() {
        if distance(team.entities[entity].center, position) <= slack {
            return true;
        }
        match sweeps.iter().find(|(from, _)| *from == entity) {
            Some(&(_, to)) => entity = to,
            None => return false,
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use crate::hybrid_q::Table;
    use brain::pipeline::perceive_and_plan;
    use brain::sensation::sense;
    use protocol::{Capability, Sensation};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The brain's plan for a P2 and an S in a 20 m field, with two objects 0.58 m
    /// apart far from the deposit, and the plan's sweep (from, to) as object ids.
    fn a_planned_sweep() -> (TeamPlan, Sensation, (usize, usize)) {
        let mut s = sensation(
            &[([2.0, 2.5], Capability::P2), ([2.5, 2.0], Capability::S)],
            &[[15.0, 15.0], [15.58, 15.0]],
        );
        s.info.arena = [20.0, 20.0];
        s.info.deposit_center = [2.0, 2.0];
        let config = BrainConfig::default();
        let view = sense(&s, &config.noise, &mut ChaCha8Rng::seed_from_u64(0));
        let team = perceive_and_plan(&view, &config, &mut Table::default());
        let (from, to) = team.sweeps()[0];
        let sweep = (team.object_ids[from][0], team.object_ids[to][0]);
        (team, s, sweep)
    }

    /// Whether `landed_off` fires after the objects have lain as in `s` for 1.5 s, with
    /// robot 1 (the sweeper) creeping along meanwhile if `sweeper_at_work`.
    fn landed_off_after_rest(team: &TeamPlan, mut s: Sensation, sweeper_at_work: bool) -> bool {
        let config = BrainConfig::default();
        let mut settling = Settling::default();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut view = sense(&s, &config.noise, &mut rng);
        for _ in 0..30 {
            s.sim_time_s += 0.05;
            if sweeper_at_work {
                s.robots[1].position[0] += 0.01;
            }
            view = sense(&s, &config.noise, &mut rng);
            settling.observe(&view, s.sim_time_s);
        }
        let slack = config.pick_radius_factor * 0.35 + config.relearn_tolerance;
        let radius = pick_radius(&config, view.info.reach);
        landed_off(team, &view, &settling, s.sim_time_s, slack, radius)
    }

    /// A robot's switch to S, as the relearning triggers meet it.
    struct SwitchToS {
        /// Lone objects in the field, one entity each.
        entities: usize,
        /// Whether the robot's plan switches it to S (then sweeps and switches it back
        /// to P1) before its collects, or only collects as P1.
        planned: bool,
        /// The robot's role when the plan was adopted (the plan saw it in P1).
        role_at_adoption: Role,
    }

    impl SwitchToS {
        /// Whether the team relearns when robot 0, an S/P1 robot in P1, starts a switch
        /// to S.
        fn relearns(&self) -> bool {
            let objects: Vec<[f32; 2]> = (0..self.entities)
                .map(|i| [0.5 + 0.3 * (i % 30) as f32, 0.5 + 0.3 * (i / 30) as f32])
                .collect();
            let mut s = sensation(&[([9.0, 9.0], Capability::SweepOrPick1)], &objects);
            s.robots[0].role = Role::P1 as u8;
            s.robots[0].target_role = Role::P1 as u8;
            let config = BrainConfig::default();
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            let before = sense(&s, &config.noise, &mut rng);
            s.robots[0].target_role = Role::S as u8;
            s.robots[0].busy_s = 1.0;
            s.stamp.tick += 1;
            s.sim_time_s += 0.05;
            let after = sense(&s, &config.noise, &mut rng);
            let adopted = Adopted {
                team: self.plan(&before),
                view: before.clone(),
                roles_at_adoption: vec![self.role_at_adoption],
                at_time_s: 0.0,
                sweeps_due_s: 50.0,
            };
            let now = s.sim_time_s;
            let settling = Settling::default();
            inconsistent(&adopted, Some(&before), &after, now, &settling, &config)
        }

        /// Robot 0's plan over the lone objects of `view`, leaving it in P1.
        fn plan(&self, view: &View) -> TeamPlan {
            let mut tasks = if self.planned {
                vec![
                    PlanAction::Switch { to: Role::S },
                    PlanAction::Sweep { from: 0, to: 1 },
                    PlanAction::Switch { to: Role::P1 },
                ]
            } else {
                Vec::new()
            };
            tasks.extend((0..self.entities).map(|entity| PlanAction::Collect {
                entity,
                role: Role::P1,
            }));
            TeamPlan {
                entities: view
                    .objects
                    .iter()
                    .map(|o| brain::perception::Entity {
                        members: vec![o.id],
                        center: o.position,
                    })
                    .collect(),
                object_ids: (0..self.entities).map(|id| vec![id]).collect(),
                robot_ids: vec![0],
                plan: brain::plan::Plan {
                    digest: 0,
                    predicted_completion_s: 100.0,
                    tasks: vec![tasks],
                    roles: vec![Role::P1],
                    sweeps_done_s: vec![0.0; self.entities],
                    learning_episodes: 1,
                    q_updates: 0,
                    q_states: 0,
                    best_actions: Vec::new(),
                },
            }
        }
    }

    #[test]
    fn a_switch_the_plan_makes_is_no_surprise_beyond_the_paper_s_sizes_only() {
        let at_scale = brain::regions::WHOLE_ENTITIES + 1;
        let obeyed = |entities| SwitchToS {
            entities,
            planned: true,
            role_at_adoption: Role::P1,
        };
        assert!(
            !obeyed(at_scale).relearns(),
            "at scale the robot obeyed its plan"
        );
        assert!(
            obeyed(12).relearns(),
            "at the paper's sizes Table I compares with the final role, as it did"
        );
        let unplanned = SwitchToS {
            planned: false,
            ..obeyed(at_scale)
        };
        assert!(unplanned.relearns(), "a switch the plan does not make");
        let switched_before = SwitchToS {
            role_at_adoption: Role::S,
            ..obeyed(at_scale)
        };
        assert!(
            switched_before.relearns(),
            "switched under the plan before, while this one was being learned"
        );
    }

    #[test]
    fn a_sweep_that_did_not_land_triggers_relearning_once_the_pile_is_at_rest() {
        let (team, mut s, (pile, target)) = a_planned_sweep();
        assert_eq!(team.sweeps().len(), 1, "the plan sweeps the pair together");
        let [tx, ty] = s.objects[target].position;
        let [px, py] = s.objects[pile].position;
        // Pushed half way: 0.29 m from where it lay, 0.29 m short of its target.
        s.objects[pile].position = [(px + tx) / 2.0, (py + ty) / 2.0];
        assert!(
            !landed_off_after_rest(&team, s, false),
            "not pushed beyond 0.3 m yet: the sweep may still come"
        );
        // Pushed past its target, off to the side: pushed, at rest, and too far.
        s.objects[pile].position = [tx + 0.3, ty + 0.5];
        assert!(landed_off_after_rest(&team, s, false));
        s.robots[1].position = [tx + 0.3, ty + 0.9];
        assert!(
            !landed_off_after_rest(&team, s, true),
            "the sweeper is still at work beside it"
        );
        // Landed: on its target, within one pick.
        s.objects[pile].position = [tx - 0.1, ty];
        assert!(!landed_off_after_rest(&team, s, false));
    }
}
