//! The `leader` consensus mode's part of the brain: who leads, the view a leader sends,
//! and the views a robot heard, each for the tick it may act on it.
//!
//! The leader is the lowest-id robot alive in the sensation: every robot reads the same
//! liveness, so every robot agrees who leads at every tick, and when a leader dies the
//! next one takes over at the tick its death shows. A view perceived at tick t is acted
//! on at the first tick after t (see `Policy::hear`), and the plan made on it is adopted
//! at t + `plan_lag_ticks` by every robot, the leader included (so the lag must be at
//! least 2 ticks: [`MIN_PLAN_LAG_TICKS`]).

use brain::sensation::{SeenObject, SeenRobot, View};
use protocol::team::view::grid_step;
use protocol::team::{CompactView, ViewObject, ViewRobot};
use protocol::{Capability, Role, Sensation};

/// A follower starts planning on a view of tick t at t + 1 and must adopt its plan at
/// t + lag as the leader does, so the lag is at least this.
pub const MIN_PLAN_LAG_TICKS: u64 = 2;

/// The robot that leads at `sensation`'s tick: the lowest id alive.
pub(super) fn leader(sensation: &Sensation) -> Option<usize> {
    sensation.robots().iter().position(|r| r.alive == 1)
}

/// What a leader sends of `view`.
pub(super) fn compact(view: &View) -> CompactView {
    let objects: Vec<ViewObject> = view
        .objects
        .iter()
        .map(|o| ViewObject {
            id: o.id,
            position: o.position,
        })
        .collect();
    let robots: Vec<ViewRobot> = view
        .robots
        .iter()
        .map(|r| ViewRobot {
            position: r.position,
            role: r.role as u8,
            alive: r.alive,
            carrying: r.carrying.min(u8::MAX as u32) as u8,
            busy_s: r.busy_s,
        })
        .collect();
    CompactView::pack(&objects, &robots, grid_step(view.info.arena))
}

/// The view every robot plans on, from a leader's `compact` view of tick `tick` (valid:
/// the team channel checked it); what every robot knows alike (the arena, the robots'
/// capabilities, which objects are taken) comes from its own `sensation`. The leader
/// plans on this too, not on its own view, so that the numbers are the same to the bit.
pub(super) fn expand(compact: &CompactView, tick: u64, sensation: &Sensation) -> View {
    let (objects, robots) = compact.unpack().unwrap_or_default();
    let seen = sensation.robots();
    View {
        tick,
        objects: objects
            .into_iter()
            .filter(|o| o.id < sensation.object_count as usize)
            .map(|o| SeenObject {
                id: o.id,
                position: o.position,
            })
            .collect(),
        taken: sensation
            .objects()
            .iter()
            .enumerate()
            .filter(|(_, o)| o.state != protocol::ObjectState::Free as u8)
            .map(|(id, _)| id)
            .collect(),
        robots: robots
            .into_iter()
            .enumerate()
            .map(|(id, r)| SeenRobot {
                id,
                position: r.position,
                capability: seen
                    .get(id)
                    .and_then(|s| Capability::from_code(s.capability))
                    .unwrap_or(Capability::S),
                role: Role::from_code(r.role).unwrap_or(Role::S),
                alive: r.alive,
                carrying: r.carrying as u32,
                busy_s: r.busy_s,
            })
            .collect(),
        info: sensation.info,
    }
}

/// The views heard from other robots, until they are due.
#[derive(Debug, Default)]
pub(super) struct Inbox {
    /// (tick perceived, sender, view).
    views: Vec<(u64, u32, CompactView)>,
}

impl Inbox {
    pub(super) fn hear(&mut self, tick: u64, sender: u32, view: CompactView) {
        self.views.push((tick, sender, view));
    }

