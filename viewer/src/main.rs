//! viewer: the live field view of a running team, served on 127.0.0.1.
//!
//! A read-only watcher (`protocol::ipc::watch`) subscribes to the world's sensation and
//! the team channel: it never publishes, nobody waits for it, and a viewer that falls
//! behind only misses samples (both services overwrite a slow subscriber's oldest). It
//! looks every `--poll-ms` on its own thread and feeds [`live::Live`]; an axum server
//! on tokio serves the page `forage-lab view` writes (`/`), with the frames so far
//! inlined, and the frames after N as JSON (`/frames?from=N`), which the page polls.
//! `team.sh N --view` starts it and prints its URL.
//!
//! It runs until SIGINT or SIGTERM (the page keeps what it received), or with
//! `--exit-when-over` once the episode is over and a last look was served. Exit codes:
//! 0, 2 on bad input, 5 when iceoryx2 or the listener fails.

mod live;

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, RwLock};
use std::time::Duration;

use axum::extract::{Query, State};
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use clap::Parser;
use protocol::bounds::within;
use protocol::ipc::watch::Watcher;
use protocol::Namespace;

use live::Live;

#[derive(Debug, Parser)]
#[command(
    version,
    about = "The live field view of a running thinkalike team, on 127.0.0.1"
)]
struct Cli {
    /// The team's namespace (default: $THINKALIKE_NAMESPACE, else "thinkalike").
    #[arg(long)]
    namespace: Option<String>,
    /// The port on 127.0.0.1 (0: any free port; the URL is printed).
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// Also write the URL to this file (for launch scripts).
    #[arg(long)]
    url_file: Option<PathBuf>,
    /// How often to look at the team, ms.
    #[arg(long, default_value_t = 50)]
    poll_ms: u64,
    /// Exit once the episode is over (after serving for `--linger-s` more).
    #[arg(long)]
    exit_when_over: bool,
    /// With --exit-when-over: how long to go on serving the finished episode, s.
    #[arg(long, default_value_t = 2)]
    linger_s: u64,
}

/// `--poll-ms`.
const POLL_MS: std::ops::RangeInclusive<u64> = 10..=1000;
/// `--linger-s`.
const LINGER_S: std::ops::RangeInclusive<u64> = 0..=3600;

fn flag_range(flag: &str) -> Option<String> {
    use telemetry::range_text;
    match flag {
        "--poll-ms" => Some(range_text(&POLL_MS)),
        "--linger-s" => Some(range_text(&LINGER_S)),
        "--port" => Some(range_text(&(0..=u16::MAX))),
        _ => None,
    }
}

fn fail(code: u8, message: &str) -> ExitCode {
    let _ = writeln!(std::io::stderr(), "viewer: {message}");
    ExitCode::from(code)
}

type Shared = Arc<RwLock<Live>>;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => return fail(2, &telemetry::one_line_with_range(&e, flag_range)),
    };
    telemetry::init("info,iceoryx2=warn");
    end_with_parent();
    let checked = (|| -> Result<_, String> {
        let bounded = |e: protocol::bounds::OutOfRange| e.to_string();
        let poll = within("--poll-ms", cli.poll_ms, POLL_MS).map_err(bounded)?;
        let linger = within("--linger-s", cli.linger_s, LINGER_S).map_err(bounded)?;
        let namespace = Namespace::resolve(cli.namespace.as_deref())
            .map_err(|e| format!("--namespace: {e}"))?;
        if let Some(path) = &cli.url_file {
            std::fs::write(path, "").map_err(|e| format!("--url-file {}: {e}", path.display()))?;
        }
        Ok((
            Duration::from_millis(poll),
            Duration::from_secs(linger),
            namespace,
        ))
    })();
    let (poll, linger, namespace) = match checked {
        Ok(checked) => checked,
        Err(message) => return fail(2, &message),
    };
    let live: Shared = Arc::new(RwLock::new(Live::new(namespace.as_str())));
    let stop = Arc::new(AtomicBool::new(false));
    // iceoryx2's ports stay on the thread that made them: the watcher's own.
    let (opened, watcher_up) = std::sync::mpsc::channel();
    let watching = {
        let (live, stop, namespace) = (live.clone(), stop.clone(), namespace.clone());
        std::thread::spawn(move || {
            let watcher =
                Watcher::new(&namespace, "viewer").and_then(|w| w.hearing_team(&namespace));
            match watcher {
                Ok(watcher) => {
                    let _ = opened.send(Ok(()));
                    watch(watcher, &live, &stop, poll)
                }
                Err(e) => {
                    let _ = opened.send(Err(e.to_string()));
                    Ok(())
                }
            }
        })
    };
    match watcher_up.recv() {
        Ok(Ok(())) => {}
        Ok(Err(message)) => return fail(5, &message),
        Err(_) => return fail(5, "the watcher ended before it opened"),
    }
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(e) => return fail(5, &format!("cannot start the runtime: {e}")),
    };
    let served = runtime.block_on(serve(&cli, live, stop.clone(), linger));
    stop.store(true, Ordering::Relaxed);
    let watched = watching
        .join()
        .unwrap_or_else(|_| Err("the watcher panicked".into()));
    // Its node is gone: if it was the namespace's last, nothing of the namespace stays.
    if let Err(e) = protocol::ipc::remove_namespace_files_if_unused(&namespace) {
        tracing::warn!("removing the namespace's files: {e}");
    }
    match served.and(watched) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => fail(5, &message),
    }
}

