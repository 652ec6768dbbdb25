//! Tests of loading, checking and laying out scenarios.

use super::*;
use geometry::distance;

const MINIMAL: &str = r#"
    [arena]
    width = 10.0
    height = 10.0
    [deposit]
    center = [5.0, 5.0]
    radius = 1.0
    [objects]
    count = 18
    [[robots]]
    capability = "P2"
    [[robots]]
    capability = "S/P1"
    start = [1.0, 1.0]
"#;

#[test]
fn the_shipped_scenarios_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            ScenarioSpec::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            seen += 1;
        }
    }
    assert!(seen >= 1);
}

#[test]
fn a_layout_is_deterministic_for_a_seed_and_respects_its_bounds() {
    let spec = ScenarioSpec::from_toml(MINIMAL).unwrap();
    let a = spec.build(11);
    assert_eq!(a, spec.build(11));
    assert_ne!(a.objects, spec.build(12).objects);
    assert_eq!(a.objects.len(), 18);
    for &p in &a.objects {
        assert!(distance(p, a.deposit_center) > a.deposit_radius);
        assert!((0.0..=10.0).contains(&p[0]) && (0.0..=10.0).contains(&p[1]));
    }
    assert_eq!(a.robots[1].start, [1.0, 1.0]);
    assert!(distance(a.robots[0].start, a.deposit_center) < a.deposit_radius);
}

#[test]
fn the_default_team_is_two_thirds_p2() {
    let labels: Vec<String> = default_team(3).into_iter().map(|r| r.capability).collect();
    assert_eq!(labels, ["P2", "P2", "S/P1"]);
    let eight = default_team(8);
    assert_eq!(eight.iter().filter(|r| r.capability == "P2").count(), 6);
}

#[test]
fn default_starts_do_not_overlap() {
    let spec = ScenarioSpec::from_toml(MINIMAL)
        .unwrap()
        .with_default_team(16)
        .unwrap();
    let starts: Vec<_> = spec.build(1).robots.iter().map(|r| r.start).collect();
    for (i, &a) in starts.iter().enumerate() {
        for &b in &starts[i + 1..] {
            assert!(distance(a, b) >= 2.0 * spec.physics.robot_radius);
        }
    }
}

fn error_of(text: &str) -> ScenarioError {
    ScenarioSpec::from_toml(text).unwrap_err()
}

#[test]
fn cluster_size_and_spread_shape_the_layout() {
    let with = |extra: &str| {
        ScenarioSpec::from_toml(&MINIMAL.replace("count = 18", &format!("count = 18\n{extra}")))
            .expect("valid")
            .build(3)
            .objects
    };
    assert_eq!(
        with(""),
        with("cluster_size = 4.0"),
        "4 per cluster is the default"
    );
    let nearest = |objects: &[[f32; 2]]| {
        let mut gaps: Vec<f32> = objects
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                objects
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, &q)| distance(p, q))
                    .fold(f32::INFINITY, f32::min)
            })
            .collect();
        gaps.sort_by(f32::total_cmp);
        gaps[gaps.len() / 2]
    };
    let tight = with("clustered_fraction = 1.0\ncluster_spread = 0.1");
    let loose = with("clustered_fraction = 1.0\ncluster_spread = 0.8");
    assert!(nearest(&tight) < nearest(&loose));
}

#[test]
fn even_clusters_deal_the_same_number_of_objects_to_every_centre() {
    let spec = ScenarioSpec::from_toml(&MINIMAL.replace(
        "count = 18",
        "count = 12\nclustered_fraction = 1.0\ncluster_size = 2.0\ncluster_spread = 0.1\neven_clusters = true",
    ))
    .expect("valid");
    let objects = spec.build(5).objects;
    // Tight pairs, apart from each other: every object has exactly one other near it.
    for (i, &p) in objects.iter().enumerate() {
        let near = objects
            .iter()
            .enumerate()
            .filter(|&(j, &q)| j != i && distance(p, q) < 0.6)
            .count();
        assert_eq!(near, 1, "object {i} at {p:?}");
    }
}

#[test]
fn errors_name_the_key() {
    let unknown = error_of(&MINIMAL.replace("radius = 1.0", "radius = 1.0\ncolour = 3"));
    assert_eq!(unknown.key, "colour");
    let capability = error_of(&MINIMAL.replace("\"S/P1\"", "\"X9\""));
    assert_eq!(capability.key, "robots[1].capability");
    let outside = error_of(&MINIMAL.replace("[1.0, 1.0]", "[11.0, 1.0]"));
    assert_eq!(outside.key, "robots[1].start");
    let negative = error_of(&MINIMAL.replace("width = 10.0", "width = -1.0"));
    assert_eq!(negative.key, "arena.width");
    let zero = error_of(&MINIMAL.replace("count = 18", "count = 0"));
    assert_eq!(zero.key, "objects.count");
    let size = error_of(&MINIMAL.replace("count = 18", "count = 18\ncluster_size = 0.5"));
    assert_eq!(size.key, "objects.cluster_size");
    let spread = error_of(&MINIMAL.replace("count = 18", "count = 18\ncluster_spread = -1.0"));
    assert_eq!(spread.key, "objects.cluster_spread");
    let both = error_of(&MINIMAL.replace("count = 18", "count = 1\npositions = [[1.0, 1.0]]"));
    assert_eq!(both.key, "objects");
    let missing = error_of(&MINIMAL.replace("[deposit]", "[depot]"));
    assert!(
        missing.key == "depot" || missing.key == "deposit",
        "{missing}"
    );
    let syntax = error_of("[arena\nwidth = ");
    assert_eq!(syntax.key, "(syntax)");
    let mut physics = MINIMAL.to_owned();
    physics.push_str("[physics]\nreach = 0.1\n");
    assert_eq!(error_of(&physics).key, "physics.reach");
}
