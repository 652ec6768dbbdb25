//! Writing experiment results: an output directory, CSV tables and Markdown reports.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Creates the output directory (and its parents), naming it in the error.
pub fn prepare(dir: &Path) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("--out: cannot create {}: {e}", dir.display()))?;
    Ok(dir.to_path_buf())
}

pub fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A CSV table: a header, then rows of already formatted fields (none contains a comma).
pub struct Csv {
    text: String,
}

impl Csv {
    pub fn new(columns: &[&str]) -> Self {
        Self {
            text: columns.join(",") + "\n",
        }
    }

    pub fn row(&mut self, fields: &[String]) {
        let _ = writeln!(self.text, "{}", fields.join(","));
    }

    pub fn save(&self, path: &Path) -> Result<(), String> {
        write(path, &self.text)
    }
}

/// A Markdown table from a header and rows.
pub fn markdown_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut text = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for row in rows {
        let _ = writeln!(text, "| {} |", row.join(" | "));
    }
    text
}

/// The command line that produced a result, for the reports.
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("forage-lab {}", args.join(" "))
}
