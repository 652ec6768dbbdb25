//! The shape of a scenario file: one type per TOML table, with the defaults of the keys
//! a file may leave out.

use serde::{de, Deserialize, Deserializer, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    pub width: f32,
    pub height: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepositSpec {
    #[serde(deserialize_with = "point")]
    pub center: [f32; 2],
    pub radius: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectsSpec {
    /// Random layout: how many objects.
    pub count: Option<usize>,
    /// Random layout: its seed. Without it, the episode seed is used.
    pub seed: Option<u64>,
    /// Random layout: how many natural clusters (default: count / cluster_size, at
    /// least 1).
    pub clusters: Option<usize>,
    /// Random layout without `clusters`: objects per cluster centre on average (default
    /// 4), so that the number of clusters follows the object count.
    pub cluster_size: Option<f64>,
    /// Random layout: deal the clustered objects to the centres in turn, so that every
    /// cluster gets the same number (±1), instead of drawing a centre for each (default
    /// false).
    #[serde(default)]
    pub even_clusters: bool,
    /// Random layout: the standard deviation of a cluster's objects around its centre,
    /// per axis, m (default 0.8 × physics.reach, so most of a cluster is one pick).
    pub cluster_spread: Option<f32>,
    /// Random layout: the share of objects placed around the cluster centres (default
    /// 0.7); the rest lie uniformly at random. 0 scatters every object.
    pub clustered_fraction: Option<f64>,
    /// Explicit layout, instead of `count`.
    #[serde(default, deserialize_with = "optional_points")]
    pub positions: Option<Vec<[f32; 2]>>,
    /// Object disc radius, m.
    #[serde(default = "default_object_radius")]
    pub radius: f32,
}

fn default_object_radius() -> f32 {
    0.05
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// "P2", "S/P1", "P1" or "S".
    pub capability: String,
    /// Start position; by default robots start packed inside the deposit zone.
    #[serde(default, deserialize_with = "optional_point")]
    pub start: Option<[f32; 2]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Control period: one lockstep tick, s.
    pub tick_s: f32,
    /// Physics steps per tick.
    pub substeps: u32,
    pub robot_radius: f32,
    pub robot_mass: f32,
    /// Speed limit of the velocity servo, m/s.
    pub max_speed: f32,
    /// Acceleration limit of the velocity servo, m/s² (force = mass × this, at most).
    pub max_accel: f32,
    /// Turn-rate limit, rad/s.
    pub max_turn_rate: f32,
    /// Centre-to-centre distance within which an object can be picked, m.
    pub reach: f32,
    pub object_mass: f32,
    /// Floor friction of objects, as linear damping, 1/s.
    pub object_damping: f32,
    /// The sweeper's plow: width across the heading and depth along it, m.
    pub plow_width: f32,
    pub plow_depth: f32,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        Self {
            tick_s: 0.05,
            substeps: 2,
            robot_radius: 0.15,
            robot_mass: 5.0,
            max_speed: 0.5,
            max_accel: 1.0,
            max_turn_rate: 4.0,
            reach: 0.35,
            object_mass: 0.1,
            object_damping: 4.0,
            plow_width: 0.5,
            plow_depth: 0.06,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSpec {
    /// How long a pick keeps a robot still, s.
    pub pick_time_s: f32,
    pub drop_time_s: f32,
    /// How long a role switch (S ↔ P1) takes, s.
    pub switch_time_s: f32,
    /// Simulated time after which the episode fails, s.
    pub time_limit_s: f32,
    /// Lockstep: wall time a live robot may take to answer a tick before it is declared dead, s.
    pub lockstep_timeout_s: f32,
    /// Wall time every robot has to send its first command, s.
    pub startup_timeout_s: f32,
}

impl Default for TimingSpec {
    fn default() -> Self {
        Self {
            pick_time_s: 1.0,
            drop_time_s: 0.5,
            switch_time_s: 2.0,
            time_limit_s: 600.0,
            lockstep_timeout_s: 3.0,
            startup_timeout_s: 20.0,
        }
    }
}

/// A parsed and checked scenario file, before its layout is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    #[serde(default = "default_name")]
    pub name: String,
    /// The episode seed used when the command line gives none.
    #[serde(default)]
    pub seed: u64,
    pub arena: ArenaSpec,
    pub deposit: DepositSpec,
    pub objects: ObjectsSpec,
    pub robots: Vec<RobotSpec>,
    #[serde(default)]
    pub physics: PhysicsSpec,
    #[serde(default)]
    pub timing: TimingSpec,
}

fn default_name() -> String {
    "unnamed".into()
}

/// A position, `[x, y]`: exactly two numbers (serde's own `[f32; 2]` would take the first
/// two of a longer array and drop the rest).
struct Point([f32; 2]);

impl<'de> Deserialize<'de> for Point {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Numbers;
        impl<'de> de::Visitor<'de> for Numbers {
            type Value = Point;

            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a position [x, y]")
            }

            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Point, A::Error> {
                let x = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let y = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                let mut len = 2;
                while seq.next_element::<de::IgnoredAny>()?.is_some() {
                    len += 1;
                }
                if len == 2 {
                    Ok(Point([x, y]))
                } else {
                    Err(de::Error::invalid_length(len, &self))
                }
            }
        }
        deserializer.deserialize_seq(Numbers)
    }
}

fn point<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[f32; 2], D::Error> {
    Point::deserialize(deserializer).map(|p| p.0)
}

fn optional_point<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<[f32; 2]>, D::Error> {
    Ok(Option::<Point>::deserialize(deserializer)?.map(|p| p.0))
}

fn optional_points<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<Vec<[f32; 2]>>, D::Error> {
    Ok(Option::<Vec<Point>>::deserialize(deserializer)?
        .map(|points| points.into_iter().map(|p| p.0).collect()))
}
