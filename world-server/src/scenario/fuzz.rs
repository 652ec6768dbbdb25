//! Property tests ("fuzzing") of the scenario parser: whatever the text, `from_toml` gives
//! a spec or an error that names a key, never a panic; and every spec it accepts builds,
//! for any seed, into a scenario with the objects and robots it asked for, all inside
//! the arena.
//!
//! The inputs: arbitrary strings and bytes; cuts and splices of `scenarios/default.toml`;
//! arbitrary TOML documents (a strategy over `toml::Value` trees, with the scenario's own
//! key names among the random ones); and the default scenario with one to three keys
//! replaced by a random value of a random type, removed, or added.
//!
//! Each property runs 64 cases by default, so that CI stays quick. `PROPTEST_CASES`
//! overrides that (and proptest's other `PROPTEST_*` variables apply as usual); a long
//! run on demand:
//!
//! ```sh
//! PROPTEST_CASES=20000 cargo test -p world-server --release --lib scenario::fuzz
//! ```

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::Config;
use toml::Value;

use super::*;

const DEFAULT: &str = include_str!("../../../scenarios/default.toml");

/// 64 cases, unless `PROPTEST_CASES` says otherwise (`Config::default()` reads it).
fn config() -> Config {
    let from_env = Config::default();
    if std::env::var_os("PROPTEST_CASES").is_some() {
        from_env
    } else {
        Config {
            cases: 64,
            ..from_env
        }
    }
}

/// The property itself: an error names a key; a spec builds into what it describes.
fn parse_and_build(text: &str, seed: u64, valid_toml: bool) -> Result<(), TestCaseError> {
    match ScenarioSpec::from_toml(text) {
        Err(error) => {
            prop_assert!(!error.key.is_empty(), "{error}");
            prop_assert!(!error.to_string().contains('\n'), "not one line: {error}");
            prop_assert!(
                error
                    .to_string()
                    .starts_with(&format!("scenario key `{}`", error.key)),
                "{error}"
            );
            if valid_toml {
                prop_assert_ne!(&error.key, "(syntax)", "{}\n{}", error, text);
            }
        }
        Ok(spec) => {
            let scenario = spec.build(seed);
            prop_assert_eq!(&scenario, &spec.build(seed), "not deterministic");
            let objects = spec
                .objects
                .positions
                .as_ref()
                .map_or_else(|| spec.objects.count.unwrap_or(0), Vec::len);
            prop_assert_eq!(scenario.objects.len(), objects);
            prop_assert_eq!(scenario.robots.len(), spec.robots.len());
            let [w, h] = scenario.arena;
            let inside = |[x, y]: [f32; 2]| (0.0..=w).contains(&x) && (0.0..=h).contains(&y);
            for &p in &scenario.objects {
                prop_assert!(inside(p), "object at {:?} outside {} × {}", p, w, h);
            }
            for robot in &scenario.robots {
                prop_assert!(inside(robot.start), "robot at {:?}", robot.start);
            }
        }
    }
    Ok(())
}

/// Every key of a scenario file, and a few that are none.
const KEYS: &[&str] = &[
    "name",
    "seed",
    "arena",
    "width",
    "height",
    "deposit",
    "center",
    "radius",
    "objects",
    "count",
    "clusters",
    "cluster_size",
    "even_clusters",
    "cluster_spread",
    "clustered_fraction",
    "positions",
    "robots",
    "capability",
    "start",
    "physics",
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
    "timing",
    "pick_time_s",
    "drop_time_s",
    "switch_time_s",
    "time_limit_s",
    "lockstep_timeout_s",
    "startup_timeout_s",
    "colour",
    "",
];

fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => proptest::sample::select(KEYS).prop_map(str::to_owned),
        1 => "[a-z_. \"]{1,10}",
    ]
}