/// Asks the kernel for a SIGTERM when the process that started this one ends (team.sh
/// killed outright): a viewer nobody waits for must not outlive its team.
fn end_with_parent() {
    // SAFETY: plain syscalls with no pointers.
    let parent = unsafe { libc::getppid() };
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) };
    if unsafe { libc::getppid() } != parent {
        // The parent ended before the request took: end now.
        unsafe { libc::raise(libc::SIGTERM) };
    }
}

/// Looks at the team every `poll` until told to stop.
fn watch(watcher: Watcher, live: &Shared, stop: &AtomicBool, poll: Duration) -> Result<(), String> {
    while !stop.load(Ordering::Relaxed) {
        let sensation = watcher.newest().map_err(|e| e.to_string())?;
        let messages = watcher.team_messages().map_err(|e| e.to_string())?;
        if sensation.is_some() || !messages.is_empty() {
            let mut live = live
                .write()
                .unwrap_or_else(|poisoned| poisoned.into_inner());
            if let Some(sensation) = &sensation {
                if protocol::validate::validate_sensation(sensation).is_ok() {
                    live.see(sensation);
                }
            }
            for message in messages.iter().flatten() {
                live.hear(message);
            }
        }
        std::thread::sleep(poll);
    }
    Ok(())
}

async fn serve(
    cli: &Cli,
    live: Shared,
    stop: Arc<AtomicBool>,
    linger: Duration,
) -> Result<(), String> {
    let address = SocketAddr::from(([127, 0, 0, 1], cli.port));
    let listener = tokio::net::TcpListener::bind(address)
        .await
        .map_err(|e| format!("--port {}: cannot listen on {address}: {e}", cli.port))?;
    let bound = listener.local_addr().map_err(|e| e.to_string())?;
    let url = format!("http://{bound}/");
    println!("{url}");
    if let Some(path) = &cli.url_file {
        std::fs::write(path, format!("{url}\n"))
            .map_err(|e| format!("--url-file {}: {e}", path.display()))?;
    }
    tracing::info!("serving the live view at {url}");
    let app = Router::new()
        .route("/", get(page))
        .route("/frames", get(frames))
        .with_state(live.clone());
    let exit_when_over = cli.exit_when_over;
    let shutdown = async move {
        let over = async {
            loop {
                tokio::time::sleep(Duration::from_millis(200)).await;
                let over = live.read().map(|l| l.over()).unwrap_or(true);
                if exit_when_over && over {
                    tokio::time::sleep(linger).await;
                    return;
                }
            }
        };
        tokio::select! {
            () = termination() => {}
            () = over => {}
        }
        stop.store(true, Ordering::Relaxed);
    };
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown)
        .await
        .map_err(|e| format!("serving {url}: {e}"))
}

/// SIGINT or SIGTERM.
async fn termination() {
    use tokio::signal::unix::{signal, SignalKind};
    match (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) {
        (Ok(mut interrupt), Ok(mut terminate)) => {
            tokio::select! {
                _ = interrupt.recv() => {}
                _ = terminate.recv() => {}
            }
        }
        _ => std::future::pending().await,
    }
}

/// The page, with every frame so far; a waiting page until the world has published.
async fn page(State(live): State<Shared>) -> Response {
    let live = live.read().unwrap_or_else(|poisoned| poisoned.into_inner());
    if !live.has_frames() {
        let waiting = "<!DOCTYPE html><meta http-equiv=\"refresh\" content=\"1\">\
                       <title>thinkalike — waiting</title><p>Waiting for the world's first sensation…</p>";
        return Html(waiting).into_response();
    }
    match forage_lab::view::page(&live.timeline) {
        Ok(html) => Html(html).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e).into_response(),
    }
}

#[derive(serde::Deserialize)]
struct From {
    #[serde(default)]
    from: usize,
    #[serde(default)]
    events: usize,
}

/// The frames from `?from=N` on and the events from `&events=M` on, as JSON.
async fn frames(State(live): State<Shared>, Query(query): Query<From>) -> Response {
    let live = live.read().unwrap_or_else(|poisoned| poisoned.into_inner());
    match serde_json::to_string(&live.timeline.frames_since(query.from, query.events)) {
        Ok(json) => ([(header::CONTENT_TYPE, "application/json")], json).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}
