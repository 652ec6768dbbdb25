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
    assert_eq!(unknown.key, "deposit.colour");
    let capability = error_of(&MINIMAL.replace("\"S/P1\"", "\"X9\""));
    assert_eq!(capability.key, "robots[1].capability");
    let outside = error_of(&MINIMAL.replace("[1.0, 1.0]", "[11.0, 1.0]"));
    assert_eq!(outside.key, "robots[1].start[0]");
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
    assert_eq!(missing.key, "depot", "{missing}");
    // A syntax error names what is written on its line: here the broken header's table.
    let syntax = error_of("[arena\nwidth = ");
    assert_eq!(syntax.key, "arena");
    let duplicate = error_of(&MINIMAL.replace("[arena]\n", "[arena]\nwidth = 1.0\n"));
    assert_eq!(duplicate.key, "arena.width", "{duplicate}");
    let huge = error_of(&format!("seed = 9223372036854775808\n{MINIMAL}"));
    assert_eq!(huge.key, "seed", "{huge}");
    assert_eq!(error_of("= 3\n").key, "(syntax)", "no key on the line");
    let mut physics = MINIMAL.to_owned();
    physics.push_str("[physics]\nreach = 0.1\n");
    assert_eq!(error_of(&physics).key, "physics.reach");
}

/// MINIMAL without its indentation, so that columns are easy to count.
fn field() -> String {
    MINIMAL
        .trim_start()
        .lines()
        .map(|line| format!("{}\n", line.trim_start()))
        .collect()
}

/// `field()` with one line replaced.
fn field_with(line: &str, replacement: &str) -> String {
    let text = field();
    assert!(text.contains(&format!("{line}\n")), "no line {line:?}");
    text.replacen(&format!("{line}\n"), &format!("{replacement}\n"), 1)
}

#[test]
fn a_wrong_type_names_the_full_key_path_the_line_and_the_column() {
    let error = error_of(&field_with("height = 10.0", "height = \"tall\""));
    assert_eq!(
        error.to_string(),
        "scenario key `arena.height` (line 3, column 10): invalid type: string \"tall\", \
         expected f32"
    );
    assert_eq!(
        error.location,
        Some(LineColumn {
            line: 3,
            column: 10
        })
    );
    // In an array of tables.
    let error = error_of(&field_with("capability = \"S/P1\"", "capability = 5"));
    assert_eq!(
        error.to_string(),
        "scenario key `robots[1].capability` (line 12, column 14): invalid type: integer `5`, \
         expected a string"
    );
    // A position of three numbers, and one that is not an array.
    let error = error_of(&field_with("start = [1.0, 1.0]", "start = [1.0, 1.0, 3.0]"));
    assert_eq!(
        error.to_string(),
        "scenario key `robots[1].start` (line 13, column 9): invalid length 3, expected a \
         position [x, y]"
    );
    let error = error_of(&field_with("center = [5.0, 5.0]", "center = [5.0, \"x\"]"));
    assert_eq!(error.key, "deposit.center[1]");
    assert_eq!(
        error.location,
        Some(LineColumn {
            line: 5,
            column: 16
        })
    );
    // A number where a table belongs, and a table where a number belongs.
    let error = error_of(&format!(
        "arena = 1\n{}",
        field().replace("[arena]\nwidth = 10.0\nheight = 10.0\n", "")
    ));
    assert_eq!(
        error.to_string(),
        "scenario key `arena` (line 1, column 9): invalid type: integer `1`, expected a table"
    );
    let error = error_of(&field_with("width = 10.0", "width = { a = 1 }"));
    assert_eq!(error.key, "arena.width");
    assert_eq!(error.location.map(|l| l.line), Some(2));
}

#[test]
fn an_unknown_or_missing_key_is_named_with_its_table() {
    let error = error_of(&field_with("radius = 1.0", "radius = 1.0\ncolour = 3"));
    assert_eq!(
        error.to_string(),
        "scenario key `deposit.colour` (line 7, column 1): unknown field `colour`, expected \
         `center` or `radius`"
    );
    let error = error_of(&format!("{}[physics]\nticks = 3\n", field()));
    assert_eq!(error.key, "physics.ticks");
    assert_eq!(
        error.location,
        Some(LineColumn {
            line: 15,
            column: 1
        })
    );
    let error = error_of(&field_with("capability = \"P2\"", ""));
    assert_eq!(
        error.to_string(),
        "scenario key `robots[0].capability` (line 9, column 1): missing field `capability`"
    );
    let error = error_of(&field().replace("[arena]\nwidth = 10.0\nheight = 10.0\n", ""));
    assert_eq!(error.key, "arena");
    assert_eq!(error.problem, "missing field `arena`");
}

