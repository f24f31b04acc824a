//! Asking a running swarm: a client session for a command that asks and goes
//! (`status`, `fault`, `up`'s progress, the tests), and gets whose JSON
//! replies decode into the protocol's types.

use crate::session::{ClientOptions, open_client};
use serde::de::DeserializeOwned;
use std::path::Path;
use std::time::Duration;

/// The client session of a command that asks a running swarm something: at
/// `connect`, with this Zenoh client configuration (credentials) if given,
/// waiting `timeout` at most for the router.
pub async fn open_asking(
    connect: &str,
    zenoh_config: Option<&Path>,
    timeout: Duration,
) -> anyhow::Result<zenoh::Session> {
    open_client(&ClientOptions {
        connect: vec![connect.to_string()],
        config_file: zenoh_config.map(Path::to_path_buf),
        open_timeout: Some(timeout),
    })
    .await
}

/// Every reply to a get on `key` within `timeout`, with its key, decoded as
/// JSON of type `T`. Error replies and replies that do not decode are left
/// out and logged at debug level.
pub async fn get_json<T: DeserializeOwned>(
    session: &zenoh::Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<(String, T)>> {
    let replies = session
        .get(key)
        .timeout(timeout)
        .await
        .map_err(|e| anyhow::anyhow!("query {key}: {e}"))?;
    let mut out = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        match reply.result() {
            Ok(sample) => match serde_json::from_slice(&sample.payload().to_bytes()) {
                Ok(v) => out.push((sample.key_expr().to_string(), v)),
                Err(e) => tracing::debug!("{}: not the expected JSON: {e}", sample.key_expr()),
            },
            Err(e) => tracing::debug!("{key}: an error reply: {:?}", e.payload().try_to_string()),
        }
    }
    Ok(out)
}

/// The first reply to a get on `key` that decodes as `T`, if any.
pub async fn get_one<T: DeserializeOwned>(
    session: &zenoh::Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Option<T>> {
    Ok(get_json(session, key, timeout)
        .await?
        .into_iter()
        .next()
        .map(|(_, v)| v))
}
