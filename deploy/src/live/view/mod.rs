//! `scentswarm view`: the swarm in a browser. Live, it is one more Zenoh
//! observer of a run (like `status` or a user's script) that serves a page on
//! `--http` and streams the world's frames to it; given a run directory, it
//! replays it on the same page, with a timeline. `scentswarm up` starts the
//! live view by default ([`serve_live`]).

pub mod bridge;
pub mod guard;
pub mod live;
pub mod page_sample;
pub mod replay;
pub mod server;

use anyhow::Context;
use clap::Args;
use scentswarm_net::query::open_asking;
use scentswarm_net::session::DEFAULT_ENDPOINT;
use scentswarm_protocol::keys::RunName;
use std::future::Future;
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `scentswarm view`: parsed here, and rendered ([`ViewArgs::to_args`]) for
/// whatever starts a viewer (the benches).
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ViewArgs {
    /// A run directory to replay (from sim, up, world or reproduce); without it,
    /// the live run --run.
    #[arg(conflicts_with_all = ["connect", "zenoh_config"])]
    pub rundir: Option<PathBuf>,
    /// The live run.
    #[arg(long, default_value = "demo")]
    pub run: RunName,
    /// The router to reach the run through.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    pub connect: String,
    /// A Zenoh client configuration (secure run: `observer.json5` to look,
    /// `operator.json5` to change faults too).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Where to serve the page, HOST:PORT (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub http: String,
    /// Offer no fault controls, whatever the credentials.
    #[arg(long)]
    pub read_only: bool,
    /// Also serve the live run to Foxglove or Lichtblick over the Foxglove
    /// WebSocket protocol, HOST:PORT (they connect to ws://HOST:PORT).
    #[arg(long, conflicts_with = "rundir")]
    pub foxglove: Option<String>,
    /// The page's token, or `none` (loopback only): random by default,
    /// printed in the address. An operator's view also gets a look-only token.
    #[arg(long, value_name = "TOKEN|none")]
    pub token: Option<String>,
    /// A name the page answers to besides IP addresses and localhost (its
    /// Host header); repeatable.
    #[arg(long, value_name = "NAME")]
    pub view_host: Vec<String>,
}

impl ViewArgs {
    /// A live view of `run` through `connect`, served on `http`.
    pub fn live(run: RunName, connect: String, http: String) -> Self {
        Self {
            rundir: None,
            run,
            connect,
            zenoh_config: None,
            http,
            read_only: false,
            foxglove: None,
            token: None,
            view_host: Vec::new(),
        }
    }

    /// The `scentswarm` arguments (`view` first) that parse back into these.
    pub fn to_args(&self) -> Vec<String> {
        let path = |p: &PathBuf| p.to_string_lossy().into_owned();
        let mut v = vec!["view".to_string()];
        if let Some(d) = &self.rundir {
            v.push(path(d));
        } else {
            v.extend(["--run".into(), self.run.to_string()]);
            v.extend(["--connect".into(), self.connect.clone()]);
        }
        if let Some(f) = &self.zenoh_config {
            v.extend(["--zenoh-config".into(), path(f)]);
        }
        v.extend(["--http".into(), self.http.clone()]);
        if self.read_only {
            v.push("--read-only".into());
        }
        if let Some(f) = &self.foxglove {
            v.extend(["--foxglove".into(), f.clone()]);
        }
        if let Some(t) = &self.token {
            v.extend(["--token".into(), t.clone()]);
        }
        for h in &self.view_host {
            v.extend(["--view-host".into(), h.clone()]);
        }
        v
    }
}

/// Binds the page's address; the error says which flag to change.
pub fn bind(addr: &str, flag: &str) -> anyhow::Result<std::net::TcpListener> {
    let sock: SocketAddr = addr.parse().map_err(|_| {
        anyhow::anyhow!("{flag} '{addr}': expected HOST:PORT, such as 127.0.0.1:8080")
    })?;
    let l = std::net::TcpListener::bind(sock).map_err(|e| match e.kind() {
        std::io::ErrorKind::AddrInUse => anyhow::anyhow!(
            "{flag} {sock}: the address is already in use (another viewer?); choose another with {flag}"
        ),
        _ => anyhow::anyhow!("{flag} {sock}: cannot listen there: {e}"),
    })?;
    l.set_nonblocking(true)?;
    Ok(l)
}

/// The page's address with `token`, for people.
pub fn url(l: &std::net::TcpListener, token: Option<&str>) -> String {
    match (l.local_addr(), token) {
        (Ok(a), Some(t)) => format!("http://{a}/?token={t}"),
        (Ok(a), None) => format!("http://{a}/"),
        (Err(_), _) => "(unknown address)".to_string(),
    }
}

/// The guard of a page served on `l`: its tokens from `flag` (`--view-token`
/// or `--token`: none, given or random; a look-only one too when the page
/// `may_change` faults) and the names it answers to. A page off loopback
/// must have a token.
pub fn guard_for(
    l: &std::net::TcpListener,
    flag: &str,
    token: Option<&str>,
    hosts: &[String],
    may_change: bool,
) -> anyhow::Result<Arc<guard::Guard>> {
    let addr = l.local_addr()?;
    let tokens =
        guard::Tokens::from_flag(token, may_change).map_err(|e| anyhow::anyhow!("{flag}: {e}"))?;
    if tokens.is_none() && !addr.ip().is_loopback() {
        anyhow::bail!(
            "{flag} none: a view on {addr}, off loopback, must have a token (leave {flag} out for a random one)"
        );
    }
    Ok(guard::Guard::new(tokens, addr.port(), hosts))
}

