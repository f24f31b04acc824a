//! The world's Zenoh session: by default an embedded router on loopback (so one
//! machine needs nothing else), optionally serving Zenoh's REST plugin; or a
//! client of outside routers.

use crate::session::{
    ClientOptions, DEFAULT_ENDPOINT, client_config, insert, load_config, open_client,
    reconnect_retry,
};
use anyhow::{Context, bail};
use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use zenoh::internal::plugins::PluginsManager;
use zenoh::internal::runtime::RuntimeBuilder;

/// How the world joins the Zenoh network.
#[derive(Debug, Clone, PartialEq)]
pub enum Network {
    /// Be the router, listening on these endpoints, with the REST plugin on `rest` if given.
    Embedded {
        /// Endpoints to listen on (default `tcp/127.0.0.1:7447`).
        listen: Vec<String>,
        /// Where the REST plugin's HTTP server listens.
        rest: Option<SocketAddr>,
        /// A Zenoh JSON5 configuration applied first.
        config_file: Option<PathBuf>,
        /// The Zenoh client configuration of the world's own session (its
        /// credentials in a secure run).
        session_config: Option<PathBuf>,
    },
    /// Be a client of these routers.
    Client(ClientOptions),
}

/// Fails with one sentence if a TCP address is already taken.
fn check_free(addr: &str, what: &str) -> anyhow::Result<()> {
    match TcpListener::bind(addr) {
        Ok(l) => {
            drop(l);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => {
            bail!(
                "{what} {addr} is already in use (another world or router running?); choose another with --listen or --rest"
            )
        }
        Err(e) => bail!("{what} {addr} cannot be opened: {e}"),
    }
}

/// Waits up to 5 s for something to accept TCP connections on `addr`.
async fn wait_listening(addr: SocketAddr) -> anyhow::Result<()> {
    let deadline = tokio::time::Instant::now() + std::time::Duration::from_secs(5);
    loop {
        match tokio::net::TcpStream::connect(addr).await {
            Ok(_) => return Ok(()),
            Err(e) if tokio::time::Instant::now() >= deadline => return Err(e.into()),
            Err(_) => tokio::time::sleep(std::time::Duration::from_millis(50)).await,
        }
    }
}

/// Sessions the router admits (Zenoh's default is 1 000).
pub const MAX_SESSIONS: usize = 65_536;
/// Sessions the router lets open at once (Zenoh's default is 100): `up` starts
/// every agent at the same moment.
pub const ACCEPT_PENDING: usize = 4_096;

/// The router's configuration: listening on `listen`, linked to the routers at
/// `connect` (re-linked after a link is lost, as a client reconnects).
pub fn router_config(
    listen: &[String],
    connect: &[String],
    rest: Option<SocketAddr>,
    config_file: Option<&PathBuf>,
) -> anyhow::Result<zenoh::Config> {
    let mut config = match config_file {
        Some(p) => load_config(p)?,
        None => zenoh::Config::default(),
    };
    insert(&mut config, "mode", "\"router\"")?;
    // Zenoh admits 1 000 sessions and 100 half-open ones by default; a swarm of
    // 1 000 agents, the world's own session and users' tools go past that, and
    // the router closes the last to come ("reason INVALID" in their logs). Raised
    // unless the configuration file chose its own values.
    for (key, zenoh_default, ours) in [
        ("transport/unicast/max_sessions", 1_000, MAX_SESSIONS),
        ("transport/unicast/accept_pending", 100, ACCEPT_PENDING),
    ] {
        if config
            .get_json(key)
            .is_ok_and(|v| v.trim() == zenoh_default.to_string())
        {
            insert(&mut config, key, &ours.to_string())?;
        }
    }
    if config_file.is_none() {
        insert(&mut config, "scouting/multicast/enabled", "false")?;
    }
    if !listen.is_empty() {
        insert(
            &mut config,
            "listen/endpoints",
            &serde_json::to_string(listen).context("endpoints")?,
        )?;
    }
    if !connect.is_empty() {
        insert(
            &mut config,
            "connect/endpoints",
            &serde_json::to_string(connect).context("endpoints")?,
        )?;
        if config_file.is_none() {
            insert(&mut config, "connect/retry", &reconnect_retry().to_string())?;
        }
    }
    if let Some(addr) = rest {
        if config
            .get_json("access_control/enabled")
            .is_ok_and(|v| v.trim() == "true")
        {
            bail!(
                "Zenoh's REST plugin has no authentication: it cannot be served by a router with access control (drop --rest)"
            );
        }
        insert(
            &mut config,
            "plugins/rest/http_port",
            &format!("\"{addr}\""),
        )?;
    }
    Ok(config)
}

/// A router running in this process; it stops when dropped.
pub struct EmbeddedRouter {
    runtime: zenoh::internal::runtime::Runtime,
}

impl std::fmt::Debug for EmbeddedRouter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("EmbeddedRouter")
    }
}

