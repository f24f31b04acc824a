//! Zenoh client sessions: where to connect, how long to wait for the router,
//! how to retry after losing it, and configuration files that hold credentials.

use anyhow::{Context, bail};
use std::path::PathBuf;
use std::time::Duration;

/// Where the embedded router of the world listens by default.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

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

/// Sets one key of a Zenoh configuration, with an error that names it.
pub(crate) fn insert(config: &mut zenoh::Config, key: &str, json5: &str) -> anyhow::Result<()> {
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

/// Writes `text` to `path` readable and writable by the owner only, whatever
/// the file's mode was before.
pub fn write_private(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    f.set_permissions(std::fs::Permissions::from_mode(0o600))
        .with_context(|| format!("cannot make {} private", path.display()))?;
    f.write_all(text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// How a session or router relinks after losing a link: after 0.5 s, then
/// every second. ZENOH-NOTES: give `connect/retry` as one object.
pub fn reconnect_retry() -> serde_json::Value {
    serde_json::json!({"period_init_ms": 500, "period_max_ms": 1000, "period_increase_factor": 2})
}

/// A client configuration that presents `user`'s credentials to the routers
/// at `connect` (a secure run's `agent-N.json5` and the like).
pub fn credentials_config(user: &str, password: &str, connect: &[String]) -> serde_json::Value {
    serde_json::json!({
        "mode": "client",
        "connect": {"endpoints": connect, "retry": reconnect_retry()},
        "scouting": {"multicast": {"enabled": false}},
        "transport": {"auth": {"usrpwd": {"user": user, "password": password}}},
    })
}

/// Loads a Zenoh configuration file, with a sentence that names it on failure.
pub fn load_config(path: &std::path::Path) -> anyhow::Result<zenoh::Config> {
    check_private(path)?;
    zenoh::Config::from_file(path)
        .map_err(|e| anyhow::anyhow!("{}: not a usable Zenoh configuration: {e}", path.display()))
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
        // Reconnect quickly after losing the router.
        insert(&mut config, "connect/retry", &reconnect_retry().to_string())?;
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

#[cfg(test)]
mod tests {
    use super::*;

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