#[test]
fn a_syntax_error_has_its_line_and_column() {
    let error = error_of("[arena\nwidth = ");
    assert_eq!(error.key, "arena");
    assert_eq!(error.location, Some(LineColumn { line: 1, column: 7 }));
    let error = error_of("[arena\nwidth = 3.0");
    assert_eq!(
        error.to_string(),
        "scenario key `arena` (line 1, column 7): invalid table header: expected `.`, `]`",
        "one line"
    );
    let error = error_of(&field_with("height = 10.0", "height = 10.0\nwidth = 3.0"));
    assert_eq!(
        error.to_string(),
        "scenario key `arena.width` (line 4, column 1): duplicate key `width` in table `arena`"
    );
}

#[test]
fn an_out_of_range_value_names_the_field_the_value_and_the_range() {
    let error = error_of(&field_with("width = 10.0", "width = 5000.0"));
    assert_eq!(
        error.to_string(),
        "scenario key `arena.width` (line 2, column 9): 5000 is outside the allowed range \
         [0.5, 1000]"
    );
    let error = error_of(&field_with("width = 10.0", "width = nan"));
    assert_eq!(
        error.problem,
        "NaN is outside the allowed range [0.5, 1000]"
    );
    let error = error_of(&field_with("start = [1.0, 1.0]", "start = [1.0, 11.0]"));
    assert_eq!(
        error.to_string(),
        "scenario key `robots[1].start[1]` (line 13, column 15): 11 is outside the allowed \
         range [0, 10]"
    );
    let error = error_of(&field_with(
        "count = 18",
        "positions = [[1.0, 1.0], [2.0, -2.0]]",
    ));
    assert_eq!(
        error.to_string(),
        "scenario key `objects.positions[1][1]` (line 8, column 32): -2 is outside the allowed \
         range [0, 10]"
    );
    // An integer that its type cannot hold gets the key's range too.
    let error = error_of(&field_with("count = 18", "count = -1"));
    assert_eq!(
        error.to_string(),
        "scenario key `objects.count` (line 8, column 9): -1 is outside the allowed range \
         [1, 1024]"
    );
    let error = error_of(&format!("{}[physics]\nsubsteps = 5000000000000\n", field()));
    assert_eq!(
        error.to_string(),
        "scenario key `physics.substeps` (line 15, column 12): 5000000000000 is outside the \
         allowed range [1, 64]"
    );
    let error = error_of(&format!("seed = -3\n{}", field()));
    assert_eq!(
        error.problem,
        "-3 is outside the allowed range [0, 18446744073709551615]"
    );
    let robots = "[[robots]]\ncapability = \"P2\"\n".repeat(33);
    let error = error_of(&format!("{}{robots}", field()));
    assert_eq!(error.key, "robots");
    assert_eq!(
        error.problem,
        "35 entries is outside the allowed range [1, 32] entries"
    );
    let error = error_of(&format!("name = \"{}\"\n{}", "n".repeat(200), field()));
    assert_eq!(
        error.to_string(),
        "scenario key `name` (line 1, column 8): a name of 200 bytes is outside the allowed \
         range [0, 128] bytes"
    );
}

#[test]
fn every_number_has_an_upper_bound() {
    let objects = [
        "clusters",
        "cluster_size",
        "cluster_spread",
        "clustered_fraction",
        "radius",
    ];
    for key in objects {
        let error = error_of(&field_with(
            "count = 18",
            &format!("count = 18\n{key} = 1e9"),
        ));
        // `clusters = 1e9` is a float where an integer belongs: a wrong type.
        assert!(error.key == format!("objects.{key}"), "{key}: {error}");
    }
    let error = error_of(&field_with(
        "count = 18",
        "count = 18\nclusters = 1000000000",
    ));
    assert_eq!(error.key, "objects.clusters");
    let error = error_of(&field_with("count = 18", "count = 1000000000"));
    assert_eq!(error.key, "objects.count");
    for key in ["width", "height"] {
        let error = error_of(&field_with(
            &format!("{key} = 10.0"),
            &format!("{key} = 1e9"),
        ));
        assert_eq!(error.key, format!("arena.{key}"));
    }
    let error = error_of(&field_with("radius = 1.0", "radius = 1e9"));
    assert_eq!(error.key, "deposit.radius");
    let physics = [
        "tick_s",
        "substeps",
        "robot_radius",
        "robot_mass",
        "max_speed",
        "max_accel",
        "max_turn_rate",
        "reach",
        "object_mass",
        "object_damping",
        "plow_width",
        "plow_depth",
    ];
    let timing = [
        "pick_time_s",
        "drop_time_s",
        "switch_time_s",
        "time_limit_s",
        "lockstep_timeout_s",
        "startup_timeout_s",
    ];
    for (table, keys) in [("physics", &physics[..]), ("timing", &timing[..])] {
        for key in keys {
            let big = if *key == "substeps" { "65" } else { "1e9" };
            let error = error_of(&format!("{}[{table}]\n{key} = {big}\n", field()));
            assert_eq!(error.key, format!("{table}.{key}"), "{error}");
            assert!(
                error.problem.contains("outside the allowed range ["),
                "{error}"
            );
            assert_eq!(
                error.location,
                Some(LineColumn {
                    line: 15,
                    column: key.len() + 4
                })
            );
        }
    }
}

