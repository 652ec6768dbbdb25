//! `forage-lab cluster`: the competitive-learning entities of a point set.

use std::path::Path;

use brain::perception::{competitive_entities, PerceptionConfig};
use serde::{Deserialize, Serialize};

/// Other fields are ignored, so a scenario-like document can be passed as it is.
#[derive(Debug, Deserialize)]
struct Input {
    pick_radius: f64,
    arena: [f64; 2],
    points: Vec<[f64; 2]>,
}

#[derive(Debug, Serialize)]
struct EntityOut {
    members: Vec<usize>,
    center: [f64; 2],
}

#[derive(Debug, Serialize)]
struct Output {
    entities: Vec<EntityOut>,
}

fn check(input: &Input) -> Result<(), String> {
    if !(input.pick_radius.is_finite() && input.pick_radius > 0.0) {
        return Err(format!(
            "pick_radius: must be a positive number (got {})",
            input.pick_radius
        ));
    }
    if !input.arena.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(format!(
            "arena: width and height must be positive (got {:?})",
            input.arena
        ));
    }
    if let Some(i) = input
        .points
        .iter()
        .position(|p| !p.iter().all(|v| v.is_finite()))
    {
        return Err(format!("points[{i}]: coordinates must be finite numbers"));
    }
    Ok(())
}

pub fn run(path: &Path, seed: u64) -> Result<(), String> {
    let text = crate::read_input(path)?;
    let input: Input =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    check(&input).map_err(|e| format!("{}: {e}", path.display()))?;
    let config = PerceptionConfig::new(input.pick_radius, input.arena, seed);
    let entities = competitive_entities(&input.points, &config)
        .into_iter()
        .map(|e| EntityOut {
            members: e.members,
            center: e.center,
        })
        .collect();
    let json = serde_json::to_string(&Output { entities }).expect("entities always serialize");
    println!("{json}");
    Ok(())
}
