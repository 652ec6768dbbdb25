//! One process's part of a profile, as written to `DIR/parts/<process>.json`: its spans
//! and flights, its stages' histograms, and (from the world-server) the run's parameters.

use std::collections::BTreeMap;
use std::path::Path;

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use super::process::Process;

/// One span or flight on a thread's track.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct SpanRecord {
    /// Index into [`Part::names`].
    pub name: u32,
    pub thread: u32,
    pub start_ns: u64,
    pub duration_ns: u64,
    /// A message's (or a tick's) flight rather than a span of work.
    pub flight: bool,
}

/// A robot's deadlines in a realtime run.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Deadline {
    pub robot: usize,
    /// Ticks the world stepped without this robot's command for that tick.
    pub missed: u64,
    /// Commands that arrived after their tick was stepped (and applied to a later one).
    pub late: u64,
}

/// What a run was: its parameters as (name, value) pairs, in order, and in realtime each
/// robot's deadlines.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    pub parameters: Vec<(String, String)>,
    pub deadlines: Vec<Deadline>,
}

impl RunMeta {
    /// Adds a parameter.
    pub fn with(mut self, name: &str, value: impl ToString) -> Self {
        self.parameters.push((name.into(), value.to_string()));
        self
    }
}

/// A process's part.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Part {
    /// The track's name: `world-server`, `robot 0`, ….
    pub label: String,
    /// The track's place in the trace.
    pub order: u32,
    pub pid: u32,
    /// Thread track ids and names.
    pub threads: Vec<(u32, String)>,
    pub names: Vec<String>,
    pub spans: Vec<SpanRecord>,
    /// Spans beyond the trace's capacity: in the histograms, not in the trace.
    pub dropped_spans: u64,
    /// Each stage's histogram, ns: (a bucket's highest value, its count), as HdrHistogram
    /// iterates them, so that adding them into an equal histogram rebuilds it exactly.
    pub stages: BTreeMap<String, Vec<(u64, u64)>>,
    pub meta: RunMeta,
}

impl Part {
    /// `stages` in the order recorded: a span's `name` indexes them.
    pub(crate) fn new(
        process: &Process,
        stages: Vec<(&'static str, Histogram<u64>)>,
        spans: Vec<SpanRecord>,
        dropped_spans: u64,
        threads: Vec<(u32, String)>,
        meta: RunMeta,
    ) -> Self {
        let names = stages.iter().map(|(name, _)| (*name).to_owned()).collect();
        let stages = stages
            .into_iter()
            .map(|(name, histogram)| {
                let buckets = histogram
                    .iter_recorded()
                    .map(|v| (v.value_iterated_to(), v.count_at_value()))
                    .collect();
                (name.to_owned(), buckets)
            })
            .collect();
        Self {
            label: process.label(),
            order: process.order(),
            pid: std::process::id(),
            threads,
            names,
            spans,
            dropped_spans,
            stages,
            meta,
        }
    }

    /// Writes the part to `path` whole or not at all (a temporary file, renamed).
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let text = serde_json::to_vec(self).map_err(|e| format!("encoding the profile: {e}"))?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        let temporary = path.with_extension("json.partial");
        std::fs::write(&temporary, text)
            .and_then(|()| std::fs::rename(&temporary, path))
            .map_err(|e| format!("cannot write {}: {e}", path.display()))
    }

    /// Reads the part at `path`, and checks what a merge relies on: every span names a
    /// stage and ends within the clock's range, and no stage counts more samples than a
    /// u64 holds.
    pub fn read(path: &Path) -> Result<Self, String> {
        let part = Self::parse(path)?;
        part.check()
            .map_err(|problem| format!("{}: {problem}", path.display()))?;
        Ok(part)
    }

    fn check(&self) -> Result<(), String> {
        for (index, span) in self.spans.iter().enumerate() {
            if span.name as usize >= self.names.len() {
                return Err(format!(
                    "spans[{index}].name: {} is outside the allowed range [0, {}]",
                    span.name,
                    self.names.len() as i64 - 1
                ));
            }
            if span.start_ns.checked_add(span.duration_ns).is_none() {
                return Err(format!(
                    "spans[{index}]: start_ns {} + duration_ns {} is past the clock's range",
                    span.start_ns, span.duration_ns
                ));
            }
        }
        for (stage, buckets) in &self.stages {
            let total = buckets
                .iter()
                .try_fold(0u64, |total, &(_, count)| total.checked_add(count));
            if total.is_none() {
                return Err(format!(
                    "stages.{stage}: its counts add up to more than {}",
                    u64::MAX
                ));
            }
        }
        Ok(())
    }

    fn parse(path: &Path) -> Result<Self, String> {
        let text =
            std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        serde_json::from_slice(&text)
            .map_err(|e| format!("{}: not a profile part: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(json: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.json");
        std::fs::write(&path, json).unwrap();
        (dir, path)
    }

    const HEAD: &str = r#""label":"w","order":0,"pid":1,"threads":[],"dropped_spans":0,"meta":{"parameters":[],"deadlines":[]}"#;

    #[test]
    fn a_damaged_part_is_refused_naming_its_file_and_field() {
        let cases = [
            (
                r#""names":[],"spans":[],"stages":{"tick":[[5,18446744073709551615],[6,1]]}"#,
                "stages.tick: its counts add up to more than 18446744073709551615",
            ),
            (
                r#""names":["a"],"spans":[{"name":3,"thread":0,"start_ns":1,"duration_ns":1,"flight":false}],"stages":{}"#,
                "spans[0].name: 3 is outside the allowed range [0, 0]",
            ),
            (
                r#""names":["a"],"spans":[{"name":0,"thread":0,"start_ns":18446744073709551615,"duration_ns":1,"flight":false}],"stages":{}"#,
                "spans[0]: start_ns 18446744073709551615 + duration_ns 1 is past the clock's range",
            ),
            (r#""names":"#, "not a profile part"),
        ];
        for (body, expected) in cases {
            let (_dir, path) = written(&format!("{{{HEAD},{body}}}"));
            let error = Part::read(&path).unwrap_err();
            assert!(
                error.contains("w.json") && error.contains(expected),
                "{error}"
            );
        }
    }
}