    /// The newest view perceived before `now` (ties: the lowest sender, then the last
    /// heard of its views), if any; older ones are dropped, newer ones kept for later. A
    /// view that does not fit this arena (another number of robots) is dropped.
    pub(super) fn take_due(&mut self, now: u64, robots: usize) -> Option<(u64, CompactView)> {
        let (due, later): (Vec<_>, Vec<_>) = self.views.drain(..).partition(|v| v.0 < now);
        self.views = later;
        let fits = |view: &CompactView| view.unpack().is_ok_and(|(_, r)| r.len() == robots);
        due.into_iter()
            .enumerate()
            .filter(|(_, (_, _, view))| fits(view))
            .max_by_key(|&(heard, (tick, sender, _))| (tick, std::cmp::Reverse(sender), heard))
            .map(|(_, (tick, _, view))| (tick, view))
    }

    /// Forgets the views perceived at `tick` or later: the world went back to `tick`,
    /// and those views belong to a run that did not happen.
    pub(super) fn forget_from(&mut self, tick: u64) {
        self.views.retain(|v| v.0 < tick);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use brain::sensation::NoiseModel;
    use rand::SeedableRng;

    fn a_sensation() -> Sensation {
        sensation(
            &[
                ([1.0, 1.0], Capability::P2),
                ([3.3, 1.7], Capability::SweepOrPick1),
            ],
            &[[2.1, 2.2], [8.7, 2.3]],
        )
    }

    fn noisy_view(s: &Sensation, seed: u64) -> View {
        let noise = NoiseModel {
            position_sigma: 0.05,
            ..NoiseModel::default()
        };
        brain::sensation::sense(s, &noise, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
    }

    #[test]
    fn leader_and_followers_plan_on_the_same_numbers() {
        let s = a_sensation();
        let view = noisy_view(&s, 0);
        let sent = compact(&view);
        let bytes = protocol::codec::encode::<_, 4096>(&sent).unwrap();
        let received: CompactView = protocol::codec::decode::<_, 4096>(&bytes).unwrap();
        let followed = expand(&received, view.tick, &s);
        assert_eq!(
            followed,
            expand(&sent, view.tick, &s),
            "the leader's own plan view"
        );
        assert_eq!(compact(&followed), sent, "a fixed point");
        for (a, b) in followed.objects.iter().zip(&view.objects) {
            assert!(
                geometry::distance(a.position, b.position) < 1e-3,
                "{a:?} {b:?}"
            );
        }
        assert_eq!(followed.robots.len(), 2);
        assert_eq!(followed.robots[1].capability, Capability::SweepOrPick1);
    }

    #[test]
    fn the_lowest_live_robot_leads_and_the_newest_due_view_wins() {
        let mut s = a_sensation();
        assert_eq!(leader(&s), Some(0));
        s.robots[0].alive = 0;
        assert_eq!(leader(&s), Some(1), "the next takes over");
        let view = |seed| compact(&noisy_view(&s, seed));
        let mut inbox = Inbox::default();
        inbox.hear(4, 0, view(1));
        inbox.hear(5, 0, view(2));
        inbox.hear(6, 0, view(3));
        assert_eq!(inbox.take_due(6, 2).unwrap().0, 5, "tick 6 is not due at 6");
        assert_eq!(inbox.take_due(7, 2).unwrap().1, view(3));
        assert!(inbox.take_due(8, 2).is_none());
        inbox.hear(9, 1, view(1));
        assert!(inbox.take_due(10, 3).is_none(), "another arena's view");
        inbox.hear(11, 1, view(1));
        inbox.hear(11, 0, view(2));
        inbox.hear(11, 1, view(3));
        assert_eq!(
            inbox.take_due(12, 2).unwrap().1,
            view(2),
            "the lowest sender"
        );
        inbox.hear(12, 1, view(1));
        inbox.hear(12, 1, view(3));
        assert_eq!(inbox.take_due(13, 2).unwrap().1, view(3), "its last word");
        inbox.hear(20, 1, view(1));
        inbox.hear(30, 1, view(2));
        inbox.forget_from(30);
        assert_eq!(
            inbox.take_due(40, 2).unwrap().0,
            20,
            "the rewound run's view is gone"
        );
    }
}
