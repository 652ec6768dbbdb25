//! The viewer's flags: every bad one gets exit 2 and a one-line error that names the
//! flag, the value and the allowed range (docs/HARDENING.md), before it listens.

use std::process::Command;

/// Runs the viewer with `args`: its exit code and stderr.
fn viewer(args: &[&str]) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(args)
        .output()
        .expect("run the viewer");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn bad_flags_are_refused_with_the_flag_the_value_and_the_range() {
    let cases: [(&[&str], &[&str]); 5] = [
        (&["--namespace", "a_b"], &["--namespace", "a_b"]),
        (&["--poll-ms", "5"], &["--poll-ms", "5", "[10, 1000]"]),
        (
            &["--linger-s", "4000"],
            &["--linger-s", "4000", "[0, 3600]"],
        ),
        (&["--port", "70000"], &["--port", "70000", "[0, 65535]"]),
        (
            &["--url-file", "/nonexistent/url"],
            &["--url-file", "/nonexistent/url", "No such file"],
        ),
    ];
    for (args, named) in cases {
        let (code, stderr) = viewer(args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert_eq!(
            stderr.trim().lines().count(),
            1,
            "{args:?}: one line: {stderr}"
        );
        for part in named {
            assert!(stderr.contains(part), "{args:?}: {part:?} in {stderr}");
        }
    }
}
