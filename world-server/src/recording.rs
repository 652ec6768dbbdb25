//! A recording's world half (`protocol::recording`): the world's setup in the header,
//! and the one way to build the referee it describes, for the world-server, the
//! in-process episodes and a replay that re-simulates the world.

use protocol::codec::{self, CodecError};
use protocol::faults::LinkFaults;
use protocol::limits::{MAX_OBJECTS, MAX_ROBOTS};
use protocol::recording::Header;
use protocol::team::TeamGoal;
use serde::{Deserialize, Serialize};

use crate::referee::{Pace, Referee};
use crate::scenario::Scenario;

/// A scenario of the largest arena encodes well within this.
const MAX_SETUP_BYTES: usize = 16 << 20;

/// What a world needs to run an episode again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldSetup {
    /// The resolved scenario, seed applied.
    pub scenario: Scenario,
    pub pace: Pace,
    /// `--link-faults`; the default is none.
    pub link_faults: LinkFaults,
    /// `--switch-goal`: the goal and its `from_tick`.
    pub switch_goal: Option<(TeamGoal, u64)>,
}

impl WorldSetup {
    /// The referee of a fresh episode of this setup, recording if asked to.
    pub fn referee(&self, record: bool) -> Referee {
        let mut referee = Referee::new(self.scenario.clone(), self.pace)
            .with_link_faults(self.link_faults.clone());
        if let Some((goal, from_tick)) = self.switch_goal {
            referee.switch_goal(goal, from_tick);
        }
        if record {
            referee.start_recording();
        }
        referee
    }

    /// The clock as the summary names it.
    pub fn clock_label(&self) -> String {
        match self.pace {
            Pace::Lockstep => "lockstep".into(),
            Pace::Realtime { speedup } => format!("realtime x{speedup}"),
        }
    }

    /// The recording's header for this setup.
    pub fn header(
        &self,
        recorded_by: &str,
        world_args: Vec<String>,
        robot_args: Option<Vec<String>>,
    ) -> Result<Header, CodecError> {
        Ok(Header {
            thinkalike: env!("CARGO_PKG_VERSION").into(),
            recorded_by: recorded_by.into(),
            scenario_name: self.scenario.name.clone(),
            seed: self.scenario.seed,
            robots: self.scenario.robots.len() as u32,
            objects: self.scenario.objects.len() as u32,
            clock: self.clock_label(),
            world_args,
            robot_args,
            world: codec::encode::<_, MAX_SETUP_BYTES>(self)?,
        })
    }

    /// The setup a header carries, checked against the protocol's limits and the
    /// header's own counts (a recording is input like any other).
    pub fn from_header(header: &Header) -> Result<Self, String> {
        let setup: Self = codec::decode::<_, MAX_SETUP_BYTES>(&header.world)
            .map_err(|e| format!("the header's world: {e}"))?;
        let (robots, objects) = (setup.scenario.robots.len(), setup.scenario.objects.len());
        if !(1..=MAX_ROBOTS).contains(&robots) || objects > MAX_OBJECTS {
            return Err(format!(
                "the header's scenario has {robots} robots and {objects} objects (allowed: \
                 [1, {MAX_ROBOTS}] robots, at most {MAX_OBJECTS} objects)"
            ));
        }
        if (robots, objects) != (header.robots as usize, header.objects as usize) {
            return Err(format!(
                "the header says {} robots and {} objects, its scenario {robots} and {objects}",
                header.robots, header.objects
            ));
        }
        Ok(setup)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioSpec;

    #[test]
    fn the_header_carries_the_setup_whole() {
        let spec = ScenarioSpec::from_toml(include_str!("../../scenarios/default.toml")).unwrap();
        let setup = WorldSetup {
            scenario: spec.build(4),
            pace: Pace::Realtime { speedup: 2.5 },
            link_faults: LinkFaults::parse("drop=0.1,seed=3").unwrap(),
            switch_goal: Some((TeamGoal::Energy, 40)),
        };
        let header = setup
            .header("test", vec!["--seed".into(), "4".into()], None)
            .unwrap();
        assert_eq!(header.seed, 4);
        assert_eq!(header.clock, "realtime x2.5");
        assert_eq!(WorldSetup::from_header(&header).unwrap(), setup);
        // Recording changes nothing the world does.
        let stepped = |mut referee: Referee| {
            for _ in 0..50 {
                referee.step();
            }
            (
                referee.world().state_digest(),
                referee.take_recorded().count(),
            )
        };
        let (recorded, frames) = stepped(setup.referee(true));
        let (plain, none) = stepped(setup.referee(false));
        assert_eq!(recorded, plain);
        assert_eq!(
            (frames, none),
            (50, 0),
            "a Stepped frame a tick, only when recording"
        );
        let mut too_many = header.clone();
        too_many.robots += 1;
        let error = WorldSetup::from_header(&too_many).unwrap_err();
        assert!(error.contains("robots"), "{error}");
    }
}
