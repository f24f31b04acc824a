//! The live run over the Foxglove WebSocket protocol (`view --foxglove ADDR`,
//! `up --foxglove ADDR`): Foxglove or Lichtblick connect to `ws://ADDR` and get
//! the channels of run.mcap ([`scentswarm_records::mcap::topics`]) as the world's
//! frames arrive. Served by the Foxglove SDK's server (subprotocol
//! `foxglove.sdk.v1`), on a context of its own.
//!
//! Log times are the bridge's clock: the start is set at the first frame so
//! that start + simulated time is that frame's arrival. `/events` carries what
//! the frames show (a vehicle going stale, gone, cut or back to running) and
//! what `world/state` says of faults; the run's own events.jsonl is recorded in
//! run.mcap.

use anyhow::anyhow;
use foxglove::{Context, WebSocketServer, WebSocketServerHandle};
use scentswarm_protocol::{Scene, SwarmFrame, VehicleStatus};
use scentswarm_records::events::Severity;
use scentswarm_records::mcap::topics::{Channels, Sdk};
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{SystemTime, UNIX_EPOCH};

/// The run's channels on the server, once its scene is known.
struct Current {
    channels: Channels<Sdk>,
    scene: Arc<Scene>,
    statuses: Vec<VehicleStatus>,
}

/// A Foxglove WebSocket server fed with the live run.
pub struct Bridge {
    ctx: Arc<Context>,
    server: WebSocketServerHandle,
    current: Mutex<Option<Current>>,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge")
            .field("port", &self.server.port())
            .finish_non_exhaustive()
    }
}

fn now_ns() -> u64 {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl Bridge {
    /// Starts the server on `addr` (HOST:PORT; port 0 picks one); the error
    /// names `flag`.
    pub async fn start(addr: &str, flag: &str) -> anyhow::Result<Arc<Self>> {
        let sock: SocketAddr = addr
            .parse()
            .map_err(|_| anyhow!("{flag} '{addr}': expected HOST:PORT, such as 127.0.0.1:8765"))?;
        // The SDK's own error for a port in use is terse: try it first.
        if sock.port() != 0 {
            drop(
                std::net::TcpListener::bind(sock).map_err(|e| match e.kind() {
                    std::io::ErrorKind::AddrInUse => anyhow!(
                        "{flag} {sock}: the address is already in use; choose another with {flag}"
                    ),
                    _ => anyhow!("{flag} {sock}: cannot listen there: {e}"),
                })?,
            );
        }
        let ctx = Context::new();
        let server = WebSocketServer::new()
            .name("scentswarm")
            .context(&ctx)
            .bind(sock.ip().to_string(), sock.port())
            .start()
            .await
            .map_err(|e| anyhow!("{flag} {sock}: the Foxglove server cannot start: {e}"))?;
        Ok(Arc::new(Self {
            ctx,
            server,
            current: Mutex::new(None),
        }))
    }

    /// Where Foxglove connects.
    pub fn url(&self, addr: &str) -> String {
        let host = addr
            .parse::<SocketAddr>()
            .map(|a| a.ip().to_string())
            .unwrap_or_else(|_| "127.0.0.1".into());
        format!("ws://{host}:{}", self.server.port())
    }

    /// Logs one frame of the run of `scene` (declaring its channels first, or
    /// again when the run changed).
    pub fn frame(&self, frame: &SwarmFrame, scene: &Arc<Scene>) {
        let mut current = self.current.lock().unwrap_or_else(PoisonError::into_inner);
        if current.as_ref().is_none_or(|c| *c.scene != **scene) {
            if let Some(old) = current.take() {
                old.channels.close();
            }
            let start = now_ns().saturating_sub((frame.t * 1e9).max(0.0) as u64);
            match Channels::new(Sdk(self.ctx.clone()), scene, start) {
                Ok(mut channels) => {
                    channels.note(
                        frame.t,
                        Severity::Info,
                        format!(
                            "watching run of {} ({} vehicles) from sample {}",
                            scene.scenario,
                            scene.ids.len(),
                            frame.tick
                        ),
                        "bridge",
                    );
                    *current = Some(Current {
                        channels,
                        scene: Arc::clone(scene),
                        statuses: vec![VehicleStatus::Running; scene.ids.len()],
                    });
                }
                Err(e) => {
                    tracing::warn!("the Foxglove channels cannot be declared: {e}");
                    return;
                }
            }
        }
        let Some(c) = current.as_mut() else {
            return;
        };
        for (k, v) in frame.vehicles.iter().enumerate() {
            if c.statuses.get(k).is_some_and(|s| *s != v.status) {
                let (severity, what) = match v.status {
                    VehicleStatus::Running => (Severity::Info, "running again"),
                    VehicleStatus::Stale => (Severity::Warning, "stale (stopped by the failsafe)"),
                    VehicleStatus::Gone => (Severity::Warning, "gone (its agent left)"),
                    VehicleStatus::Cut => (Severity::Warning, "cut off by a partition"),
                };
                c.channels.note(
                    frame.t,
                    severity,
                    format!("vehicle {} {what}", v.id),
                    "status",
                );
                c.statuses[k] = v.status;
            }
        }
        c.channels.frame(frame);
    }

    /// Logs a line of the bridge's own on `/events` at simulated time `t`.
    pub fn note(&self, t: f64, text: String) {
        let mut current = self.current.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(c) = current.as_mut() {
            c.channels.note(t, Severity::Info, text, "world");
        }
    }
}
