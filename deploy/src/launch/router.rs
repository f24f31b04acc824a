//! `scentswarm router`: a Zenoh router on its own, for runs where the world joins
//! with `--connect` (several machines, or to restart the router mid-run). Unlike
//! the `zenohd` on crates.io it can serve Zenoh's REST plugin.

use clap::Args;
use scentswarm_net::router;
use scentswarm_net::session::DEFAULT_ENDPOINT;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

/// `scentswarm router`.
#[derive(Debug, Args)]
pub struct RouterArgs {
    /// Endpoints to listen on.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    pub listen: Vec<String>,
    /// Routers to link to (other machines' routers: a mesh), repeatable.
    #[arg(long)]
    pub connect: Vec<String>,
    /// Serve Zenoh's REST API here, e.g. 127.0.0.1:8000.
    #[arg(long)]
    pub rest: Option<SocketAddr>,
    /// A Zenoh JSON5 configuration file (see deploy/router.json5).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
}

/// Runs the router until SIGINT or SIGTERM.
pub fn run(a: &RouterArgs) -> anyhow::Result<ExitCode> {
    scentswarm_net::runtime::check_zenoh_runtime_env()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let r =
            router::start_router(&a.listen, &a.connect, a.rest, a.zenoh_config.as_ref()).await?;
        eprintln!(
            "router listening on {}{}",
            a.listen.join(", "),
            a.rest
                .map_or(String::new(), |r| format!(", REST on http://{r}"))
        );
        scentswarm_net::shutdown_signal().await;
        r.close().await;
        Ok(ExitCode::SUCCESS)
    })
}
