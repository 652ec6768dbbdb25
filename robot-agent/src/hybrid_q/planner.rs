//! Where a robot's plans are computed: the brain's NP → DP → reschedule pass
//! (`brain::pipeline::perceive_and_plan`) behind a small trait, so that relearning need
//! not freeze motion.
//!
//! The policy starts a plan at tick t and collects it at its adoption tick t +
//! `plan_lag_ticks`, and only then, however fast the planner is: a plan's result never
//! shows before its tick, so every planner gives the same plan at the same tick.
//! [`ThreadPlanner`] computes on a worker thread, meanwhile the robot goes on with its
//! current task (the robot-agent process and the default everywhere); [`InlinePlanner`]
//! computes at the start, in the calling thread (for in-process use, where the episodes
//! already run in parallel).

use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use brain::hybrid_state::StateKey;
use brain::model::PlanAction;
use brain::pipeline::{perceive_and_plan, BrainConfig, TeamPlan};
use brain::q_learning::QTable;
use brain::sensation::View;

/// The Q table handed to the planner and back, so that relearning warm-starts.
pub type Table = QTable<StateKey, PlanAction>;

/// What a finished plan hands back: the plan, the table it learned in, and the view it
/// was made on.
pub type Planned = (TeamPlan, Table, View);

/// Computes plans for the policy, one at a time.
pub trait Planner: Send {
    /// Starts planning `view` with `config`, warm-starting from `table`. The policy starts
    /// a plan only once it has taken the previous one.
    fn start(&mut self, view: View, config: BrainConfig, table: Table);

    /// The plan started last, waiting for it if it is still being computed; `None` if no
    /// plan is under way. The policy calls it only at the plan's adoption tick.
    fn take(&mut self) -> Option<Planned>;
}

/// One plan, as the profile span `plan`.
fn plan_profiled(view: &View, config: &BrainConfig, table: &mut Table) -> TeamPlan {
    let _span = tracing::trace_span!(target: "profile", "plan").entered();
    perceive_and_plan(view, config, table)
}

/// Plans on a worker thread: [`Planner::take`] joins it.
#[derive(Default)]
pub struct ThreadPlanner {
    worker: Option<JoinHandle<Planned>>,
    /// A plan made inline, when no thread could be started.
    done: Option<Planned>,
}

impl Planner for ThreadPlanner {
    fn start(&mut self, view: View, config: BrainConfig, table: Table) {
        // A plan abandoned (the team changed) still ends before the next starts: no
        // stray worker keeps a core.
        if let Some(abandoned) = self.worker.take() {
            let _ = abandoned.join();
        }
        self.done = None;
        // The inputs wait in a slot the worker takes them from: if no thread can be
        // started, they are still here to plan with.
        let inputs = Arc::new(Mutex::new(Some((view, config, table))));
        let for_worker = Arc::clone(&inputs);
        let spawned = std::thread::Builder::new()
            .name("planner".into())
            .spawn(move || {
                let taken = for_worker.lock().map(|mut slot| slot.take());
                let (view, config, mut table) = taken
                    .ok()
                    .flatten()
                    .expect("the inputs wait for the worker");
                let team = plan_profiled(&view, &config, &mut table);
                (team, table, view)
            });
        match spawned {
            Ok(worker) => self.worker = Some(worker),
            // No thread to be had (a loaded machine): plan here, as in-process.
            Err(e) => {
                tracing::warn!("cannot start the planner's thread ({e}); planning inline");
                let taken = inputs.lock().map(|mut slot| slot.take());
                if let Ok(Some((view, config, mut table))) = taken {
                    let team = plan_profiled(&view, &config, &mut table);
                    self.done = Some((team, table, view));
                }
            }
        }
    }

    fn take(&mut self) -> Option<Planned> {
        if let Some(done) = self.done.take() {
            return Some(done);
        }
        let worker = self.worker.take()?;
        Some(worker.join().expect("the planner does not panic"))
    }
}

/// Plans in the calling thread, at [`Planner::start`]; [`Planner::take`] hands the result
/// over.
#[derive(Default)]
pub struct InlinePlanner {
    done: Option<Planned>,
}

impl Planner for InlinePlanner {
    fn start(&mut self, view: View, config: BrainConfig, mut table: Table) {
        let team = plan_profiled(&view, &config, &mut table);
        self.done = Some((team, table, view));
    }

    fn take(&mut self) -> Option<Planned> {
        self.done.take()
    }
}

/// Which planner a hybrid-q policy is built with ([`crate::registry::PolicyOptions`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum PlannerKind {
    /// [`ThreadPlanner`]: what the robot-agent process uses.
    #[default]
    Thread,
    /// [`InlinePlanner`].
    Inline,
}

impl PlannerKind {
    pub fn build(self) -> Box<dyn Planner> {
        match self {
            PlannerKind::Thread => Box::<ThreadPlanner>::default(),
            PlannerKind::Inline => Box::<InlinePlanner>::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::sensation;
    use brain::sensation::sense;
    use protocol::Capability;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A view of a HeRe-like team (a P2, an S/P1) and a field of objects, some in pairs.
    fn a_view() -> View {
        let s = sensation(
            &[
                ([1.0, 1.0], Capability::P2),
                ([9.0, 1.0], Capability::SweepOrPick1),
            ],
            &[
                [2.0, 8.0],
                [2.3, 8.0],
                [7.0, 8.0],
                [7.58, 8.0],
                [8.0, 3.0],
                [3.0, 4.0],
            ],
        );
        sense(
            &s,
            &BrainConfig::default().noise,
            &mut ChaCha8Rng::seed_from_u64(0),
        )
    }

    /// Plans `view` with `planner` twice, the second warm-started from the first's table,
    /// as relearning does.
    fn plan_twice(planner: &mut dyn Planner, view: &View) -> (TeamPlan, TeamPlan, usize) {
        let config = BrainConfig::default();
        assert!(planner.take().is_none(), "nothing under way yet");
        planner.start(view.clone(), config.clone(), Table::default());
        let (first, table, seen) = planner.take().expect("started");
        assert_eq!(&seen, view, "the view it was made on comes back");
        assert!(planner.take().is_none(), "taken");
        planner.start(view.clone(), config, table);
        let (second, table, _) = planner.take().expect("started");
        (first, second, table.states())
    }

    #[test]
    fn the_thread_and_the_inline_planner_give_the_same_plans() {
        let view = a_view();
        let (thread_first, thread_second, thread_states) =
            plan_twice(&mut ThreadPlanner::default(), &view);
        let (inline_first, inline_second, inline_states) =
            plan_twice(&mut InlinePlanner::default(), &view);
        assert_eq!(thread_first.plan.digest, inline_first.plan.digest);
        assert_eq!(thread_second.plan.digest, inline_second.plan.digest);
        assert_eq!(thread_first, inline_first);
        assert_eq!(thread_second, inline_second);
        assert_eq!(thread_states, inline_states);
        assert!(
            !thread_first.plan.tasks.iter().all(Vec::is_empty),
            "a plan with tasks"
        );
    }

    #[test]
    fn the_kinds_build_their_planners() {
        let view = a_view();
        let mut digests = Vec::new();
        for kind in [PlannerKind::Thread, PlannerKind::Inline] {
            let mut planner = kind.build();
            planner.start(view.clone(), BrainConfig::default(), Table::default());
            digests.push(planner.take().expect("started").0.plan.digest);
        }
        assert_eq!(digests[0], digests[1]);
        assert_eq!(PlannerKind::default(), PlannerKind::Thread);
    }
}
