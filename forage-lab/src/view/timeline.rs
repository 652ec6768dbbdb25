//! What `forage-lab view` shows of a recording, tick by tick, as the page's data: the
//! field from the recorded sensations (robots every frame, objects only where they
//! changed), deaths, rejoins and new plans from the recorded frames, and what each
//! robot was doing and the plan's entities from a replay of its brain (the recording
//! holds what crossed the processes, not what a brain thought: the replay recomputes it,
//! and checks itself as it goes).

use std::collections::HashMap;
use std::path::Path;

use protocol::recording::{self, Frame, SensationRecord};
use protocol::team::{TeamBody, WORLD_SENDER};
use protocol::{Capability, ObjectView};
use robot_agent::policy::{Intent, Policy};
use serde::Serialize;

use crate::replay::{brains, Checked};

/// Coordinates are kept to the millimetre: the page's data stays small.
fn mm(value: f32) -> f64 {
    (f64::from(value) * 1000.0).round() / 1000.0
}

/// One mark on the timeline.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Event {
    pub frame: usize,
    pub tick: u64,
    /// `death`, `rejoin` or `plan` (a robot announced a new plan digest: a relearning,
    /// or beyond the paper's sizes a collect handed over, `robot_agent::hybrid_q::hand_over`).
    pub kind: &'static str,
    pub robot: usize,
    pub detail: String,
}

/// The page's data.
#[derive(Debug, Default, Serialize)]
pub struct Timeline {
    pub scenario: String,
    pub seed: u64,
    pub clock: String,
    pub recorded_by: String,
    pub arena: [f64; 2],
    pub deposit: [f64; 2],
    pub deposit_radius: f64,
    pub robot_radius: f64,
    pub object_radius: f64,
    pub capabilities: Vec<String>,
    /// Per frame: its tick and simulated time.
    pub ticks: Vec<u64>,
    pub times: Vec<f64>,
    /// Per frame, per robot: `[x, y, heading, role, alive, carrying, target_role]` (the
    /// plow is down while alive in role S and not switching: target role = role).
    pub robots: Vec<Vec<[f64; 7]>>,
    /// Every object at the first frame: `[x, y, state, carrier]`.
    pub objects: Vec<[f64; 4]>,
    /// Per frame: the objects that changed since the frame before, `[id, x, y, state,
    /// carrier]`.
    pub object_changes: Vec<Vec<[f64; 5]>>,
    /// Per frame: the robots whose task changed, `[robot, activity, heading_for…]`
    /// (activity by index into `activities`).
    pub task_changes: Vec<Vec<Vec<usize>>>,
    pub activities: Vec<&'static str>,
    /// `(frame, entities)` whenever robot 0's (or the first live robot's) plan's
    /// entities changed: each entity's object ids.
    pub entity_changes: Vec<(usize, Vec<Vec<usize>>)>,
    pub events: Vec<Event>,
    /// The episode's end as the summary says (`completed`, …), if it was recorded.
    pub status: Option<String>,
    /// What the page warns about: the brains' replay diverged (tasks are shown up to
    /// there), or a live view shows no tasks.
    pub notice: Option<String>,
    /// Served live (`viewer`): the page asks for new frames.
    pub live: bool,
    pub checked: Checked,
    /// Each robot's last plan digest: a new one is a new plan.
    #[serde(skip)]
    digests: HashMap<usize, u64>,
    /// The objects of the newest frame, which the next frame's changes are against.
    #[serde(skip)]
    last_objects: Vec<ObjectView>,
}

/// Builds the timeline of the recording at `path`.
pub fn collect(path: &Path) -> Result<Timeline, String> {
    let shown = path.display().to_string();
    let (mut reader, header) = recording::open_file(path).map_err(|e| format!("{shown}: {e}"))?;
    let mut timeline = Timeline {
        scenario: header.scenario_name.clone(),
        seed: header.seed,
        clock: header.clock.clone(),
        recorded_by: header.recorded_by.clone(),
        activities: robot_agent::policy::Activity::ALL
            .iter()
            .map(|a| a.label())
            .collect(),
        ..Timeline::default()
    };
    let mut frame_of = HashMap::new();
    while let Some(frame) = reader.next_frame().map_err(|e| format!("{shown}: {e}"))? {
        match &frame {
            Frame::Sensation(record) => {
                frame_of.insert(record.stamp.tick, timeline.ticks.len());
                timeline.push_sensation(record);
            }
            Frame::Died {
                tick,
                robot,
                reason,
            } => {
                timeline.mark(*tick, "death", *robot as usize, reason.clone());
            }
            Frame::Rejoined { tick, robot } => {
                timeline.mark(*tick, "rejoin", *robot as usize, String::new());
            }
            Frame::Team {
                message: Ok(message),
                ..
            } if message.sender != WORLD_SENDER => {
                if let TeamBody::PlanDigest { digest } = message.body {
                    timeline.hear_digest(message.sender as usize, message.stamp.tick, digest);
                }
            }
            Frame::Ended { summary_json } => {
                let summary: serde_json::Value =
                    serde_json::from_str(summary_json).unwrap_or_default();
                timeline.status = summary["status"].as_str().map(String::from);
            }
            _ => {}
        }
    }
    timeline.observe_brains(path, &header, &frame_of)?;
    Ok(timeline)
}

