use super::*;
use crate::fixtures::hand_made_plan;
use crate::hybrid_q::work_left::tests::{collect, plan_and_sensation, view_with_taken};
use protocol::{ObjectState, Role, Sensation};

/// `s` with robot `carrier` carrying object `load`, sensed.
fn carrying(mut s: Sensation, taken: &[usize], (carrier, load): (usize, usize)) -> View {
    s.objects[load].state = ObjectState::Carried as u8;
    s.robots[carrier].carrying = 1;
    view_with_taken(&s, taken)
}

/// `s` with robot `robot` a flexible S/P1 robot in role P1.
fn flexible_p1(s: &mut Sensation, robot: usize) {
    s.robots[robot].capability = protocol::Capability::SweepOrPick1 as u8;
    s.robots[robot].role = Role::P1 as u8;
    s.robots[robot].target_role = Role::P1 as u8;
}

/// Robot 0 has delivered its one collect; robot 1 carries object 1 and has the collect
/// of object 2 ahead. Lone objects lie along y = 6 (object 2 at x = 1.1), the deposit at
/// (5, 5), robot r at (1 + r, 1).
fn carrier_and_idle() -> (TeamPlan, Sensation) {
    plan_and_sensation(&[vec![collect(0)], vec![collect(1), collect(2)]], 3)
}

#[test]
fn a_carrier_s_last_collect_goes_to_the_idle_robot_that_can_set_out_sooner() {
    let (team, s) = carrier_and_idle();
    let view = carrying(s, &[0], (1, 1));
    let moves = due(&team, &Takes::of(&team), &view, false);
    assert_eq!(
        moves,
        vec![HandOver {
            from: 1,
            to: 0,
            index: 1,
            entity: 2,
            role: Role::P2,
        }]
    );
}

#[test]
fn a_carrier_next_to_the_pile_gives_it_up_all_the_same_its_way_is_by_the_deposit() {
    let (team, mut s) = carrier_and_idle();
    s.robots[1].position = [1.1, 5.7];
    let view = carrying(s, &[0], (1, 1));
    assert_eq!(due(&team, &Takes::of(&team), &view, false).len(), 1);
    s.robots[1].carrying = 0;
    s.objects[1].state = protocol::ObjectState::Deposited as u8;
    let view = view_with_taken(&s, &[0]);
    assert!(
        due(&team, &Takes::of(&team), &view, false).is_empty(),
        "empty-handed there, it keeps it"
    );
}

#[test]
fn a_carrier_at_the_deposit_keeps_its_collect() {
    let (team, mut s) = carrier_and_idle();
    s.robots[1].position = [5.0, 5.2];
    let view = carrying(s, &[0], (1, 1));
    assert!(due(&team, &Takes::of(&team), &view, false).is_empty());
}

#[test]
fn a_collect_under_way_goes_to_an_idle_robot_nearer_the_pile() {
    let lists = [vec![collect(0)], vec![collect(1)]];
    let (team, mut s) = plan_and_sensation(&lists, 2);
    let takes = Takes::of(&team);
    // Object 1 lies at (0.8, 6): robot 0, at (1, 1), is nearer than robot 1 at (2, 1).
    let moves = due(&team, &takes, &view_with_taken(&s, &[0]), false);
    assert_eq!(moves.len(), 1);
    assert_eq!((moves[0].from, moves[0].to), (1, 0));
    s.robots[1].position = [0.8, 5.5];
    assert!(
        due(&team, &takes, &view_with_taken(&s, &[0]), false).is_empty(),
        "robot 1 is nearly there"
    );
}

#[test]
fn nothing_moves_without_an_idle_robot_or_with_two_collects_ahead() {
    let (team, s) = carrier_and_idle();
    assert!(
        due(&team, &Takes::of(&team), &carrying(s, &[], (1, 1)), false).is_empty(),
        "robot 0 still has its collect"
    );
    let lists = [vec![collect(0)], vec![collect(1), collect(2), collect(3)]];
    let (team, s) = plan_and_sensation(&lists, 4);
    let view = carrying(s, &[0], (1, 1));
    assert!(
        due(&team, &Takes::of(&team), &view, false).is_empty(),
        "two collects ahead: the team relearns (work_left)"
    );
}

