//! `forage-lab view FILE --out DIR`: an episode's recording for people.
//!
//! It writes `DIR/view.html`, one self-contained page (its data and script inline, no
//! network) that animates the field: the arena, the deposit, the objects (free, carried,
//! deposited), the robots coloured by role with the plow when down, each robot's
//! current task and the plan's entities, and deaths and relearnings on a timeline, with
//! play, pause, a scrub bar, speed and tick stepping; and `DIR/paths.png` (and `.svg`),
//! the robots' paths. The field comes from the recorded sensations, the tasks and
//! entities from a replay of the recorded brains ([`timeline`]).

use std::path::{Path, PathBuf};

use serde::Serialize;

pub mod paths;
pub mod timeline;

/// The page, with `/*THINKALIKE_DATA*/` where the timeline's JSON goes.
const PAGE: &str = include_str!("../../assets/view.html");
const DATA_SLOT: &str = "/*THINKALIKE_DATA*/";

/// What `view` wrote.
#[derive(Debug, Serialize)]
pub struct Written {
    pub page: PathBuf,
    pub paths: PathBuf,
    pub frames: usize,
    pub page_bytes: usize,
    /// Whether every replayed brain matched the recording (the tasks shown are theirs).
    pub brains_identical: bool,
}

/// The page for `timeline`: its JSON inlined with every `<` escaped (`\u003c`, the same
/// string to JSON), so that nothing in it can end or open a tag.
pub fn page(timeline: &timeline::Timeline) -> Result<String, String> {
    let json = serde_json::to_string(timeline).map_err(|e| e.to_string())?;
    Ok(PAGE.replacen(DATA_SLOT, &json.replace('<', "\\u003c"), 1))
}

/// Writes the view of the recording at `file` into `out`.
pub fn run(file: &Path, out: &Path) -> Result<Written, String> {
    let timeline = timeline::collect(file)?;
    if timeline.ticks.is_empty() {
        return Err(format!(
            "{}: the recording holds no sensation to show",
            file.display()
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("--out {}: {e}", out.display()))?;
    let html = page(&timeline)?;
    let page_path = out.join("view.html");
    std::fs::write(&page_path, &html).map_err(|e| format!("{}: {e}", page_path.display()))?;
    let stem = out.join("paths");
    crate::plot::save(&stem, &paths::Paths(&timeline))?;
    Ok(Written {
        page: page_path,
        paths: stem.with_extension("png"),
        frames: timeline.ticks.len(),
        page_bytes: html.len(),
        brains_identical: timeline.notice.is_none(),
    })
}
