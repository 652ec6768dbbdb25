//! A collect of an entity that the plan sweeps other piles onto waits for them: the
//! robot's side of the paper's cooperation between sweeper and pickers, read off the
//! common sensation (no messages), waiting off the entity and out of the sweeper's way.

use geometry::distance;
use protocol::Sensation;

use crate::settling::{AT_REST_S, STILL_WITHIN};
use crate::task::is_free;

/// A collect of an entity that the plan sweeps other objects onto waits for them: until
/// the swept objects still free have come to rest, and either one pick would take a full
/// load, or all swept ones were pushed and no sweeper is at work near them (a pile that
/// landed off the centre is as gathered as it will get); or until the deadline. Objects
/// NP saw apart may lie just beyond one pick before any sweep: near is not enough.
pub(super) struct Gathering {
    center: [f32; 2],
    swept: Vec<usize>,
    /// Where each swept object lay when planned: the centre of its entity.
    origins: Vec<[f32; 2]>,
    deadline_s: f64,
    /// The swept objects' positions at the previous check, and since when none moved.
    last: Vec<[f32; 2]>,
    still_since_s: Option<f64>,
}

/// A swept object farther than this from where it was planned has been pushed, m.
pub(super) const PUSHED_BEYOND: f32 = 0.3;
/// How far from the entity a collect waits for its sweeps, m.
const WAIT_OFF_ENTITY: f32 = 1.0;
/// A pushed pile with no sweeper at work this close is left alone by the sweepers, m.
pub(super) const SWEEPER_CLEAR: f32 = 1.0;
/// A sweeper moving faster than this is at work, m/s.
const SWEEPER_AT_WORK: f32 = 0.05;

impl Gathering {
    pub(super) fn new(
        center: [f32; 2],
        swept: Vec<usize>,
        origins: Vec<[f32; 2]>,
        deadline_s: f64,
    ) -> Self {
        Self {
            center,
            swept,
            origins,
            deadline_s,
            last: Vec::new(),
            still_since_s: None,
        }
    }

    /// `full_load`: whether one pick would now take the collect's full share.
    pub(super) fn ready(&mut self, sensation: &Sensation, full_load: bool) -> bool {
        let now = sensation.sim_time_s;
        let free: Vec<(usize, [f32; 2])> = self
            .swept
            .iter()
            .enumerate()
            .filter(|&(_, &o)| is_free(sensation, o))
            .map(|(i, &o)| (i, sensation.objects[o].position))
            .collect();
        let positions: Vec<[f32; 2]> = free.iter().map(|&(_, p)| p).collect();
        let moved = positions.len() != self.last.len()
            || positions
                .iter()
                .zip(&self.last)
                .any(|(p, q)| distance(*p, *q) >= STILL_WITHIN as f32);
        self.last = positions;
        if moved {
            self.still_since_s = None;
        } else {
            self.still_since_s.get_or_insert(now);
        }
        if now >= self.deadline_s {
            return true;
        }
        // Only a pile at rest: the pick chooses its objects where they lie when the
        // collect starts, and a pile still sliding in would leave its target out.
        let at_rest = self
            .still_since_s
            .is_some_and(|since| now - since >= AT_REST_S);
        if !at_rest {
            return false;
        }
        let pushed = free
            .iter()
            .all(|&(i, p)| distance(p, self.origins[i]) > PUSHED_BEYOND);
        // An idle sweeper may wait beside the pile it pushed last; only one at work counts.
        let sweeper_near = sensation.robots().iter().any(|r| {
            r.alive == 1
                && r.role == protocol::Role::S as u8
                && crate::motion::length(r.velocity) > SWEEPER_AT_WORK
                && free
                    .iter()
                    .any(|&(_, p)| distance(p, r.position) <= SWEEPER_CLEAR)
        });
        full_load || (pushed && !sweeper_near)
    }

