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

/// A GET on the viewer at `url` (`http://127.0.0.1:PORT/`) for `path`: the body.
fn get(url: &str, path: &str) -> String {
    use std::io::{Read, Write};
    let address = url.trim_start_matches("http://").trim_end_matches('/');
    let mut stream = std::net::TcpStream::connect(address).expect("the viewer listens");
    stream
        .set_read_timeout(Some(Duration::from_secs(60)))
        .unwrap();
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut response = String::new();
    stream.read_to_string(&mut response).unwrap();
    let (head, body) = response.split_once("\r\n\r\n").expect("an HTTP response");
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    body.to_owned()
}

/// The viewer process, ended by pid if the test fails before it exits.
struct Viewer(std::process::Child);

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_live_view_serves_the_page_and_new_frames_without_changing_the_episode() {
    use thinkalike::harness::{binaries, scenario_path, Team};
    let dir = scratch("live");
    let url_file = dir.join("url");
    let scenario = scenario_path("here.toml");
    let world = [
        "--scenario",
        scenario.to_str().unwrap(),
        "--seed",
        "3",
        "--expect-robots",
        "3",
    ];
    let mut team = Team::start("live-view", &world, &[]);
    let viewer = Command::new(binaries().world_server.with_file_name("viewer"))
        .args(["--namespace", &team.namespace])
        .arg("--url-file")
        .arg(&url_file)
        .stdout(Stdio::null())
        .spawn()
        .expect("start the viewer");
    let mut viewer = Viewer(viewer);
    let deadline = Instant::now() + Duration::from_secs(60);
    while !url_file.is_file()
        || std::fs::read_to_string(&url_file)
            .unwrap()
            .trim()
            .is_empty()
    {
        assert!(Instant::now() < deadline, "the viewer printed no URL");
        std::thread::sleep(Duration::from_millis(20));
    }
    let url = std::fs::read_to_string(&url_file)
        .unwrap()
        .trim()
        .to_owned();
    for robot in 0..3 {
        team.start_robot(robot, &[]);
    }
    let (status, summary) = team.wait_summary();
    assert!(status.success(), "{summary:#}");
    // The viewer goes on serving the finished episode until it is told to stop.
    let page = get(&url, "/");
    assert!(page.contains("\"live\":true"), "the live page: {page:.300}");
    // The viewer looks every 50 ms: it sees the end soon after the world does.
    let deadline = Instant::now() + Duration::from_secs(60);
    let frames = loop {
        let frames: Value = serde_json::from_str(&get(&url, "/frames?from=0")).unwrap();
        if frames["status"] == "completed" {
            break frames;
        }
        assert!(
            Instant::now() < deadline,
            "the viewer never saw the end: {frames:.300}"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let ticks = frames["ticks"].as_array().unwrap();
    assert!(!ticks.is_empty(), "{frames}");
    assert!(
        ticks.windows(2).all(|w| w[0].as_u64() < w[1].as_u64()),
        "in order"
    );
    let later: Value =
        serde_json::from_str(&get(&url, &format!("/frames?from={}", ticks.len()))).unwrap();
    assert_eq!(
        later["ticks"].as_array().map(Vec::len),
        Some(0),
        "nothing after the end"
    );
    unsafe { libc::kill(viewer.0.id() as i32, libc::SIGTERM) };
    let exit = wait_until(&mut viewer.0, Instant::now() + Duration::from_secs(60))
        .unwrap()
        .expect("the viewer exits on SIGTERM");
    assert!(exit.success(), "{exit:?}");
    // Watched or not, the same episode: the in-process run of the scenario and seed.
    let spec = ScenarioSpec::from_file(&scenario_path("here.toml")).unwrap();
    let alone = episode::run(spec.build(3), &RobotConfig::default()).unwrap();
    assert_eq!(
        summary["state_digest"], alone.summary.state_digest,
        "{summary:#}"
    );
    assert_eq!(summary["ticks"], alone.summary.ticks);
    team.wait_all_robots();
    let leftovers = team.shutdown();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
