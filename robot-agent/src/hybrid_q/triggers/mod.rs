//! When the team relearns: Table I's inconsistencies between the perception and the one
//! the plan was made on (`brain::relearn`), as this robot reads them.
//!
//! Relearning triggers: an object missing, appearing, or displaced beyond the tolerance
//! from where the plan saw it (compared with the plan's view, so that slow pushes add
//! up) and out of its entity (farther than the pick radius plus the tolerance from the
//! entity's centre: a nudge within its entity changes nothing the plan relies on;
//! beyond the paper's sizes, neither does one within twice the slack that leaves its
//! entity's objects in the picks the plan counts on; objects the plan itself sweeps are
//! exempt while its sweeps run), a swept pile that came to rest off its target (pushed,
//! still for a second, no sweeper at work near it, and either not where the plan puts
//! it, or the objects gathered there too scattered for the picks the plan counts on: a
//! sweep that did not land), a robot that died, a role changed other than planned
//! (beyond the paper's sizes, a switch the robot's plan makes from the role the plan
//! saw it in counts as planned), and a plan overdue by half its predicted time plus 10
//! s with objects still out; beyond the paper's sizes, also a robot that has done its
//! whole list while a teammate has two collects or more ahead ([`work_left`]). All of
//! these are read off the common sensation, so think-alike robots trigger together.
//!
//! "Beyond the paper's sizes" is of the field or of the team (more than 24 entities, or
//! more than 3 robots: `regions::team_beyond_the_paper`), as for dealing the lists. A
//! large team's end game is a small field: with the field's size alone, a team of 32
//! fell back to the paper's rules once 24 entities were left, and relearned at every
//! switch a plan made mid-list, each time dealing the last far objects to other robots
//! (docs/PERFORMANCE.md, "The end game of a large team").

use brain::model::PlanAction;
use brain::pipeline::{BrainConfig, TeamPlan};
use brain::regions::team_beyond_the_paper;
use brain::relearn::{inconsistencies, Inconsistency};
use brain::sensation::View;
use geometry::distance;
use protocol::Role;

use super::gathering::{PUSHED_BEYOND, SWEEPER_CLEAR};
use super::picks::{in_full_picks, pick_radius};
use super::work_left::{self, Takes};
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
    /// What a collect of each of its entities takes.
    pub(super) takes: Takes,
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
    let at_scale = team_beyond_the_paper(adopted.team.entities.len(), adopted.team.robot_ids.len());
    // Whether an inconsistency other than a displacement is a surprise to the plan.
    let unplanned = |i: &Inconsistency| match *i {
        Inconsistency::RoleChanged { robot, to } => {
            !(at_scale && switched_by_this_plan(adopted, robot, to))
        }
        _ => true,
    };
    let radius = pick_radius(config, view.info.reach);
    // Whether a displaced object lies where the plan can still take it as it counted on.
    let still_planned = |object: usize| {
        swept.contains(&object)
            || where_the_plan_puts_it(&adopted.team, view, object, slack)
            || (at_scale && nudged_only(adopted, view, object, slack, radius))
    };
    let drifted = inconsistencies(&adopted.view, view, &planned_roles, tolerance)
        .into_iter()
        .any(|i| match i {
            Inconsistency::Displaced { object, .. } => !still_planned(object),
            _ => unplanned(&i),
        });
    let landed_off = landed_off(&adopted.team, view, settling, now, slack, radius);
    let changed = previous.is_some_and(|previous| {
        inconsistencies(previous, view, &planned_roles, f64::INFINITY)
            .iter()
            .any(|i| !matches!(i, Inconsistency::Displaced { .. }) && unplanned(i))
    });
    let predicted = adopted.team.plan.predicted_completion_s;
    let overdue = now - adopted.at_time_s > predicted * 1.5 + 10.0;
    let overdue = overdue && !view.objects.is_empty();
    let ran_dry = at_scale && work_left::ran_dry(&adopted.team, &adopted.takes, view, sweeping);
    let relearns = drifted || landed_off || changed || overdue || ran_dry;
    if relearns {
        tracing::debug!(
            tick = view.tick,
            drifted,
            landed_off,
            changed,
            overdue,
            ran_dry,
            "relearning: {:?}",
            inconsistencies(&adopted.view, view, &planned_roles, tolerance)
        );
    }
    relearns
}

/// Beyond the paper's sizes: whether `object` was only nudged. It lies within twice
/// `slack` of the centre of the entity the plan puts it in (along its sweeps), and the
/// objects a collect of that entity takes, as they lie now, still go in the picks the
/// plan counts on. A collect takes its entity's members where they lie
/// (`picks::choose`), so such a nudge lengthens a trip by about a metre, and a
/// relearning would reshuffle every robot's list for it: on one layout of 32 robots and
/// 256 objects, 16 of 25 relearnings came from nudges alone, each object pushed just
/// past the slack (0.33–0.39 m from its entity's centre against 0.33 m). At the paper's
/// sizes Table I's displacement stands.
fn nudged_only(adopted: &Adopted, view: &View, object: usize, slack: f64, radius: f32) -> bool {
    let team = &adopted.team;
    let Some(entity) = team.entity_of(object).map(|e| team.swept_to(e)) else {
        return false;
    };
    let seen = |o: &usize| view.objects.iter().find(|seen| seen.id == *o);
    let near = seen(&object)
        .is_some_and(|o| distance(o.position, team.entities[entity].center) <= 2.0 * slack);
    let lying: Vec<[f32; 2]> = adopted
        .takes
        .objects_of(entity)
        .iter()
        .filter_map(seen)
        .map(|seen| to_f32(seen.position))
        .collect();
    near && in_full_picks(&lying, radius)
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
        .map(|r| team.role_of(r.id).unwrap_or(r.role))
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
    let Some(mut entity) = team.entity_of(object) else {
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
mod tests;