    /// Wait a little off the entity, on the side away from the piles swept onto it: the
    /// sweeper lines up behind each pile and pushes it towards the entity, so the deposit's
    /// side may lie right on its way (a sweeper then shoves the waiting picker instead of
    /// the pile).
    pub(super) fn waiting_point(&self, sensation: &Sensation) -> [f32; 2] {
        use crate::motion::{add, along, scale, sub, unit};
        let info = &sensation.info;
        let towards_piles = self
            .origins
            .iter()
            .fold([0.0, 0.0], |sum, &o| add(sum, unit(sub(o, self.center))));
        let away = if crate::motion::length(towards_piles) > 0.1 {
            scale(unit(towards_piles), -1.0)
        } else {
            // Piles on all sides: wait beside the first one's way.
            let first = unit(sub(self.origins[0], self.center));
            [-first[1], first[0]]
        };
        let point = along(self.center, away, WAIT_OFF_ENTITY);
        let margin = info.robot_radius + 0.1;
        [
            point[0].clamp(margin, info.arena[0] - margin),
            point[1].clamp(margin, info.arena[1] - margin),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use crate::hybrid_q::picks::choose;
    use crate::hybrid_q::steps::share;
    use protocol::Capability;

    /// Objects 0 and 1 lie 0.58 m apart: near each other, but beyond one pick (NP's pick
    /// radius is 0.28 m, so one pick spans 0.56 m). The plan sweeps 1 onto 0.
    fn a_pair_just_beyond_one_pick() -> (Sensation, Gathering) {
        let s = sensation(
            &[([2.0, 8.0], Capability::P2), ([9.0, 9.0], Capability::S)],
            &[[7.0, 8.0], [7.58, 8.0]],
        );
        let gathering = Gathering::new([7.0, 8.0], vec![1], vec![[7.58, 8.0]], 100.0);
        (s, gathering)
    }

    fn full_load(s: &Sensation) -> bool {
        let members = [0, 1];
        choose(&members, 2, 0.28, s, 0).len() >= share(&members, 2, s)
    }

    /// Checks readiness over `seconds` of an unchanging world, tick by tick.
    fn ready_after(gathering: &mut Gathering, s: &mut Sensation, seconds: f64) -> bool {
        let mut ready = false;
        for _ in 0..(seconds / 0.05) as usize {
            s.sim_time_s += 0.05;
            ready = gathering.ready(s, full_load(s));
        }
        ready
    }

    #[test]
    fn a_collect_waits_for_a_sweep_onto_objects_just_beyond_one_pick() {
        let (mut s, mut gathering) = a_pair_just_beyond_one_pick();
        assert!(!full_load(&s));
        assert!(
            !ready_after(&mut gathering, &mut s, 5.0),
            "near is not one pick: the sweep has yet to come"
        );
        // The sweep lands: the pair now fits one pick, and is ready once at rest.
        s.objects[1].position = [7.1, 8.0];
        assert!(!gathering.ready(&s, full_load(&s)), "just moved");
        assert!(ready_after(&mut gathering, &mut s, 1.5));
    }

    #[test]
    fn a_pile_pushed_off_its_target_is_ready_once_no_sweeper_works_near_it() {
        let (mut s, mut gathering) = a_pair_just_beyond_one_pick();
        // Pushed, but landed beside the target, and the sweeper stopped next to it.
        s.objects[1].position = [7.3, 8.6];
        s.robots[1].position = [7.3, 8.3];
        assert!(ready_after(&mut gathering, &mut s, 1.5), "an idle sweeper");
        s.robots[1].velocity = [0.3, 0.0];
        assert!(
            !ready_after(&mut gathering, &mut s, 1.5),
            "a sweeper at work"
        );
    }

    #[test]
    fn a_collect_waits_on_the_far_side_from_the_piles_swept_in() {
        let (s, _) = a_pair_just_beyond_one_pick();
        let from_the_east = Gathering::new([7.0, 8.0], vec![1], vec![[8.0, 8.0]], 100.0);
        let point = from_the_east.waiting_point(&s);
        assert!(
            (point[0] - 6.0).abs() < 1e-4 && (point[1] - 8.0).abs() < 1e-4,
            "west of the entity, got {point:?}"
        );
        let by_a_wall = Gathering::new([9.5, 8.0], vec![1], vec![[8.5, 8.0]], 100.0);
        let point = by_a_wall.waiting_point(&s);
        assert!(point[0] <= 10.0 - 0.25, "inside the arena, got {point:?}");
    }
}
