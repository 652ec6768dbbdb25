//! One arena as a deterministic tick function: commands in, sensation out.
//!
//! [`World::step`] applies every live robot's validated command under the [`rules`],
//! drives the [`physics`] one tick, and updates object and episode state. It reads no
//! clock and does no IO, so the same scenario, seed and commands give a bit-identical
//! episode, whether the commands came over iceoryx2 or from brains in the same process.
//!
//! The file is one job, the state of the field and its tick: the sensation and the summary
//! are read off that state here, and a quarter of the file is its tests.

use protocol::limits::{MAX_OBJECTS, MAX_ROBOTS};
use protocol::validate::{ValidAction, ValidCommand};
use protocol::{EpisodeStatus, ObjectState, ObjectView, RobotView, Sensation, Stamp, WorldInfo};

use crate::physics::{Drive, Physics};
use crate::rules::{self, DropOutcome, ObjectStatus, Refusal, RobotState};
use crate::scenario::Scenario;
use crate::summary::{DeathRecord, ObjectCensus, RejoinRecord, RobotSummary, Summary};

/// An action the rules refused, for logging.
#[derive(Debug, Clone, PartialEq)]
pub struct RefusedAction {
    pub robot: usize,
    pub refusal: Refusal,
}

#[derive(serde::Serialize, serde::Deserialize)]
pub struct World {
    scenario: Scenario,
    physics: Physics,
    robots: Vec<RobotState>,
    objects: Vec<ObjectStatus>,
    object_positions: Vec<[f32; 2]>,
    /// The drive each robot last asked for; held while no new command arrives.
    commanded: Vec<Drive>,
    pids: Vec<Option<u32>>,
    tick: u64,
    status: EpisodeStatus,
    deposited: usize,
    refused_actions: u64,
    deaths: Vec<DeathRecord>,
    rejoins: Vec<RejoinRecord>,
}

