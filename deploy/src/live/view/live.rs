//! The live side of the viewer: a Zenoh observer of one run. It subscribes to
//! `world/frame` (so the world starts publishing it) and asks `world/state`
//! twice a second, and hands the pages what it learns through a [`Hub`]: a
//! `status` when the run appears or goes away ("waiting for run NAME"), a
//! `state` digest (scene, clock, tick, rate, agents alive, faults) and one
//! `frame` per sample. A frame that does not decode is logged and dropped.

use super::bridge::Bridge;
use super::page_sample::PageSample;
use scentswarm_net::query::get_one;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::{Scene, SwarmFrame, WorldState};
use serde_json::json;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;
use tokio::sync::broadcast;

/// One message for the pages: (SSE event name, JSON data).
pub type Message = (&'static str, Arc<str>);

/// Fans messages out to every page and keeps the last of each kind, so a page
/// that opens late starts with the run's status, state and latest frame.
#[derive(Debug)]
pub struct Hub {
    tx: broadcast::Sender<Message>,
    last: Mutex<Vec<Message>>,
}

impl Default for Hub {
    fn default() -> Self {
        Self {
            tx: broadcast::channel(256).0,
            last: Mutex::new(Vec::new()),
        }
    }
}

impl Hub {
    /// Sends `data` as event `name` to every page.
    pub fn publish(&self, name: &'static str, data: String) {
        let data: Arc<str> = data.into();
        {
            let mut last = self.last.lock().unwrap_or_else(PoisonError::into_inner);
            last.retain(|(n, _)| *n != name);
            last.push((name, Arc::clone(&data)));
        }
        // No page listening is not an error.
        let _ = self.tx.send((name, data));
    }

    /// A new page's feed: the last messages, then everything from now on.
    pub fn subscribe(&self) -> (Vec<Message>, broadcast::Receiver<Message>) {
        let rx = self.tx.subscribe();
        let last = self
            .last
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone();
        (last, rx)
    }
}

/// The scene of the run, once the world has answered (an `Arc`, so each
/// frame takes it without copying 2 × N ids and controllers).
type SharedScene = Arc<Mutex<Option<Arc<Scene>>>>;

/// Watches run `run` on `session` and feeds `hub` until dropped.
#[derive(Debug)]
pub struct Live {
    poll: tokio::task::JoinHandle<()>,
    _frames: zenoh::pubsub::Subscriber<()>,
}

impl Drop for Live {
    fn drop(&mut self) {
        self.poll.abort();
    }
}

/// The status message: whether the run answers, and a sentence for the page.
fn status(live: bool, message: &str) -> String {
    json!({ "live": live, "message": message }).to_string()
}

/// What the page shows of the world's state.
fn digest(s: &WorldState) -> String {
    json!({
        "run": s.run,
        "scene": s.scene,
        "clock": s.clock,
        "tick": s.tick,
        "last_tick": s.last_tick,
        "t": s.t,
        "phase": s.phase,
        "ticks_per_s": s.timing.ticks_per_s,
        "agents_alive": s.agents_alive,
        "faults": s.faults,
        "fault_counters": s.fault_counters,
        "collisions": s.metrics.collisions,
        "unknown_commands": s.unknown_commands,
    })
    .to_string()
}

impl Live {
    /// Declares the frame subscriber and starts asking for the state.
    /// Frames go to the pages through `hub` and, if given, to Foxglove through `bridge`.
    pub async fn start(
        session: &zenoh::Session,
        run: &RunName,
        hub: Arc<Hub>,
        bridge: Option<Arc<Bridge>>,
    ) -> anyhow::Result<Self> {
        let scene: SharedScene = Arc::default();
        let (h, sc, br) = (Arc::clone(&hub), Arc::clone(&scene), bridge.clone());
        let key = keys::world_frame(run);
        let frames = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                let frame: SwarmFrame = match serde_json::from_slice(&sample.payload().to_bytes()) {
                    Ok(f) => f,
                    Err(e) => {
                        tracing::warn!(
                            "a frame on {} that does not decode: {e}",
                            sample.key_expr()
                        );
                        return;
                    }
                };
                let Some(scene) = sc.lock().unwrap_or_else(PoisonError::into_inner).clone() else {
                    return;
                };
                if frame.vehicles.len() != scene.ids.len() {
                    tracing::warn!(
                        "a frame with {} vehicles for a run of {}",
                        frame.vehicles.len(),
                        scene.ids.len()
                    );
                    return;
                }
                if let Some(b) = &br {
                    b.frame(&frame, &scene);
                }
                if let Ok(s) = serde_json::to_string(&PageSample::of(&frame, &scene)) {
                    h.publish("frame", s);
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("subscribe to {key}: {e}"))?;
        let poll = tokio::spawn(poll_state(session.clone(), run.clone(), hub, scene, bridge));
        Ok(Self {
            poll,
            _frames: frames,
        })
    }
}

/// Asks for the world's state twice a second, for as long as the viewer runs.
/// Fault changes it sees go to `bridge`'s `/events`.
async fn poll_state(
    session: zenoh::Session,
    run: RunName,
    hub: Arc<Hub>,
    scene: SharedScene,
    bridge: Option<Arc<Bridge>>,
) {
    let key = keys::world_state(&run);
    let waiting = format!("waiting for run {run}: no world answers on {key}");
    let mut was: Option<bool> = None;
    let mut faults_were = String::new();
    loop {
        let (live, message) =
            match get_one::<WorldState>(&session, &key, Duration::from_secs(1)).await {
                Ok(Some(s)) => {
                    *scene.lock().unwrap_or_else(PoisonError::into_inner) =
                        Some(Arc::new(s.scene.clone()));
                    let faults = serde_json::to_string(&s.faults).unwrap_or_default();
                    if let Some(b) = &bridge
                        && faults != faults_were
                    {
                        b.note(s.t, format!("faults: {faults}"));
                        faults_were = faults;
                    }
                    hub.publish("state", digest(&s));
                    (true, format!("run {run}"))
                }
                Ok(None) => (false, waiting.clone()),
                Err(e) => (false, format!("{waiting} ({e:#})")),
            };
        if was != Some(live) {
            hub.publish("status", status(live, &message));
            was = Some(live);
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}
