//! What the forage-lab command-line tests share: running the binary.

use std::process::Command;

/// Runs forage-lab with `args`: its exit code, stdout and stderr.
pub fn forage_lab(args: &[&str]) -> (Option<i32>, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_forage-lab"))
        .args(args)
        .output()
        .expect("run forage-lab");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}