fn integer() -> impl Strategy<Value = i64> {
    prop_oneof![
        any::<i64>(),
        -3i64..300,
        Just(0),
        Just(1_000_000_000_000),
        Just(i64::MAX),
        Just(i64::MIN),
    ]
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        -5.0f64..1100.0,
        0.0f64..2.0,
        Just(0.0),
        Just(-0.0),
        Just(1e-30),
        Just(1e300),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
    ]
}

fn scalar() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<bool>().prop_map(Value::Boolean),
        integer().prop_map(Value::Integer),
        float().prop_map(Value::Float),
        prop_oneof!["P2|S/P1|P1|S|X9", "\\PC{0,12}"].prop_map(Value::String),
        Just(Value::Datetime("1979-05-27T07:32:00Z".parse().unwrap())),
    ]
}

/// A TOML value of any type, nested a few levels deep.
fn value() -> impl Strategy<Value = Value> {
    scalar().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            proptest::collection::btree_map(key(), inner, 0..6)
                .prop_map(|map| Value::Table(map.into_iter().collect())),
        ]
    })
}

/// A number of the kind `original` holds (a position gets two), from pre-drawn numbers.
fn renumber(original: &Value, (int, x, y): (i64, f64, f64)) -> Value {
    match original {
        Value::Integer(_) => Value::Integer(int),
        Value::Array(_) => Value::Array(vec![Value::Float(x), Value::Float(y)]),
        _ => Value::Float(x),
    }
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// The path of every key and array element under `value`.
fn paths(value: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    let children: Vec<(Step, &Value)> = match value {
        Value::Table(table) => table
            .iter()
            .map(|(k, v)| (Step::Key(k.clone()), v))
            .collect(),
        Value::Array(array) => array
            .iter()
            .enumerate()
            .map(|(i, v)| (Step::Index(i), v))
            .collect(),
        _ => return,
    };
    for (step, child) in children {
        prefix.push(step);
        out.push(prefix.clone());
        paths(child, prefix, out);
        prefix.pop();
    }
}

fn at_mut<'a>(root: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(root, |node, step| match (step, node) {
        (Step::Key(k), Value::Table(table)) => table.get_mut(k),
        (Step::Index(i), Value::Array(array)) => array.get_mut(*i),
        _ => None,
    })
}

#[derive(Debug, Clone)]
enum Mutation {
    /// A random value of a random type.
    Replace(Index, Value),
    /// A number of the key's own kind, mostly near the ranges that matter.
    Renumber(Index, (i64, f64, f64)),
    /// A number scaled (an integer shifted), mostly staying within its range.
    Nudge(Index, f64, i64),
    Remove(Index),
    /// A key (known or not) added to a table.
    Add(Index, String, Value),
    /// A key of `[objects]` that the default leaves out, with a plausible value.
    AddLayoutKey(Index, f64, i64),
}

/// The `[objects]` keys that `scenarios/default.toml` leaves commented out.
const LAYOUT_KEYS: &[&str] = &[
    "seed",
    "clusters",
    "cluster_size",
    "even_clusters",
    "cluster_spread",
    "clustered_fraction",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        3 => (any::<Index>(), value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        3 => (any::<Index>(), (integer(), float(), float()))
            .prop_map(|(i, n)| Mutation::Renumber(i, n)),
        3 => (any::<Index>(), 0.1f64..4.0, -20i64..300)
            .prop_map(|(i, factor, shift)| Mutation::Nudge(i, factor, shift)),
        1 => any::<Index>().prop_map(Mutation::Remove),
        3 => (any::<Index>(), 0.0f64..3.0, -2i64..300)
            .prop_map(|(i, x, n)| Mutation::AddLayoutKey(i, x, n)),
        2 => (any::<Index>(), key(), value()).prop_map(|(i, k, v)| Mutation::Add(i, k, v)),
    ]
}

