//! The field view (`forage-lab view`) in a real headless browser: Debian's chromium,
//! installed here where it is missing. The page is loaded at a known tick through its
//! test hook (`?tick=N` seeks and writes what it drew into `#hook`), the robots' drawn
//! positions are read back and compared with the recording, and a screenshot is saved
//! (`target/tmp/view-test.png`).

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use forage_lab::episode::{self, EpisodeOptions, RobotConfig};
use forage_lab::launcher::wait_until;
use protocol::recording::{self, Frame};
use serde_json::Value;
use world_server::scenario::ScenarioSpec;

const CHROMIUM: &str = "/usr/bin/chromium";

/// Installs Debian's chromium if it is not there yet (the test set-up: CI machines start
/// without it).
fn ensure_chromium() {
    if Path::new(CHROMIUM).is_file() {
        return;
    }
    let install = || {
        Command::new("apt-get")
            .args(["install", "-y", "--no-install-recommends", "chromium"])
            .env("DEBIAN_FRONTEND", "noninteractive")
            .output()
    };
    let installed = install().is_ok_and(|o| o.status.success())
        || (Command::new("apt-get").arg("update").output().is_ok()
            && install().is_ok_and(|o| o.status.success()));
    assert!(
        installed && Path::new(CHROMIUM).is_file(),
        "the view test needs Debian's chromium at {CHROMIUM}; `apt-get install chromium` failed"
    );
}

/// Runs chromium headless on `url` with `args`, in its own process group, ended by pid
/// (the whole group) if it outlives `timeout`.
fn chromium(url: &str, args: &[&str], scratch: &Path, timeout: Duration) -> Output {
    let profile = scratch.join(format!("profile-{}", args.len()));
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--allow-file-access-from-files",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("start chromium");
    let pid = child.id() as i32;
    let stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || std::io::read_to_string(stdout).unwrap_or_default());
    let _ = wait_until(&mut child, Instant::now() + timeout).unwrap();
    // Chromium's helpers share its group: end them all, whatever happened.
    unsafe { libc::kill(-pid, libc::SIGKILL) };
    let status = child.wait().unwrap();
    let stdout = reader.join().unwrap();
    Output {
        status,
        stdout: stdout.into_bytes(),
        stderr: Vec::new(),
    }
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("thinkalike-view-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Each robot's position in the recorded sensation of `tick`, and whether it is alive.
fn recorded_robots(file: &Path, tick: u64) -> Vec<([f32; 2], bool)> {
    let (mut reader, _) = recording::open_file(file).unwrap();
    while let Some(frame) = reader.next_frame().unwrap() {
        if let Frame::Sensation(record) = frame {
            if record.stamp.tick == tick {
                return record
                    .robots
                    .iter()
                    .map(|r| (r.position, r.alive == 1))
                    .collect();
            }
        }
    }
    panic!("no sensation of tick {tick}");
}

#[test]
fn the_view_draws_the_recorded_robots_where_they_were_in_a_real_browser() {
    ensure_chromium();
    let dir = scratch("draws");
    let file = dir.join("episode.rec");
    let spec = ScenarioSpec::from_toml(include_str!("../scenarios/here.toml")).unwrap();
    let scenario = spec.build(3);
    let robots = RobotConfig::default();
    let options = EpisodeOptions {
        kill: Some((1, 150)),
        ..EpisodeOptions::default()
    };
    let header = episode::recording_header(&scenario, &robots, &options, Vec::new()).unwrap();
    let mut writer = recording::create_file(&file, &header).unwrap();
    episode::run_recorded(scenario, &robots, &options, &mut writer).unwrap();
    writer.flush().unwrap();
    drop(writer);

    let out = dir.join("view");
    let written = forage_lab::view::run(&file, &out).unwrap();
    assert!(written.brains_identical, "{written:?}");
    let page = std::fs::read_to_string(&written.page).unwrap();
    for remote in ["http://", "https://", "//cdn"] {
        assert!(
            !page.contains(&format!("src=\"{remote}")),
            "offline: no {remote} script"
        );
    }
    assert!(
        std::fs::metadata(&written.paths).unwrap().len() > 10_000,
        "a paths plot"
    );

    let tick = 400;
    let url = format!("file://{}?tick={tick}", written.page.display());
    let dom = chromium(
        &url,
        &["--dump-dom", "--virtual-time-budget=5000"],
        &dir,
        Duration::from_secs(120),
    );
    let dom = String::from_utf8_lossy(&dom.stdout);
    let hook = dom
        .split("<pre id=\"hook\">")
        .nth(1)
        .and_then(|rest| rest.split("</pre>").next())
        .unwrap_or_else(|| panic!("no test hook in the page chromium rendered: {dom:.2000}"));
    let hook: Value = serde_json::from_str(hook).unwrap_or_else(|e| panic!("{e}: {hook}"));
    assert_eq!(hook["tick"], tick, "{hook}");
    let drawn = hook["robots"].as_array().unwrap();
    let recorded = recorded_robots(&file, tick);
    assert_eq!(drawn.len(), recorded.len(), "{hook}");
    for (robot, (position, alive)) in recorded.iter().enumerate() {
        let at = &drawn[robot];
        let (x, y) = (at["x"].as_f64().unwrap(), at["y"].as_f64().unwrap());
        // Drawn to the pixel: a few centimetres at this scale.
        let error =
            ((x - f64::from(position[0])).powi(2) + (y - f64::from(position[1])).powi(2)).sqrt();
        assert!(
            error < 0.05,
            "robot {robot} drawn at ({x}, {y}), recorded at {position:?}"
        );
        assert_eq!(at["alive"].as_bool(), Some(*alive), "robot {robot}: {hook}");
    }
    assert_eq!(drawn[1]["alive"], false, "robot 1 was killed at tick 150");

    // Kept, for people to look at: target/tmp/view-test.png.
    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-test.png");
    let shot_arg = format!("--screenshot={}", shot.display());
    chromium(
        &url,
        &[
            &shot_arg,
            "--window-size=1100,980",
            "--virtual-time-budget=5000",
        ],
        &dir,
        Duration::from_secs(120),
    );
    let png = std::fs::read(&shot).expect("a screenshot");
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