#[test]
fn a_taker_whose_role_cannot_take_the_collect_in_one_trip_gets_nothing() {
    let (_, mut s) = plan_and_sensation(&[vec![], vec![]], 4);
    flexible_p1(&mut s, 0);
    let view = view_with_taken(&s, &[]);
    // Entity 2 holds objects 2 and 3 (0.3 m apart), a P2 collect.
    let members = vec![vec![0], vec![1], vec![2, 3]];
    let lists = vec![
        vec![PlanAction::collect(0, Role::P1)],
        vec![collect(1), collect(2)],
    ];
    let team = hand_made_plan(&view, members, lists, vec![Role::P1, Role::P2]);
    let takes = Takes::of(&team);
    assert!(due(&team, &takes, &carrying(s, &[0], (1, 1)), false).is_empty());
    // One of the two taken by robot 1 meanwhile: robot 0 takes the other in one trip.
    let moves = due(&team, &takes, &carrying(s, &[0, 3], (1, 1)), false);
    assert_eq!(moves[0].collect(), PlanAction::collect(2, Role::P1));
}

#[test]
fn a_pile_that_sweeps_bring_objects_onto_is_not_handed_over() {
    let sweep = PlanAction::Sweep { from: 3, to: 2 };
    let lists = [vec![collect(0)], vec![collect(1), collect(2)], vec![sweep]];
    let (team, s) = plan_and_sensation(&lists, 4);
    let view = carrying(s, &[0], (1, 1));
    assert!(due(&team, &Takes::of(&team), &view, false).is_empty());
}

#[test]
fn a_move_changes_two_lists_and_the_digest_is_the_new_lists() {
    let (team, s) = carrier_and_idle();
    let view = carrying(s, &[0], (1, 1));
    let moved = due(&team, &Takes::of(&team), &view, false)[0];
    let mut mine = team.clone();
    apply(&mut mine, &moved);
    let lists = &mine.plan.tasks;
    assert_eq!(
        mine.plan.digest,
        brain::plan::digest(lists, &mine.plan.roles)
    );
    assert_ne!(
        mine.plan.digest,
        brain::plan::digest(&team.plan.tasks, &team.plan.roles)
    );
    assert_eq!(mine.tasks_of(0), &[collect(0), collect(2)]);
    assert_eq!(mine.tasks_of(1), &[collect(1)]);
    assert!(
        due(&mine, &Takes::of(&mine), &view, false).is_empty(),
        "moved once"
    );
}

#[test]
fn a_robot_with_a_switch_still_ahead_takes_nothing() {
    // Robot 0 collects object 0 as P1, then switches to S: a collect after that switch
    // would never be made.
    let (_, mut s) = plan_and_sensation(&[vec![], vec![]], 3);
    flexible_p1(&mut s, 0);
    let view = view_with_taken(&s, &[]);
    let members = (0..3).map(|o| vec![o]).collect();
    let lists = vec![
        vec![
            PlanAction::collect(0, Role::P1),
            PlanAction::Switch { to: Role::S },
        ],
        vec![collect(1), collect(2)],
    ];
    let team = hand_made_plan(&view, members, lists, vec![Role::S, Role::P2]);
    let takes = Takes::of(&team);
    assert!(due(&team, &takes, &carrying(s, &[0], (1, 1)), false).is_empty());
    let mut switched = s;
    switched.robots[0].role = Role::S as u8;
    switched.robots[0].target_role = Role::S as u8;
    assert!(
        due(&team, &takes, &carrying(switched, &[0], (1, 1)), false).is_empty(),
        "a sweeper takes no collect"
    );
}