/// Whether a viewer with this client configuration may change faults: without
/// one (a plain run) or with the operator's credentials; `observer` and any
/// other user look only.
pub fn is_operator(config: Option<&Path>) -> anyhow::Result<bool> {
    let Some(path) = config else {
        return Ok(true);
    };
    let config = scentswarm_net::session::load_config(path)?;
    let user = config
        .get_json("transport/auth/usrpwd/user")
        .unwrap_or_default();
    Ok(user.trim_matches('"') == "operator")
}

/// The page's listener and the guard in front of it.
#[derive(Debug)]
pub struct Page {
    /// Where the page is served.
    pub listener: std::net::TcpListener,
    /// Who may use it.
    pub guard: Arc<guard::Guard>,
}

/// Where a live run is shown: the page, the Foxglove bridge, or both.
#[derive(Debug)]
pub struct Outlets {
    /// The page.
    pub page: Option<Page>,
    /// The Foxglove WebSocket server.
    pub foxglove: Option<Arc<bridge::Bridge>>,
}

/// Serves the live view of `run` over `session` until `shutdown`: the page
/// (fault controls if `operator`) and frames to the Foxglove bridge.
pub async fn serve_live(
    outlets: Outlets,
    session: zenoh::Session,
    run: RunName,
    operator: bool,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let hub = Arc::new(live::Hub::default());
    let _live = live::Live::start(&session, &run, Arc::clone(&hub), outlets.foxglove).await?;
    match outlets.page {
        Some(Page { listener, guard }) => {
            let source = server::Source::Live {
                session,
                run,
                hub,
                operator,
            };
            serve(listener, source, guard, shutdown).await
        }
        None => {
            shutdown.await;
            Ok(())
        }
    }
}

async fn serve(
    listener: std::net::TcpListener,
    source: server::Source,
    guard: Arc<guard::Guard>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let listener = tokio::net::TcpListener::from_std(listener)?;
    axum::serve(listener, server::router(source, guard))
        .with_graceful_shutdown(shutdown)
        .await
        .context("the viewer's HTTP server failed")
}

/// Runs `view`.
pub fn run(a: &ViewArgs) -> anyhow::Result<ExitCode> {
    scentswarm_net::logging::init("warn");
    let listener = bind(&a.http, "--http")?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    // The page's guard: `--token` and `--view-host`, with the right to change
    // faults or not.
    let guard = |l: &std::net::TcpListener, may_change| {
        guard_for(l, "--token", a.token.as_deref(), &a.view_host, may_change)
    };
    rt.block_on(async {
        match &a.rundir {
            Some(dir) => {
                let started = Instant::now();
                let replay = replay::Replay::load(dir)?;
                eprintln!(
                    "{} samples of {} vehicles loaded in {:.2} s",
                    replay.len(),
                    replay.scene.ids.len(),
                    started.elapsed().as_secs_f64()
                );
                let guard = guard(&listener, false)?;
                announce(&listener, &guard, &format!("replay of {}", dir.display()))?;
                let source = server::Source::Replay(Arc::new(replay));
                serve(listener, source, guard, scentswarm_net::shutdown_signal()).await?;
            }
            None => {
                let operator = !a.read_only && is_operator(a.zenoh_config.as_deref())?;
                let guard = guard(&listener, operator)?;
                let foxglove = match &a.foxglove {
                    Some(addr) => Some(bridge::Bridge::start(addr, "--foxglove").await?),
                    None => None,
                };
                let session = open_asking(
                    &a.connect,
                    a.zenoh_config.as_deref(),
                    Duration::from_secs(5),
                )
                .await?;
                announce(
                    &listener,
                    &guard,
                    &format!(
                        "run '{}' through {}{}",
                        a.run,
                        a.connect,
                        if operator { "" } else { ", view only" }
                    ),
                )?;
                if let (Some(b), Some(addr)) = (&foxglove, &a.foxglove) {
                    println!(
                        "foxglove: {} (open it in Foxglove or Lichtblick)",
                        b.url(addr)
                    );
                }
                let outlets = Outlets {
                    page: Some(Page { listener, guard }),
                    foxglove,
                };
                let served = serve_live(
                    outlets,
                    session.clone(),
                    a.run.clone(),
                    operator,
                    scentswarm_net::shutdown_signal(),
                )
                .await;
                let _ = session.close().await;
                served?;
            }
        }
        Ok(ExitCode::SUCCESS)
    })
}

/// Prints the page's address (stdout, so scripts can read it), and its
/// look-only one when it has both.
fn announce(l: &std::net::TcpListener, g: &guard::Guard, what: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "view: {} ({what}); Ctrl-C stops",
        url(l, g.tokens().main())
    )?;
    if let Some(look) = g.tokens().look_only() {
        writeln!(out, "view, look only: {}", url(l, Some(look)))?;
    }
    out.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(subcommand)]
        command: Command,
    }

    #[derive(clap::Subcommand)]
    enum Command {
        View(ViewArgs),
    }

    #[test]
    fn rendered_flags_parse_back_to_the_same_arguments() {
        let mut live = ViewArgs::live(
            "r".parse().expect("name"),
            "tcp/127.0.0.1:9".into(),
            "127.0.0.1:0".into(),
        );
        live.read_only = true;
        live.zenoh_config = Some("observer.json5".into());
        live.foxglove = Some("127.0.0.1:8765".into());
        let mut replay = ViewArgs::live(
            "demo".parse().expect("name"),
            DEFAULT_ENDPOINT.into(),
            "127.0.0.1:1".into(),
        );
        replay.rundir = Some("runs/x".into());
        for a in [live, replay] {
            let Command::View(back) =
                Cli::try_parse_from(std::iter::once("scentswarm".to_string()).chain(a.to_args()))
                    .unwrap_or_else(|e| panic!("{e}"))
                    .command;
            assert_eq!(back, a);
        }
    }
}
