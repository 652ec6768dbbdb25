// Temporary diagnostic: print one robot's position, velocity and activity every N ticks.
use forage_lab::teams::Team;
use protocol::transport::{memory, WorldLink};
use protocol::validate::validate_command;
use robot_agent::agent::Agent;
use robot_agent::policy::{self, PolicyOptions};
use world_server::scenario::ScenarioSpec;
use world_server::world::World;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let spec = ScenarioSpec::from_file(std::path::Path::new(&args[1])).unwrap();
    let seed: u64 = args[2].parse().unwrap();
    let team = Team::parse(&args[3]).unwrap();
    let who: usize = args[4].parse().unwrap();
    let from: u64 = args[5].parse().unwrap();
    let to: u64 = args[6].parse().unwrap();
    let spec = team.apply(&spec);
    let mut world = World::new(spec.build(seed));
    let n = spec.robots.len();
    let (mut wl, mut links) = memory::bus(n);
    let cfg = forage_lab::episode::RobotConfig { brain_seed: seed, ..Default::default() };
    let mut agents: Vec<Agent> = (0..n).map(|id| Agent::new(id, policy::by_name("hybrid-q", &cfg.options(id)).unwrap())).collect();
    let _ = PolicyOptions::clone;
    while !world.status().is_over() {
        let s = world.sensation();
        wl.publish_sensation(&s).unwrap();
        for (a, l) in agents.iter_mut().zip(links.iter_mut()) { a.turn(l).unwrap(); }
        let _ = wl.team_messages();
        let tick = world.tick();
        let mut pending = vec![None; n];
        for (r, c) in wl.receive_commands().unwrap() {
            if let Ok(v) = validate_command(&c, r, s.object_count as usize) { if v.stamp.tick == tick { pending[r] = Some(v); } }
        }
        if tick >= from && tick <= to && tick % 10 == 0 {
            let r = &s.robots[who];
            let i = agents[who].policy().intent();
            println!("t{} pos [{:.2},{:.2}] vel [{:.2},{:.2}] cmd {:?} {:?}", tick, r.position[0], r.position[1], r.velocity[0], r.velocity[1], pending[who].as_ref().map(|v| v.velocity), i.activity);
        }
        world.step(&pending);
    }
}
