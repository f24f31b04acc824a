//! Zenoh client configuration: where to connect, how to wait for the router and
//! retry after losing it, and a checked `ZENOH_RUNTIME` (Zenoh panics on a bad one).

use anyhow::{Context, bail};
use serde::Deserialize;
use std::path::PathBuf;
use std::time::Duration;

/// Where the embedded router of the world listens by default.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// The thread budget an agent runs with when launched by `scentswarm up`: one
/// worker for everything (measured here: 3 threads instead of 7–9, no loss of speed).
pub const LEAN_ZENOH_RUNTIME: &str = "(app:(worker_threads:1,max_blocking_threads:1),acc:(handover:app),tx:(handover:app),rx:(handover:app),net:(handover:app))";

/// How to reach the Zenoh network as a client.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientOptions {
    /// Routers to connect to (default: the world's embedded router on loopback).
    pub connect: Vec<String>,
    /// A Zenoh JSON5 configuration file, applied first.
    pub config_file: Option<PathBuf>,
    /// How long to wait for a router at start: `None` waits for ever.
    pub open_timeout: Option<Duration>,
}

impl Default for ClientOptions {
    fn default() -> Self {
        Self {
            connect: vec![DEFAULT_ENDPOINT.to_string()],
            config_file: None,
            open_timeout: None,
        }
    }
}

fn insert(config: &mut zenoh::Config, key: &str, json5: &str) -> anyhow::Result<()> {
    config
        .insert_json5(key, json5)
        .map_err(|e| anyhow::anyhow!("Zenoh configuration {key} = {json5}: {e}"))
}

/// Refuses a configuration file that holds a password other users can read.
pub fn check_private(path: &std::path::Path) -> anyhow::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the Zenoh configuration {}", path.display()))?;
    if text.contains("password") {
        let mode = std::fs::metadata(path)
            .with_context(|| format!("cannot read {}", path.display()))?
            .permissions()
            .mode();
        if mode & 0o077 != 0 {
            bail!(
                "{} holds a password but other users may read it (mode {:o}): chmod 600 it",
                path.display(),
                mode & 0o777
            );
        }
    }
    Ok(())
}

/// Loads a Zenoh configuration file, with a sentence that names it on failure.
pub fn load_config(path: &std::path::Path) -> anyhow::Result<zenoh::Config> {
    check_private(path)?;
    zenoh::Config::from_file(path)
        .map_err(|e| anyhow::anyhow!("{}: not a usable Zenoh configuration: {e}", path.display()))
}

/// The log filter of every process: `RUST_LOG` if set, else `default` (where
/// Zenoh's connection attempts are not logged: a failure to connect is reported
/// once, as an error). Zenoh's session logs warnings only, whatever `RUST_LOG`
/// says, because at debug level it prints its whole configuration, passwords
/// included.
pub fn log_filter(default: &str) -> tracing_subscriber::EnvFilter {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            "{default},zenoh::net::runtime::orchestrator=error"
        ))
    });
    match "zenoh::api::session=warn".parse() {
        Ok(d) => filter.add_directive(d),
        Err(_) => filter,
    }
}

/// The client configuration for these options.
pub fn client_config(o: &ClientOptions) -> anyhow::Result<zenoh::Config> {
    let mut config = match &o.config_file {
        Some(path) => load_config(path)?,
        None => zenoh::Config::default(),
    };
    if o.config_file.is_none() {
        insert(&mut config, "mode", "\"client\"")?;
        insert(&mut config, "scouting/multicast/enabled", "false")?;
        // Reconnect quickly after losing the router (ZENOH-NOTES: insert as one object).
        insert(
            &mut config,
            "connect/retry",
            "{period_init_ms: 500, period_max_ms: 1000, period_increase_factor: 2}",
        )?;
    }
    if !o.connect.is_empty() {
        let list = serde_json::to_string(&o.connect).context("endpoint list")?;
        insert(&mut config, "connect/endpoints", &list)?;
    }
    let timeout = o
        .open_timeout
        .map_or(-1, |d| i64::try_from(d.as_millis()).unwrap_or(i64::MAX));
    insert(&mut config, "connect/timeout_ms", &timeout.to_string())?;
    Ok(config)
}

