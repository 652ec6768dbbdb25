//! The live viewer beside a real lockstep team: it serves the page and the new frames,
//! sees the episode end, exits on SIGTERM, and the team plays the same episode as it does
//! unwatched. Here, in the viewer's own crate, so that `cargo test` builds the `viewer`
//! binary it starts (`CARGO_BIN_EXE_viewer`).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use forage_lab::episode::{self, RobotConfig};
use forage_lab::launcher::wait_until;
use serde_json::Value;
use thinkalike::harness::{scenario_path, Team};
use world_server::scenario::ScenarioSpec;

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("thinkalike-viewer-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
    let viewer = Command::new(env!("CARGO_BIN_EXE_viewer"))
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
