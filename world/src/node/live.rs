//! What the world publishes every sample for whoever watches: each vehicle's
//! pose on `world/pose/{id}` and the whole swarm in one [`SwarmFrame`] on
//! `world/frame`, built and routed only while someone subscribes (the poses
//! while anyone subscribes to any of them: with 500 vehicles they are a third
//! of the router's work per tick). It is
//! a [`Recorder`], so it sees each sample exactly when the run's records do.

use super::shared::{Shared, lock};
use crate::engine::World;
use crate::record::Recorder;
use scentswarm_model::scenario::Scenario;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::{PoseReport, SwarmFrame, VehicleStatus};
use scentswarm_records::Event;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::pubsub::Publisher;

/// A publisher and whether anyone subscribes to it now.
struct Watched {
    publisher: Publisher<'static>,
    watched: Arc<AtomicBool>,
}

impl Watched {
    async fn declare(session: &zenoh::Session, key: String) -> anyhow::Result<Self> {
        let publisher = session
            .declare_publisher(key.clone())
            .encoding(Encoding::APPLICATION_JSON)
            .await
            .map_err(|e| anyhow::anyhow!("declare {key}: {e}"))?;
        let watched = Arc::new(AtomicBool::new(false));
        let w = Arc::clone(&watched);
        publisher
            .matching_listener()
            .callback(move |m| w.store(m.matching(), Ordering::Relaxed))
            .background()
            .await
            .map_err(|e| anyhow::anyhow!("watch the subscribers of {key}: {e}"))?;
        Ok(Self { publisher, watched })
    }

    fn is_watched(&self) -> bool {
        self.watched.load(Ordering::Relaxed)
    }

    fn put(&self, json: Vec<u8>) {
        if let Err(e) = self.publisher.put(json).wait() {
            tracing::warn!("publish {}: {e}", self.publisher.key_expr());
        }
    }
}

/// The pose and frame publishers.
pub(crate) struct LivePublisher {
    shared: Arc<Shared>,
    session: zenoh::Session,
    /// Whether anyone subscribes to some vehicle's pose: one question to the
    /// router for them all (a publisher on `world/pose/*`, used only for
    /// that), not one per vehicle, for the router checks every agent's
    /// declarations against every such question.
    poses: Watched,
    /// Each vehicle's pose key: while anyone watches a pose, every pose is
    /// put, and the router sends each only where it is subscribed. Plain
    /// keys, not declared ones: a declared key expression that nobody
    /// subscribes to is a resource of the router's that matches nothing, and
    /// the router looks for its matches among all its siblings at each put.
    /// (A put that only a wildcard subscription matches, such as the
    /// GUIDE's `curl` of `world/pose/*`, is searched for too: while they are
    /// watched, the poses cost the router a search each.)
    pose_keys: Vec<String>,
    frame: Watched,
}

impl std::fmt::Debug for LivePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LivePublisher")
    }
}

/// Vehicle `i`'s pose now.
pub(crate) fn pose_report(world: &World, i: usize) -> PoseReport {
    let (pose, p) = (world.poses()[i], world.points()[i]);
    PoseReport {
        id: world.ids()[i].0,
        tick: world.tick(),
        t: world.time_s(),
        x_c: pose.x_c,
        y_c: pose.y_c,
        theta: pose.theta,
        x_p: p.x,
        y_p: p.y,
    }
}

impl LivePublisher {
    /// Declares the publishers of run `run`.
    pub(crate) async fn new(
        session: &zenoh::Session,
        run: &RunName,
        s: &Scenario,
        shared: Arc<Shared>,
    ) -> anyhow::Result<Self> {
        let pose_keys = s
            .vehicles
            .iter()
            .map(|v| keys::world_pose(run, v.id))
            .collect();
        Ok(Self {
            shared,
            session: session.clone(),
            poses: Watched::declare(session, keys::world_pose_all(run)).await?,
            pose_keys,
            frame: Watched::declare(session, keys::world_frame(run)).await?,
        })
    }

    fn frame(&self, w: &World) -> SwarmFrame {
        let faults = lock(&self.shared.faults);
        let intake = lock(&self.shared.intake);
        w.sample().frame(|i| {
            if !intake.is_alive(i) {
                VehicleStatus::Gone
            } else if faults.as_ref().is_some_and(|f| f.cuts_off(i, w.tick())) {
                VehicleStatus::Cut
            } else if w.is_stale(i) {
                VehicleStatus::Stale
            } else {
                VehicleStatus::Running
            }
        })
    }
}

impl Recorder for LivePublisher {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        if self.poses.is_watched() {
            for (i, key) in self.pose_keys.iter().enumerate() {
                let json = serde_json::to_vec(&pose_report(w, i)).map_err(io::Error::other)?;
                let put = self
                    .session
                    .put(key, json)
                    .encoding(Encoding::APPLICATION_JSON);
                if let Err(e) = put.wait() {
                    tracing::warn!("publish {key}: {e}");
                }
            }
        }
        if self.frame.is_watched() {
            self.frame
                .put(serde_json::to_vec(&self.frame(w)).map_err(io::Error::other)?);
        }
        Ok(())
    }

    fn event(&mut self, _: &Event) -> io::Result<()> {
        Ok(())
    }
}