impl EmbeddedRouter {
    /// Closes the router.
    pub async fn close(self) {
        let _ = self.runtime.close().await;
    }
}

/// Starts a router in this process, listening on `listen` and linked to the
/// routers at `connect`, with the REST plugin on `rest` if given. No session of ours lives in it: a session inside a router
/// receives every client's link events, and in Zenoh 1.10 its admin callback can
/// deadlock the router when hundreds of clients connect at once.
pub async fn start_router(
    listen: &[String],
    connect: &[String],
    rest: Option<SocketAddr>,
    config_file: Option<&PathBuf>,
) -> anyhow::Result<EmbeddedRouter> {
    for ep in listen {
        if let Some(addr) = ep.strip_prefix("tcp/") {
            check_free(addr, "Zenoh endpoint")?;
        }
    }
    if let Some(addr) = rest {
        check_free(&addr.to_string(), "REST address")?;
    }
    let config = router_config(listen, connect, rest, config_file)?;
    crate::runtime::raise_open_file_limit();
    let mut plugins = PluginsManager::static_plugins_only();
    if rest.is_some() {
        // Not `required`: Zenoh panics when a required plugin fails. We check below.
        plugins.declare_static_plugin::<zenoh_plugin_rest::RestPlugin, &str>("rest", false);
    }
    let mut runtime = RuntimeBuilder::new(config)
        .plugins_manager(plugins)
        .build()
        .await
        .map_err(|e| anyhow::anyhow!("cannot build the embedded Zenoh router: {e}"))?;
    runtime.start().await.map_err(|e| {
        anyhow::anyhow!(
            "cannot start the embedded Zenoh router on {}: {e}",
            listen.join(", ")
        )
    })?;
    if let Some(addr) = rest {
        wait_listening(addr)
            .await
            .with_context(|| format!("the REST plugin did not start on {addr}"))?;
    }
    Ok(EmbeddedRouter { runtime })
}

/// The world's session, and the router it runs if it is the router.
#[derive(Debug)]
pub struct WorldSession {
    /// The session the world publishes and subscribes on.
    pub session: zenoh::Session,
    /// The embedded router, if any.
    pub router: Option<EmbeddedRouter>,
}

impl WorldSession {
    /// Closes the session, then the router.
    pub async fn close(self) {
        let _ = self.session.close().await;
        if let Some(r) = self.router {
            r.close().await;
        }
    }
}

/// Opens the world's session: as a client of outside routers, or of a router it
/// starts in this process (on loopback, like any other client).
pub async fn open(network: &Network) -> anyhow::Result<WorldSession> {
    match network {
        Network::Client(o) => Ok(WorldSession {
            session: open_client(o).await?,
            router: None,
        }),
        Network::Embedded {
            listen,
            rest,
            config_file,
            session_config,
        } => {
            let router = start_router(listen, &[], *rest, config_file.as_ref()).await?;
            let first = listen
                .first()
                .cloned()
                .unwrap_or_else(|| DEFAULT_ENDPOINT.to_string());
            let local = first
                .replace("0.0.0.0", "127.0.0.1")
                .replace("[::]", "[::1]");
            let o = ClientOptions {
                connect: vec![local],
                config_file: session_config.clone(),
                open_timeout: Some(std::time::Duration::from_secs(5)),
            };
            let session = match zenoh::open(client_config(&o)?).await {
                Ok(s) => s,
                Err(e) => {
                    router.close().await;
                    bail!(
                        "cannot open a session on the embedded router at {}: {e}",
                        o.connect.join(", ")
                    );
                }
            };
            Ok(WorldSession {
                session,
                router: Some(router),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_router_admits_a_thousand_agents_unless_its_file_says_otherwise() {
        let c = router_config(&[], &[], None, None).expect("config");
        let get = |c: &zenoh::Config, k: &str| c.get_json(k).expect(k).trim().to_string();
        assert_eq!(
            get(&c, "transport/unicast/max_sessions"),
            MAX_SESSIONS.to_string()
        );
        assert_eq!(
            get(&c, "transport/unicast/accept_pending"),
            ACCEPT_PENDING.to_string()
        );
        let dir = tempfile::tempdir().expect("tmp");
        let file = dir.path().join("zenoh.json5");
        std::fs::write(&file, "{ transport: { unicast: { max_sessions: 50 } } }").expect("write");
        let c = router_config(&[], &[], None, Some(&file)).expect("config");
        assert_eq!(get(&c, "transport/unicast/max_sessions"), "50");
        assert_eq!(
            get(&c, "transport/unicast/accept_pending"),
            ACCEPT_PENDING.to_string()
        );
    }
}
