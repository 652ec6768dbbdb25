//! What one pick takes: the objects a collect chooses where they lie, within NP's pick
//! radius of their centroid (where the pick stops), so that a pair NP saw as one entity is
//! one trip, as the model assumes.

use brain::pipeline::BrainConfig;
use geometry::distance;
use protocol::Sensation;

use crate::task::is_free;

/// NP's pick radius in a world of this `reach`: what one pick takes, m.
pub(super) fn pick_radius(config: &BrainConfig, reach: f32) -> f32 {
    reach * config.pick_radius_factor as f32
}

/// Whether objects lying at `p` can go in picks of two (the largest capacity) as the
/// plan counts on: ⌈n / 2⌉ picks, each [`one_pick`]. Checked for up to four objects;
/// more are let be.
pub(super) fn in_full_picks(p: &[[f32; 2]], radius: f32) -> bool {
    let fits = |points: &[[f32; 2]]| one_pick(points, radius);
    match p.len() {
        0 | 1 => true,
        2 => fits(p),
        3 => (0..3).any(|i| fits(&[p[(i + 1) % 3], p[(i + 2) % 3]])),
        4 => [(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2)]
            .iter()
            .any(|&(a, b, c, d)| fits(&[p[a], p[b]]) && fits(&[p[c], p[d]])),
        _ => true,
    }
}

/// The free members nearest the robot that one pick can take together, up to
/// `capacity`: starting from the nearest, each next-nearest joins if every chosen object
/// still lies within NP's pick radius of their centroid, where the pick
/// stops; so a pair NP saw as one entity is one trip, as the plan assumed.
pub(super) fn choose(
    members: &[usize],
    capacity: usize,
    pick_radius: f32,
    sensation: &Sensation,
    me: usize,
) -> Vec<usize> {
    let here = sensation.robots[me].position;
    let mut free: Vec<(f32, usize)> = members
        .iter()
        .filter(|&&o| is_free(sensation, o))
        .map(|&o| (distance(here, sensation.objects[o].position), o))
        .collect();
    free.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let position = |o: usize| sensation.objects[o].position;
    let mut chosen: Vec<usize> = Vec::new();
    for (_, o) in free {
        if chosen.len() >= capacity.max(1) {
            break;
        }
        let mut trial = chosen.clone();
        trial.push(o);
        let points: Vec<[f32; 2]> = trial.iter().map(|&t| position(t)).collect();
        if one_pick(&points, pick_radius) {
            chosen = trial;
        }
    }
    chosen
}

/// Whether one pick takes every point: all lie within NP's pick radius of their
/// centroid, where the pick stops.
fn one_pick(points: &[[f32; 2]], pick_radius: f32) -> bool {
    let centre = geometry::centroid(points.iter().copied());
    points.iter().all(|&p| distance(p, centre) <= pick_radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_picks_pair_the_objects_within_the_pick_radius() {
        assert!(in_full_picks(&[[0.0, 0.0], [0.5, 0.0]], 0.28));
        assert!(!in_full_picks(&[[0.0, 0.0], [0.6, 0.0]], 0.28));
        assert!(in_full_picks(&[[0.0, 0.0], [5.0, 0.0], [0.5, 0.0]], 0.28));
        let two_strays = [[0.0, 0.0], [5.0, 0.0], [0.5, 0.0], [9.0, 0.0]];
        assert!(!in_full_picks(&two_strays, 0.28));
        let two_pairs = [[0.0, 0.0], [5.0, 0.0], [5.5, 0.0], [0.5, 0.0]];
        assert!(in_full_picks(&two_pairs, 0.28));
    }
}