#[test]
fn a_trillion_clusters_is_an_error_not_a_capacity_overflow() {
    let text = field_with("count = 18", "count = 18\nclusters = 1000000000000");
    let error = error_of(&text);
    assert_eq!(
        error.to_string(),
        "scenario key `objects.clusters` (line 9, column 12): 1000000000000 is outside the \
         allowed range [1, 1024]"
    );
    // The largest accepted count of clusters builds.
    let spec = ScenarioSpec::from_toml(&field_with("count = 18", "count = 18\nclusters = 1024"))
        .expect("valid");
    assert_eq!(spec.build(1).objects.len(), 18);
}

#[test]
fn objects_that_cannot_fit_and_robots_outside_the_walls_are_errors() {
    let error = error_of(&field_with("count = 18", "count = 256\nradius = 0.19"));
    assert_eq!(error.key, "objects.count");
    assert!(
        error
            .problem
            .starts_with("256 is outside the allowed range [1, 114] for this field"),
        "{error}"
    );
    assert_eq!(error.location, Some(LineColumn { line: 8, column: 9 }));
    // As many as are allowed are laid out, keeping their gaps.
    for fraction in ["0.0", "0.7", "1.0"] {
        let spec = ScenarioSpec::from_toml(&field_with(
            "count = 18",
            &format!("count = 114\nradius = 0.19\nclustered_fraction = {fraction}"),
        ))
        .expect("valid");
        let objects = spec.build(2).objects;
        for (i, &a) in objects.iter().enumerate() {
            for &b in &objects[i + 1..] {
                assert!(distance(a, b) >= 0.57 - 1e-4, "{fraction}: {a:?} {b:?}");
            }
        }
    }
    // A deposit zone that covers the whole floor leaves no room at all.
    let error = error_of(&field_with("radius = 1.0", "radius = 20.0"));
    assert!(
        error
            .problem
            .starts_with("18 is outside the allowed range [1, 0]"),
        "{error}"
    );
    // Robots packed around a deposit centre in a corner would start outside the arena.
    let robots = "[[robots]]\ncapability = \"P2\"\n".repeat(8);
    let error = error_of(&format!(
        "{}{robots}",
        field_with("center = [5.0, 5.0]", "center = [0.2, 0.2]")
    ));
    assert_eq!(error.key, "robots[4].start");
    assert!(error
        .problem
        .contains("is outside the allowed range [0, 10] × [0, 10]"));
}

#[test]
fn a_check_of_a_default_value_has_no_location() {
    let error = error_of(&field_with("count = 18", "count = 18\nradius = 0.5"));
    assert_eq!(error.key, "physics.reach");
    assert_eq!(error.location, None);
    assert!(error
        .to_string()
        .starts_with("scenario key `physics.reach`: 0.35 must exceed"));
}

#[test]
fn an_endless_or_binary_file_is_refused_not_read_forever() {
    let endless = ScenarioSpec::from_file(Path::new("/dev/zero")).unwrap_err();
    assert_eq!(endless.key, "(file)");
    assert!(
        endless.problem.contains("larger than 1048576 bytes"),
        "{endless}"
    );
    let dir = std::env::temp_dir().join(format!("scenario-binary-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, [b'a', 0xff, 0xfe]).unwrap();
    let error = ScenarioSpec::from_file(&binary).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        error.problem.contains("not UTF-8 text (at byte 1)"),
        "{error}"
    );
}

#[test]
fn a_name_with_a_line_break_is_refused() {
    let text = format!("name = \"two\\nlines\"\n{MINIMAL}");
    let error = ScenarioSpec::from_toml(&text).unwrap_err();
    assert_eq!(error.key, "name");
    assert!(error.problem.contains("control characters"), "{error}");
}