impl World {
    /// A world for a checked scenario (at most `MAX_ROBOTS` robots and `MAX_OBJECTS` objects).
    pub fn new(scenario: Scenario) -> Self {
        assert!(scenario.robots.len() <= MAX_ROBOTS && scenario.objects.len() <= MAX_OBJECTS);
        let physics = Physics::new(&scenario);
        let robots: Vec<RobotState> = scenario
            .robots
            .iter()
            .map(|r| RobotState::new(r.capability))
            .collect();
        let mut world = Self {
            physics,
            commanded: vec![Drive::STOP; robots.len()],
            pids: vec![None; robots.len()],
            objects: vec![ObjectStatus::Free; scenario.objects.len()],
            object_positions: scenario.objects.clone(),
            robots,
            tick: 0,
            status: EpisodeStatus::Running,
            deposited: 0,
            refused_actions: 0,
            deaths: Vec::new(),
            rejoins: Vec::new(),
            scenario,
        };
        world.sync_plows();
        world
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn status(&self) -> EpisodeStatus {
        self.status
    }

    /// Deposits so far.
    pub fn deposited(&self) -> usize {
        self.deposited
    }

    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    pub fn is_alive(&self, robot: usize) -> bool {
        self.robots[robot].alive
    }

    pub fn sim_time_s(&self) -> f64 {
        self.tick as f64 * self.scenario.physics.tick_s as f64
    }

    /// Records the process id a robot reported.
    pub fn record_pid(&mut self, robot: usize, pid: u32) {
        self.pids[robot].get_or_insert(pid);
    }

    /// Advances one tick. `commands[k]` is robot k's command for this tick, if any.
    pub fn step(&mut self, commands: &[Option<ValidCommand>]) -> Vec<RefusedAction> {
        if self.status.is_over() {
            return Vec::new();
        }
        let rules = telemetry::profile::span("rules");
        let mut refused = Vec::new();
        for (robot, command) in commands.iter().enumerate().take(self.robots.len()) {
            let Some(command) = command else { continue };
            if !self.robots[robot].alive {
                continue;
            }
            self.commanded[robot] = Drive {
                velocity: command.velocity,
                keep_heading: command.action == ValidAction::Back,
            };
            if let Err(refusal) = self.apply_action(robot, &command.action) {
                refused.push(RefusedAction { robot, refusal });
            }
        }
        self.refused_actions += refused.len() as u64;
        drop(rules);
        self.advance_physics();
        self.tick += 1;
        self.status = rules::episode_status(
            self.deposited,
            self.objects.len(),
            self.sim_time_s(),
            self.scenario.timing.time_limit_s,
            self.robots.iter().filter(|r| r.alive).count(),
        );
        refused
    }

    fn apply_action(&mut self, robot: usize, action: &ValidAction) -> Result<(), Refusal> {
        match action {
            ValidAction::Move | ValidAction::Back => Ok(()),
            ValidAction::Pick(wanted) => self.pick(robot, wanted),
            ValidAction::Drop => self.drop_carried(robot),
            ValidAction::SwitchRole(role) => {
                rules::check_switch(&self.robots[robot], *role)?;
                rules::start_switch(
                    &mut self.robots[robot],
                    *role,
                    self.scenario.timing.switch_time_s,
                );
                Ok(())
            }
        }
    }

    fn pick(&mut self, robot: usize, wanted: &[usize]) -> Result<(), Refusal> {
        let position = self.physics.robot_pose(robot).position;
        let picked = rules::check_pick(
            &self.robots[robot],
            position,
            wanted,
            &self.objects,
            &self.object_positions,
            self.scenario.physics.reach,
        )?;
        for &object in &picked {
            self.objects[object] = ObjectStatus::Carried(robot);
            self.physics.lift_object(object);
        }
        let state = &mut self.robots[robot];
        state.carrying = picked;
        state.busy_s = self.scenario.timing.pick_time_s;
        Ok(())
    }

    fn drop_carried(&mut self, robot: usize) -> Result<(), Refusal> {
        rules::check_drop(&self.robots[robot])?;
        let pose = self.physics.robot_pose(robot);
        let outcome = rules::drop_outcome(
            pose.position,
            self.scenario.deposit_center,
            self.scenario.deposit_radius,
        );
        let carried = std::mem::take(&mut self.robots[robot].carrying);
        match outcome {
            DropOutcome::Deposit => {
                for &object in &carried {
                    self.objects[object] = ObjectStatus::Deposited;
                }
                self.deposited += carried.len();
                self.robots[robot].objects_deposited += carried.len();
            }
            DropOutcome::Release => {
                // Behind the robot, clear of its hull, so the released objects do not
                // start inside it.
                let back = self.scenario.physics.robot_radius + self.scenario.object_radius * 2.0;
                let behind = [
                    pose.position[0] - back * pose.heading.cos(),
                    pose.position[1] - back * pose.heading.sin(),
                ];
                self.release(&carried, behind, pose.heading);
            }
        }
        self.robots[robot].busy_s = self.scenario.timing.drop_time_s;
        Ok(())
    }

    /// Puts objects back as free, side by side across `heading`, centred on `at`.
    fn release(&mut self, objects: &[usize], at: [f32; 2], heading: f32) {
        let gap = self.scenario.object_radius * 2.5;
        let count = objects.len() as f32;
        for (k, &object) in objects.iter().enumerate() {
            let offset = (k as f32 - (count - 1.0) / 2.0) * gap;
            let position = self.clamp_to_arena([
                at[0] - offset * heading.sin(),
                at[1] + offset * heading.cos(),
            ]);
            self.objects[object] = ObjectStatus::Free;
            self.object_positions[object] = position;
            self.physics.place_object(object, position);
        }
    }

    fn clamp_to_arena(&self, [x, y]: [f32; 2]) -> [f32; 2] {
        let margin = self.scenario.object_radius;
        let [w, h] = self.scenario.arena;
        [x.clamp(margin, w - margin), y.clamp(margin, h - margin)]
    }

    fn advance_physics(&mut self) {
        let drives: Vec<Drive> = self
            .robots
            .iter()
            .zip(&self.commanded)
            .map(|(r, &d)| {
                if r.alive && !r.is_busy() {
                    d
                } else {
                    Drive::STOP
                }
            })
            .collect();
        {
            let _span = telemetry::profile::span("physics");
            self.physics.step(&drives);
        }
        let dt = self.scenario.physics.tick_s;
        for robot in &mut self.robots {
            rules::advance_timers(robot, dt);
        }
        self.sync_plows();
        for object in 0..self.objects.len() {
            self.object_positions[object] = match self.objects[object] {
                ObjectStatus::Free => self.physics.object_position(object),
                ObjectStatus::Carried(robot) => self.physics.robot_pose(robot).position,
                ObjectStatus::Deposited => self.object_positions[object],
            };
        }
    }

    fn sync_plows(&mut self) {
        for (id, robot) in self.robots.iter().enumerate() {
            self.physics.set_plow(id, robot.plow_enabled());
        }
    }

    /// Declares a robot dead: it leaves the field, and what it carried falls where it was.
    /// Returns false if it was already dead.
    pub fn declare_dead(&mut self, robot: usize, reason: &str) -> bool {
        if !self.robots[robot].alive {
            return false;
        }
        let pose = self.physics.robot_pose(robot);
        let state = &mut self.robots[robot];
        state.alive = false;
        state.busy_s = 0.0;
        state.switching_to = None;
        let carried = std::mem::take(&mut state.carrying);
        self.physics.remove_robot(robot);
        self.sync_plows();
        self.release(&carried, pose.position, pose.heading);
        self.deaths.push(DeathRecord {
            robot,
            tick: self.tick,
            reason: reason.to_owned(),
        });
        if self.robots.iter().all(|r| !r.alive) && !self.status.is_over() {
            self.status = EpisodeStatus::TeamLost;
        }
        true
    }

    /// Brings a robot declared dead back at its start: alive, carrying nothing (what it
    /// carried fell where it died and is free), in its initial role, one incarnation on.
    /// Returns false if it is alive, or the episode is over.
    pub fn rejoin(&mut self, robot: usize) -> bool {
        if self.robots[robot].alive || self.status.is_over() {
            return false;
        }
        self.robots[robot] = self.robots[robot].rejoined();
        self.commanded[robot] = Drive::STOP;
        self.physics
            .restore_robot(robot, self.scenario.robots[robot].start);
        self.sync_plows();
        self.rejoins.push(RejoinRecord {
            robot,
            tick: self.tick,
        });
        true
    }

    /// Ends the episode as timed out (a wall-clock safety net of the shells).
    pub fn time_out(&mut self) {
        if !self.status.is_over() {
            self.status = EpisodeStatus::TimedOut;
        }
    }

    /// What every robot senses now. The shell fills in `stamp.monotonic_ns`.
    pub fn sensation(&self) -> Sensation {
        let mut sensation = Sensation {
            stamp: Stamp {
                tick: self.tick,
                monotonic_ns: 0,
            },
            sim_time_s: self.sim_time_s(),
            info: self.info(),
            episode: self.status as u8,
            robot_count: self.robots.len() as u8,
            object_count: self.objects.len() as u16,
            objects_deposited: self.deposited as u16,
            ..Sensation::default()
        };
        for (id, robot) in self.robots.iter().enumerate() {
            sensation.robots[id] = self.robot_view(id, robot);
        }
        for (id, status) in self.objects.iter().enumerate() {
            sensation.objects[id] = self.object_view(id, *status);
        }
        sensation
    }

    fn robot_view(&self, id: usize, robot: &RobotState) -> RobotView {
        let pose = self.physics.robot_pose(id);
        RobotView {
            position: pose.position,
            velocity: if robot.alive { pose.velocity } else { [0.0; 2] },
            heading: pose.heading,
            busy_s: robot.busy_s,
            capability: robot.capability as u8,
            role: robot.role as u8,
            alive: robot.alive as u8,
            carrying: robot.carrying.len() as u8,
            target_role: robot.switching_to.unwrap_or(robot.role) as u8,
            incarnation: robot.incarnation,
            _reserved: [0; 2],
        }
    }

    fn object_view(&self, id: usize, status: ObjectStatus) -> ObjectView {
        let (state, carrier) = match status {
            ObjectStatus::Free => (ObjectState::Free, 0),
            ObjectStatus::Carried(robot) => (ObjectState::Carried, robot as u8),
            ObjectStatus::Deposited => (ObjectState::Deposited, 0),
        };
        ObjectView {
            position: self.object_positions[id],
            state: state as u8,
            carrier,
            _reserved: [0; 2],
        }
    }

    fn info(&self) -> WorldInfo {
        let s = &self.scenario;
        WorldInfo {
            arena: s.arena,
            deposit_center: s.deposit_center,
            deposit_radius: s.deposit_radius,
            robot_radius: s.physics.robot_radius,
            object_radius: s.object_radius,
            reach: s.physics.reach,
            max_speed: s.physics.max_speed,
            max_accel: s.physics.max_accel,
            tick_s: s.physics.tick_s,
            pick_time_s: s.timing.pick_time_s,
            drop_time_s: s.timing.drop_time_s,
            switch_time_s: s.timing.switch_time_s,
            time_limit_s: s.timing.time_limit_s,
        }
    }

    /// Objects accounted for: free, carried and deposited always add up to the total.
    pub fn object_census(&self) -> (usize, usize, usize) {
        let count =
            |wanted: fn(&ObjectStatus) -> bool| self.objects.iter().filter(|o| wanted(o)).count();
        (
            count(|o| matches!(o, ObjectStatus::Free)),
            count(|o| matches!(o, ObjectStatus::Carried(_))),
            count(|o| matches!(o, ObjectStatus::Deposited)),
        )
    }

    /// The episode's report. `wall_time_s`, `clock` and `policy` come from the shell.
    pub fn summary(
        &self,
        wall_time_s: f64,
        clock: &str,
        policy: &str,
        invalid_messages: u64,
    ) -> Summary {
        let robots = self
            .robots
            .iter()
            .enumerate()
            .map(|(id, robot)| RobotSummary {
                id,
                pid: self.pids[id],
                capability: robot.capability.label().to_owned(),
                roles_taken: robot
                    .roles_taken
                    .iter()
                    .map(|r| r.label().to_owned())
                    .collect(),
                objects_deposited: robot.objects_deposited,
                deposits_since_rejoin: robot
                    .deposited_before_rejoin
                    .map(|before| robot.objects_deposited - before),
                alive: robot.alive,
                final_position: self.physics.robot_pose(id).position,
            })
            .collect();
        Summary {
            scenario: self.scenario.name.clone(),
            completed: self.status == EpisodeStatus::Completed,
            status: self.status.label().to_owned(),
            objects_total: self.objects.len(),
            objects_deposited: self.deposited,
            object_census: {
                let (free, carried, deposited) = self.object_census();
                ObjectCensus {
                    free,
                    carried,
                    deposited,
                }
            },
            sim_time_s: self.sim_time_s(),
            ticks: self.tick,
            wall_time_s,
            ticks_per_s: None,
            world_restarts: 0,
            seed: self.scenario.seed,
            clock: clock.to_owned(),
            policy: policy.to_owned(),
            robots,
            deaths: self.deaths.clone(),
            rejoins: self.rejoins.clone(),
            link_faults: None,
            refused_actions: self.refused_actions,
            invalid_messages,
            // The referee fills in what it counted of the messages.
            rejected_commands: Default::default(),
            rejected_team_messages: Default::default(),
            team_messages_lost: 0,
            goal_switches: Vec::new(),
            state_digest: format!("{:016x}", self.state_digest()),
            plans: Vec::new(),
            team_bytes: Vec::new(),
        }
    }

    /// FNV-1a over the bits of every robot and object position and every object state.
    pub fn state_digest(&self) -> u64 {
        let mut hash = protocol::digest::Fnv1a::default();
        for id in 0..self.robots.len() {
            let pose = self.physics.robot_pose(id);
            pose.position.iter().for_each(|v| hash.u32(v.to_bits()));
            hash.u32(pose.heading.to_bits());
        }
        for (position, status) in self.object_positions.iter().zip(&self.objects) {
            position.iter().for_each(|v| hash.u32(v.to_bits()));
            hash.u32(match status {
                ObjectStatus::Free => 0,
                ObjectStatus::Carried(r) => 1 + *r as u32,
                ObjectStatus::Deposited => u32::MAX,
            });
        }
        hash.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioSpec;
    use protocol::{Command, Role};

    fn world(objects: &str, robots: &str) -> World {
        let text = format!(
            "[arena]\nwidth = 6.0\nheight = 6.0\n[deposit]\ncenter = [1.0, 1.0]\nradius = 0.6\n\
             [objects]\npositions = {objects}\n{robots}\n[timing]\npick_time_s = 0.1\n\
             drop_time_s = 0.1\nswitch_time_s = 0.5\ntime_limit_s = 30.0\n"
        );
        World::new(ScenarioSpec::from_toml(&text).unwrap().build(1))
    }

    fn valid(command: Command, objects: usize) -> Option<ValidCommand> {
        let robot = command.robot_id as usize;
        Some(protocol::validate::validate_command(&command, robot, objects).unwrap())
    }

    fn idle(world: &mut World, ticks: usize) {
        for _ in 0..ticks {
            world.step(&[]);
        }
    }

    #[test]
    fn pick_carry_and_deposit_counts_each_object_once() {
        let mut w = world(
            "[[1.2, 1.0], [1.25, 1.1], [4.0, 4.0]]",
            "[[robots]]\ncapability = \"P2\"\nstart = [1.0, 1.0]",
        );
        let refused = w.step(&[valid(Command::pick(0, &[0, 1]), 3)]);
        assert!(refused.is_empty(), "{refused:?}");
        assert_eq!(w.object_census(), (1, 2, 0));
        idle(&mut w, 3);
        assert!(w.step(&[valid(Command::drop_all(0), 3)]).is_empty());
        assert_eq!(w.object_census(), (1, 0, 2));
        let summary = w.summary(0.0, "in-process", "test", 0);
        assert_eq!(summary.objects_deposited, 2);
        assert_eq!(summary.robots[0].objects_deposited, 2);
    }

    #[test]
    fn dropping_outside_the_deposit_releases_the_objects() {
        let mut w = world(
            "[[4.2, 4.0], [1.0, 5.0]]",
            "[[robots]]\ncapability = \"P1\"\nstart = [4.0, 4.0]",
        );
        assert!(w.step(&[valid(Command::pick(0, &[0]), 2)]).is_empty());
        idle(&mut w, 3);
        assert!(w.step(&[valid(Command::drop_all(0), 2)]).is_empty());
        assert_eq!(w.object_census(), (2, 0, 0));
        let object = w.sensation().objects[0];
        assert_eq!(object.state, ObjectState::Free as u8);
    }

    #[test]
    fn the_same_object_goes_to_the_lower_id_when_two_pick_at_once() {
        let mut w = world(
            "[[3.0, 3.0]]",
            "[[robots]]\ncapability = \"P1\"\nstart = [2.75, 3.0]\n\
             [[robots]]\ncapability = \"P1\"\nstart = [3.25, 3.0]",
        );
        let refused = w.step(&[
            valid(Command::pick(0, &[0]), 1),
            valid(Command::pick(1, &[0]), 1),
        ]);
        assert_eq!(refused.len(), 1);
        assert_eq!(refused[0].robot, 1);
        assert_eq!(w.sensation().objects[0].carrier, 0);
    }

    #[test]
    fn a_dead_robots_objects_fall_where_it_was_and_nothing_is_lost() {
        let mut w = world(
            "[[3.2, 3.0], [3.25, 3.1], [5.0, 5.0]]",
            "[[robots]]\ncapability = \"P2\"\nstart = [3.0, 3.0]\n\
             [[robots]]\ncapability = \"P2\"",
        );
        assert!(w.step(&[valid(Command::pick(0, &[0, 1]), 3)]).is_empty());
        assert!(w.declare_dead(0, "test"));
        assert!(!w.declare_dead(0, "twice"));
        assert_eq!(w.object_census(), (3, 0, 0));
        let s = w.sensation();
        for object in &s.objects[..2] {
            let d = geometry::distance(object.position, [3.0, 3.0]);
            assert!(d < 0.2, "fell {d} m from the robot");
        }
        assert_eq!(s.robots[0].alive, 0);
        assert_eq!(w.status(), EpisodeStatus::Running);
        w.declare_dead(1, "test");
        assert_eq!(w.status(), EpisodeStatus::TeamLost);
    }

    #[test]
    fn role_switches_show_in_the_sensation_after_the_switch_time() {
        let mut w = world(
            "[[4.0, 4.0]]",
            "[[robots]]\ncapability = \"S/P1\"\nstart = [3.0, 3.0]",
        );
        assert_eq!(w.sensation().robots[0].role, Role::S as u8);
        assert!(w
            .step(&[valid(Command::switch_role(0, Role::P1), 1)])
            .is_empty());
        let during = w.sensation().robots[0];
        assert_eq!(during.role, Role::S as u8);
        assert_eq!(during.target_role, Role::P1 as u8);
        idle(&mut w, 10);
        assert_eq!(w.sensation().robots[0].role, Role::P1 as u8);
        assert_eq!(w.summary(0.0, "", "", 0).robots[0].roles_taken, ["S", "P1"]);
    }

    #[test]
    fn completion_and_time_limit_end_the_episode() {
        let mut w = world(
            "[[1.2, 1.0]]",
            "[[robots]]\ncapability = \"P1\"\nstart = [1.0, 1.0]",
        );
        w.step(&[valid(Command::pick(0, &[0]), 1)]);
        idle(&mut w, 3);
        w.step(&[valid(Command::drop_all(0), 1)]);
        assert_eq!(w.status(), EpisodeStatus::Completed);

        let mut slow = world(
            "[[4.0, 4.0]]",
            "[[robots]]\ncapability = \"P1\"\nstart = [1.0, 1.0]",
        );
        idle(&mut slow, 601);
        assert_eq!(slow.status(), EpisodeStatus::TimedOut);
        assert_eq!(slow.tick(), 600, "no tick after the episode ended");
    }

    #[test]
    fn identical_commands_give_bit_identical_worlds() {
        let run = || {
            let mut w = world(
                "[[3.0, 3.0], [3.1, 3.05], [2.0, 4.0]]",
                "[[robots]]\ncapability = \"S\"\nstart = [1.5, 3.0]\n\
                 [[robots]]\ncapability = \"P2\"\nstart = [1.0, 1.0]",
            );
            for t in 0..200 {
                let angle = t as f32 * 0.05;
                w.step(&[
                    valid(Command::drive(0, [0.4 * angle.cos(), 0.1]), 3),
                    valid(Command::drive(1, [0.3, 0.3 * angle.sin()]), 3),
                ]);
            }
            w.state_digest()
        };
        assert_eq!(run(), run());
    }
}