/// A Zenoh error as a sentence: without the source location Zenoh appends.
pub fn zenoh_error_text(e: &dyn std::fmt::Display) -> String {
    let text = e.to_string();
    match text.rfind(" at /") {
        Some(i)
            if text
                .trim_end_matches('.')
                .ends_with(|c: char| c.is_ascii_digit()) =>
        {
            text[..i].trim_end().to_string()
        }
        _ => text,
    }
}

/// Opens a client session, with a sentence that says what failed.
pub async fn open_client(o: &ClientOptions) -> anyhow::Result<zenoh::Session> {
    let config = client_config(o)?;
    zenoh::open(config).await.map_err(|e| {
        let within = o
            .open_timeout
            .map_or(String::new(), |d| format!(" within {} s", d.as_secs_f64()));
        anyhow::anyhow!(
            "cannot reach a Zenoh router at {}{within} (is it running, and does it accept these credentials?): {}",
            o.connect.join(", "),
            zenoh_error_text(&e)
        )
    })
}

/// Resolves at the first SIGINT or SIGTERM: what every process of the swarm stops on.
pub async fn shutdown_signal() {
    use tokio::signal::unix::{SignalKind, signal};
    match (
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
    ) {
        (Ok(mut term), Ok(mut int)) => {
            tokio::select! {
                _ = term.recv() => {}
                _ = int.recv() => {}
            }
        }
        // Without signal handlers there is nothing to wait for: run to the end.
        _ => std::future::pending().await,
    }
}

/// One Zenoh runtime's parameters, as zenoh-runtime reads them.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // read only to validate
struct RuntimeParam {
    worker_threads: Option<usize>,
    max_blocking_threads: Option<usize>,
    handover: Option<RuntimeName>,
}

#[derive(Debug, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
enum RuntimeName {
    App,
    Acc,
    Tx,
    Rx,
    Net,
}

/// The runtimes zenoh-runtime knows, each optional.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuntimePool {
    app: Option<RuntimeParam>,
    acc: Option<RuntimeParam>,
    tx: Option<RuntimeParam>,
    rx: Option<RuntimeParam>,
    net: Option<RuntimeParam>,
}

/// Checks a `ZENOH_RUNTIME` value against the schema zenoh-runtime parses, so a
/// bad value is one clear error at start instead of a panic at first use.
pub fn check_zenoh_runtime(value: &str) -> anyhow::Result<()> {
    // zenoh-runtime parses with RON's implicit_some extension: do the same.
    let pool: RuntimePool = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(value)
        .map_err(|e| anyhow::anyhow!("ZENOH_RUNTIME is not valid: {e}"))?;
    let named = [
        ("app", &pool.app),
        ("acc", &pool.acc),
        ("tx", &pool.tx),
        ("rx", &pool.rx),
        ("net", &pool.net),
    ];
    for (name, p) in named {
        if let Some(p) = p
            && (p.worker_threads == Some(0) || p.max_blocking_threads == Some(0))
        {
            bail!("ZENOH_RUNTIME: {name} needs at least one thread");
        }
    }
    Ok(())
}

/// Checks the `ZENOH_RUNTIME` of this process's environment, if set.
pub fn check_zenoh_runtime_env() -> anyhow::Result<()> {
    match std::env::var("ZENOH_RUNTIME") {
        Ok(v) => check_zenoh_runtime(&v),
        Err(std::env::VarError::NotPresent) => Ok(()),
        Err(e) => bail!("ZENOH_RUNTIME: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lean_runtime_is_valid_and_bad_ones_are_not() {
        check_zenoh_runtime(LEAN_ZENOH_RUNTIME).expect("the launcher's value is valid");
        check_zenoh_runtime("(rx:(handover:app),app:(worker_threads:2))")
            .expect("the zenoh docs' form");
        for bad in [
            "(",
            "(app:(worker_threads:0))",
            "(app:(workers:1))",
            "(foo:(worker_threads:1))",
            "42",
            "(rx:(handover:gpu))",
        ] {
            assert!(check_zenoh_runtime(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn bad_endpoints_are_named() {
        let o = ClientOptions {
            connect: vec!["nonsense".into()],
            ..ClientOptions::default()
        };
        let e = client_config(&o).expect_err("not an endpoint");
        assert!(e.to_string().contains("connect/endpoints"), "{e}");
    }
}