fn mutate(doc: &mut Value, mutation: &Mutation) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    let pick = |i: &Index| all[i.index(all.len())].clone();
    match mutation {
        Mutation::Replace(i, v) => {
            if let Some(node) = at_mut(doc, &pick(i)) {
                *node = v.clone();
            }
        }
        Mutation::Renumber(i, numbers) => {
            if let Some(node) = at_mut(doc, &pick(i)) {
                *node = renumber(node, *numbers);
            }
        }
        Mutation::Nudge(i, factor, shift) => match at_mut(doc, &pick(i)) {
            Some(Value::Float(x)) => *x *= factor,
            Some(Value::Integer(n)) => *n = n.saturating_add(*shift),
            Some(Value::Array(array)) => {
                for x in array {
                    if let Value::Float(x) = x {
                        *x *= factor;
                    }
                }
            }
            _ => {}
        },
        Mutation::AddLayoutKey(i, x, n) => {
            let key = LAYOUT_KEYS[i.index(LAYOUT_KEYS.len())];
            let value = match key {
                "seed" | "clusters" => Value::Integer(*n),
                "even_clusters" => Value::Boolean(*n % 2 == 0),
                "cluster_size" => Value::Float(x * 100.0),
                "clustered_fraction" => Value::Float(x / 2.5),
                _ => Value::Float(*x),
            };
            if let Some(Value::Table(objects)) = doc.get_mut("objects") {
                objects.insert(key.to_owned(), value);
            }
        }
        Mutation::Remove(i) => {
            let path = pick(i);
            let (last, parent) = path.split_last().expect("paths are not empty");
            match (last, at_mut(doc, parent)) {
                (Step::Key(k), Some(Value::Table(table))) => {
                    table.remove(k);
                }
                (Step::Index(i), Some(Value::Array(array))) => {
                    array.remove(*i);
                }
                _ => {}
            }
        }
        Mutation::Add(i, k, v) => {
            let path = pick(i);
            let parent = match at_mut(doc, &path) {
                Some(Value::Table(_)) => path,
                _ => path[..path.len() - 1].to_vec(),
            };
            if let Some(Value::Table(table)) = at_mut(doc, &parent) {
                table.insert(k.clone(), v.clone());
            }
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn any_string_parses_or_names_a_key(text in "\\PC{0,200}", seed in any::<u64>()) {
        parse_and_build(&text, seed, false)?;
    }

    #[test]
    fn any_bytes_parse_or_name_a_key(
        bytes in proptest::collection::vec(any::<u8>(), 0..300),
        seed in any::<u64>(),
    ) {
        parse_and_build(&String::from_utf8_lossy(&bytes), seed, false)?;
    }

    #[test]
    fn cuts_and_splices_of_the_default_scenario_parse_or_name_a_key(
        cut in any::<Index>(),
        len in 0usize..200,
        splice in "[\\[\\]a-z_.=\"' 0-9,{}#\n-]{0,20}",
        seed in any::<u64>(),
    ) {
        let start = cut.index(DEFAULT.len());
        let end = (start + len).min(DEFAULT.len());
        let (start, end) = (floor_char(DEFAULT, start), floor_char(DEFAULT, end));
        let text = format!("{}{splice}{}", &DEFAULT[..start], &DEFAULT[end..]);
        parse_and_build(&text, seed, false)?;
    }

    #[test]
    fn any_toml_document_parses_or_names_a_key(
        table in proptest::collection::btree_map(key(), value(), 0..8),
        seed in any::<u64>(),
    ) {
        let doc = Value::Table(table.into_iter().collect());
        if let Ok(text) = toml::to_string(&doc) {
            parse_and_build(&text, seed, true)?;
        }
    }

    #[test]
    fn the_default_scenario_with_random_keys_parses_or_names_a_key(
        mutations in proptest::collection::vec(mutation(), 1..=3),
        seed in any::<u64>(),
    ) {
        let mut doc: Value = toml::from_str(DEFAULT).expect("the default scenario");
        for m in &mutations {
            mutate(&mut doc, m);
        }
        if let Ok(text) = toml::to_string(&doc) {
            parse_and_build(&text, seed, true)?;
        }
    }
}

/// The largest char boundary of `text` at or before `at`.
fn floor_char(text: &str, mut at: usize) -> usize {
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}