impl Timeline {
    /// Adds a frame: the field as `record` shows it.
    pub fn push_sensation(&mut self, record: &SensationRecord) {
        if self.ticks.is_empty() {
            let info = &record.info;
            self.arena = info.arena.map(mm);
            self.deposit = info.deposit_center.map(mm);
            self.deposit_radius = mm(info.deposit_radius);
            self.robot_radius = mm(info.robot_radius);
            self.object_radius = mm(info.object_radius);
            self.capabilities = record
                .robots
                .iter()
                .map(|r| {
                    Capability::from_code(r.capability)
                        .map_or("?", |c| c.label())
                        .to_owned()
                })
                .collect();
            self.objects = record
                .objects
                .iter()
                .map(|o| {
                    [
                        mm(o.position[0]),
                        mm(o.position[1]),
                        o.state.into(),
                        o.carrier.into(),
                    ]
                })
                .collect();
        }
        self.ticks.push(record.stamp.tick);
        self.times
            .push((record.sim_time_s * 1000.0).round() / 1000.0);
        self.robots.push(
            record
                .robots
                .iter()
                .map(|r| {
                    let [x, y] = r.position.map(mm);
                    [
                        x,
                        y,
                        mm(r.heading),
                        r.role.into(),
                        r.alive.into(),
                        r.carrying.into(),
                        r.target_role.into(),
                    ]
                })
                .collect(),
        );
        let first = self.object_changes.is_empty();
        let changed = record
            .objects
            .iter()
            .enumerate()
            .filter(|(i, o)| !first && self.last_objects.get(*i) != Some(o))
            .map(|(i, o)| {
                let [x, y] = o.position.map(mm);
                [i as f64, x, y, o.state.into(), o.carrier.into()]
            })
            .collect();
        self.object_changes.push(changed);
        self.last_objects.clone_from(&record.objects);
        self.task_changes.push(Vec::new());
    }

    /// A plan digest robot `robot` announced at `tick`: a new one after its first marks
    /// a new plan (a relearning, or a collect handed over).
    pub fn hear_digest(&mut self, robot: usize, tick: u64, digest: u64) {
        if self
            .digests
            .insert(robot, digest)
            .is_some_and(|d| d != digest)
        {
            self.mark(tick, "plan", robot, format!("{digest:016x}"));
        }
    }

    /// Marks an event at the newest frame.
    pub fn mark(&mut self, tick: u64, kind: &'static str, robot: usize, detail: String) {
        let frame = self.ticks.len().saturating_sub(1);
        self.events.push(Event {
            frame,
            tick,
            kind,
            robot,
            detail,
        });
    }

    /// Replays the brains to learn each robot's task and the plan's entities, frame by
    /// frame, until the replay diverges (if it does).
    fn observe_brains(
        &mut self,
        path: &Path,
        header: &recording::Header,
        frame_of: &HashMap<u64, usize>,
    ) -> Result<(), String> {
        let Some(args) = header.robot_args.clone() else {
            self.notice = Some("the recording names no robot flags: no brains to replay".into());
            return Ok(());
        };
        let mut tasks: HashMap<usize, Vec<usize>> = HashMap::new();
        let mut entities: Option<Vec<Vec<usize>>> = None;
        let mut changes: Vec<(usize, usize, Vec<usize>)> = Vec::new();
        let mut entity_changes = Vec::new();
        let mut observe = |tick: u64, robot: usize, policy: &dyn Policy| {
            let Some(&frame) = frame_of.get(&tick) else {
                return;
            };
            let task = task_of(&policy.intent());
            if tasks.get(&robot) != Some(&task) {
                tasks.insert(robot, task.clone());
                changes.push((frame, robot, task));
            }
            let planned = policy.plan_entities();
            if !planned.is_empty() && entities.as_ref() != Some(&planned) {
                entities = Some(planned.clone());
                entity_changes.push((frame, planned));
            }
        };
        let mut checked = Checked::default();
        let replayed = crate::replay::frames_of(path).and_then(|frames| {
            brains::replay_observed(header, &args, frames, &mut checked, Some(&mut observe))
        });
        let divergence = match replayed {
            Ok(divergence) => divergence,
            Err(e) => {
                // The field is still worth seeing: only the brains' side is missing.
                self.notice = Some(format!(
                    "no robot tasks: the brains could not be replayed ({e})"
                ));
                return Ok(());
            }
        };
        for (frame, robot, task) in changes {
            let mut change = vec![robot];
            change.extend(task);
            self.task_changes[frame].push(change);
        }
        self.entity_changes = entity_changes;
        self.checked = checked;
        self.notice = divergence
            .map(|d| format!("the brains' replay diverged ({d}): tasks are shown up to there"));
        Ok(())
    }
}

/// `[activity index, objects headed for…]`.
fn task_of(intent: &Intent) -> Vec<usize> {
    std::iter::once(intent.activity.index())
        .chain(intent.heading_for.iter().copied())
        .collect()
}

/// The frames of a timeline from `from` on, with its events since and its status: what
/// a live page asks for (`viewer`'s `/frames?from=N`).
#[derive(Debug, Serialize)]
pub struct FramesSince<'a> {
    pub from: usize,
    pub ticks: &'a [u64],
    pub times: &'a [f64],
    pub robots: &'a [Vec<[f64; 7]>],
    pub object_changes: &'a [Vec<[f64; 5]>],
    /// The events from index `events_from` on (an event may mark a frame the page has).
    pub events: &'a [Event],
    pub status: Option<&'a str>,
}

impl Timeline {
    pub fn frames_since(&self, from: usize, events_from: usize) -> FramesSince<'_> {
        let from = from.min(self.ticks.len());
        FramesSince {
            from,
            ticks: &self.ticks[from..],
            times: &self.times[from..],
            robots: &self.robots[from..],
            object_changes: &self.object_changes[from..],
            events: &self.events[events_from.min(self.events.len())..],
            status: self.status.as_deref(),
        }
    }
}
