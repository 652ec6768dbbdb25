//! The relearning triggers' tests: plans and views built by hand, for the planned
//! switch, the nudge, the swept pile that did not land and the plan that runs dry, at
//! and beyond the paper's sizes.

use super::*;
use crate::fixtures::{hand_made_plan, sensation};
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
    /// P2 robots in the team besides it, with nothing to do.
    teammates: usize,
}

impl SwitchToS {
    /// Whether the team relearns when robot 0, an S/P1 robot in P1, starts a switch
    /// to S.
    fn relearns(&self) -> bool {
        let objects: Vec<[f32; 2]> = (0..self.entities)
            .map(|i| [0.5 + 0.3 * (i % 30) as f32, 0.5 + 0.3 * (i / 30) as f32])
            .collect();
        let mut robots = vec![([9.0, 9.0], Capability::SweepOrPick1)];
        robots.extend((0..self.teammates).map(|i| ([1.0 + i as f32, 9.0], Capability::P2)));
        let mut s = sensation(&robots, &objects);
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
        let team = self.plan(&before);
        let adopted = Adopted {
            takes: Takes::of(&team),
            team,
            view: before.clone(),
            roles_at_adoption: [self.role_at_adoption]
                .into_iter()
                .chain(std::iter::repeat_n(Role::P2, self.teammates))
                .collect(),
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
        tasks.extend((0..self.entities).map(|entity| PlanAction::collect(entity, Role::P1)));
        let members = (0..self.entities).map(|id| vec![id]).collect();
        let mut lists = vec![tasks];
        lists.resize(1 + self.teammates, Vec::new());
        let mut roles = vec![Role::P1];
        roles.resize(1 + self.teammates, Role::P2);
        hand_made_plan(view, members, lists, roles)
    }
}

#[test]
fn a_switch_the_plan_makes_is_no_surprise_beyond_the_paper_s_sizes_only() {
    let at_scale = brain::regions::WHOLE_ENTITIES + 1;
    let obeyed = |entities| SwitchToS {
        entities,
        planned: true,
        role_at_adoption: Role::P1,
        teammates: 2,
    };
    assert!(
        !obeyed(at_scale).relearns(),
        "at scale the robot obeyed its plan"
    );
    assert!(
        obeyed(12).relearns(),
        "at the paper's sizes Table I compares with the final role, as it did"
    );
    let a_large_team = SwitchToS {
        teammates: 3,
        ..obeyed(12)
    };
    assert!(
        !a_large_team.relearns(),
        "a team of four is beyond the paper's sizes on a small field too"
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

/// Whether the team relearns when object 1 of a pair (entity 0, the objects 0.1 m
/// apart) is nudged `away` m farther from its partner, among `entities` entities in
/// all (the others lone objects), with a P2 robot collecting them all.
fn relearns_after_a_nudge(entities: usize, away: f32) -> bool {
    relearns_after_nudging(1, entities, away)
}

/// The same for object 2, the first lone object, nudged `away` m along x.
fn relearns_after_a_nudge_of_a_lone_object(entities: usize, away: f32) -> bool {
    relearns_after_nudging(2, entities, away)
}

fn relearns_after_nudging(object: usize, entities: usize, away: f32) -> bool {
    let mut objects = vec![[3.0, 3.0], [3.1, 3.0]];
    objects.extend(
        (0..entities - 1).map(|i| [0.5 + 0.3 * (i % 30) as f32, 6.0 + 0.3 * (i / 30) as f32]),
    );
    let mut s = sensation(&[([9.0, 9.0], Capability::P2)], &objects);
    let config = BrainConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let before = sense(&s, &config.noise, &mut rng);
    s.objects[object].position[0] += away;
    s.stamp.tick += 1;
    s.sim_time_s += 0.05;
    let after = sense(&s, &config.noise, &mut rng);
    let mut members: Vec<Vec<usize>> = vec![vec![0, 1]];
    members.extend((2..objects.len()).map(|o| vec![o]));
    let collects = (0..entities)
        .map(|entity| PlanAction::collect(entity, Role::P2))
        .collect();
    let team = hand_made_plan(&before, members, vec![collects], vec![Role::P2]);
    let adopted = Adopted {
        takes: Takes::of(&team),
        team,
        view: before.clone(),
        roles_at_adoption: vec![Role::P2],
        at_time_s: 0.0,
        sweeps_due_s: 0.0,
    };
    let settling = Settling::default();
    inconsistent(
        &adopted,
        Some(&before),
        &after,
        s.sim_time_s,
        &settling,
        &config,
    )
}

#[test]
fn beyond_the_paper_s_sizes_a_nudge_that_leaves_one_pick_is_no_surprise() {
    let at_scale = brain::regions::WHOLE_ENTITIES + 1;
    // Slack 0.33 m from the pair's centre; one pick takes two objects within 0.28 m
    // of their centroid, so up to 0.56 m apart.
    assert!(!relearns_after_a_nudge(at_scale, 0.1), "within the slack");
    assert!(
        !relearns_after_a_nudge(at_scale, 0.4),
        "past the slack, 0.5 m apart: still one pick"
    );
    assert!(
        relearns_after_a_nudge(at_scale, 0.6),
        "0.7 m apart: two trips where the plan counts one"
    );
    assert!(
        relearns_after_a_nudge(12, 0.4),
        "at the paper's sizes Table I's displacement stands"
    );
    assert!(
        relearns_after_a_nudge_of_a_lone_object(at_scale, 2.0),
        "pushed 2 m: a trip the plan does not count on"
    );
    assert!(!relearns_after_a_nudge_of_a_lone_object(at_scale, 0.5));
}

#[test]
fn a_robot_done_while_a_teammate_has_two_collects_ahead_relearns_beyond_the_paper_s_sizes_only() {
    use crate::hybrid_q::work_left::tests::{collect, plan_and_sensation, view_with_taken};
    let relearns = |entities: usize, robots: usize| {
        let mut lists = vec![vec![collect(0)], (1..entities).map(collect).collect()];
        lists.resize(robots, Vec::new());
        let (team, s) = plan_and_sensation(&lists, entities);
        let planned_on = view_with_taken(&s, &[]);
        let adopted = Adopted {
            takes: Takes::of(&team),
            team,
            view: planned_on,
            roles_at_adoption: vec![Role::P2; robots],
            at_time_s: 0.0,
            sweeps_due_s: 0.0,
        };
        let done = view_with_taken(&s, &[0]);
        let config = BrainConfig::default();
        inconsistent(&adopted, None, &done, 1.0, &Settling::default(), &config)
    };
    assert!(relearns(brain::regions::WHOLE_ENTITIES + 1, 2));
    assert!(
        !relearns(12, 3),
        "at the paper's sizes Table I alone decides"
    );
    assert!(
        relearns(12, 4),
        "a team of four is beyond the paper's sizes"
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
