//! The agent as the ROS 2 node `vehicle_{id}` (rmw_zenoh): it publishes each
//! measurement on `/vehicle_{id}/sense` (`scentswarm_msgs/msg/Sense`) and
//! each command it sent on `/vehicle_{id}/cmd_vel` (`geometry_msgs/msg/Twist`).
//!
//! With `--ros2-drive` the vehicle is driven by whatever ROS 2 node publishes
//! `/vehicle_{id}/cmd_vel`: [`Ros2Drive`] answers each Sense with the Twist
//! that came in after it was published (waiting up to `--ros2-wait-ms`; ten
//! times that for the first), holds the last one for `--ros2-hold-samples` samples when none
//! comes, then stops the vehicle, as the world's failsafe does. Anything on
//! `cmd_vel` that is not a whole Twist of finite, sane speeds is counted and
//! never applied.

use scentswarm_model::controller::Controller;
use scentswarm_model::{Measurement, WheelSpeeds};
use scentswarm_net::ros2::{RosNode, RosPublisher};
use scentswarm_protocol::ros2::msg::{Sense as RosSense, Twist};
use scentswarm_protocol::ros2::{self, Qos, decode, encode, twist_of, types, wheels_of};
use scentswarm_protocol::{DriveReport, Ros2Report, wire};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How the agent takes part in ROS 2.
#[derive(Debug, Clone)]
pub struct Ros2Options {
    /// The domain.
    pub domain: u32,
    /// Driven by a ROS 2 node (`--ros2-drive`): the Twists it receives.
    pub drive: Option<Arc<DriveInbox>>,
}

/// What has come in on `cmd_vel`, shared by the subscriber's callback and
/// the [`Ros2Drive`] controller.
#[derive(Debug, Default)]
pub struct DriveInbox {
    state: Mutex<Inbox>,
    arrived: Condvar,
}

#[derive(Debug, Default)]
struct Inbox {
    latest: Option<WheelSpeeds>,
    /// Twists applied so far.
    generation: u64,
    /// `generation` when the last Sense was published: a Twist that came
    /// before it answers an earlier one.
    asked: u64,
    report: DriveReport,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl DriveInbox {
    /// One message's bytes from `cmd_vel`: applied if it is a sane Twist,
    /// counted and refused otherwise.
    pub fn offer(&self, bytes: &[u8], wheel_base_m: f64, v_max: f64) {
        let twist = decode::<Twist>(bytes).map_err(|e| e.to_string());
        let wheels =
            twist.and_then(|t| wheels_of(&t, wheel_base_m, v_max).map_err(|e| e.to_string()));
        let mut st = lock(&self.state);
        match wheels {
            Ok(w) => {
                st.latest = Some(w);
                st.generation += 1;
                st.report.twists += 1;
                drop(st);
                self.arrived.notify_all();
            }
            Err(why) => {
                st.report.refused += 1;
                tracing::warn!("cmd_vel: refused: {why}");
                st.report.last_refusal = Some(why);
            }
        }
    }

    /// A Sense is about to be published: only a Twist that comes after it
    /// answers it (a late answer to an earlier one misleads for one sample
    /// at most, never for the rest of the run).
    pub fn expect(&self) {
        let mut st = lock(&self.state);
        st.asked = st.generation;
    }

    /// What the vehicle did with its Twists so far.
    pub fn report(&self) -> DriveReport {
        lock(&self.state).report.clone()
    }
}

/// The controller of a vehicle driven by a ROS 2 node.
#[derive(Debug)]
pub struct Ros2Drive {
    inbox: Arc<DriveInbox>,
    wait: Duration,
    hold_samples: u32,
    unanswered: u32,
}

/// How many times the wait the first answer may take (a driver that has
/// just appeared may still be warming up).
const FIRST_WAIT: u32 = 10;

impl Ros2Drive {
    /// Answers from `inbox`, waiting up to `wait` for each Sense's Twist and
    /// holding the last one for `hold_samples` samples.
    pub fn new(inbox: Arc<DriveInbox>, wait: Duration, hold_samples: u32) -> Self {
        Self {
            inbox,
            wait,
            hold_samples,
            unanswered: 0,
        }
    }
}

impl Controller for Ros2Drive {
    fn command(&mut self, _m: &Measurement) -> WheelSpeeds {
        let mut st = lock(&self.inbox.state);
        let patience = if st.latest.is_none() {
            self.wait * FIRST_WAIT
        } else {
            self.wait
        };
        let deadline = Instant::now() + patience;
        while st.generation == st.asked {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            st = self
                .inbox
                .arrived
                .wait_timeout(st, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
        let fresh = st.generation != st.asked;
        let (wheels, state) = match (fresh, st.latest) {
            (true, Some(w)) => {
                self.unanswered = 0;
                (w, "driven")
            }
            (_, None) => (WheelSpeeds::STOP, "waiting"),
            (false, Some(w)) => {
                self.unanswered += 1;
                if self.unanswered <= self.hold_samples {
                    st.report.held += 1;
                    (w, "holding")
                } else {
                    st.report.stopped += 1;
                    (WheelSpeeds::STOP, "stopped")
                }
            }
        };
        st.report.state = state.to_string();
        wheels
    }
}

/// The node and its publishers on one session.
pub(crate) struct AgentRos {
    _node: RosNode,
    inbox: Option<Arc<DriveInbox>>,
    sense: RosPublisher,
    cmd_vel: Option<RosPublisher>,
    _drive: Option<(
        zenoh::pubsub::Subscriber<()>,
        zenoh::liveliness::LivelinessToken,
    )>,
    domain: u32,
    name: String,
    wheel_base_m: f64,
}

impl AgentRos {
    /// Declares vehicle `id`'s node on `session`.
    pub(crate) async fn declare(
        session: &zenoh::Session,
        id: u32,
        o: &Ros2Options,
        params: &scentswarm_model::VehicleParams,
    ) -> anyhow::Result<Self> {
        let name = ros2::vehicle_name(id);
        let mut node = RosNode::declare(session, o.domain, &name).await?;
        let sense = node
            .publisher(
                &ros2::vehicle_topic(id, "sense"),
                &types::SENSE,
                Qos::reliable(10),
            )
            .await?;
        let topic = ros2::vehicle_topic(id, "cmd_vel");
        let (cmd_vel, drive) = match &o.drive {
            None => (
                Some(
                    node.publisher(&topic, &types::TWIST, Qos::reliable(10))
                        .await?,
                ),
                None,
            ),
            Some(inbox) => {
                let (key, token) = node
                    .subscription(&topic, &types::TWIST, Qos::reliable(10))
                    .await?;
                let (inbox, base, v_max) =
                    (Arc::clone(inbox), params.wheel_base_m, params.v_max_m_s);
                let sub = session
                    .declare_subscriber(&key)
                    .callback(move |s| inbox.offer(&s.payload().to_bytes(), base, v_max))
                    .await
                    .map_err(|e| anyhow::anyhow!("subscribe to {key}: {e}"))?;
                (None, Some((sub, token)))
            }
        };
        Ok(Self {
            _node: node,
            inbox: o.drive.clone(),
            sense,
            cmd_vel,
            _drive: drive,
            domain: o.domain,
            name,
            wheel_base_m: params.wheel_base_m,
        })
    }

    /// Publishes a fresh Sense (always when driven: the driver answers it).
    pub(crate) fn sense(&mut self, s: &wire::Sense) {
        if let Some(inbox) = &self.inbox {
            inbox.expect();
        }
        if self.sense.is_watched() || self.inbox.is_some() {
            let contact = s.contact;
            self.sense.put(encode(&RosSense {
                tick: s.tick,
                goal_bearing: s.goal_bearing,
                neighbour_seen: contact.is_some(),
                neighbour_range: contact.map_or(0.0, |(r, _)| r),
                neighbour_bearing: contact.map_or(0.0, |(_, a)| a),
            }));
        }
    }

    /// Publishes the command sent (not when driven: the driver publishes it).
    pub(crate) fn command(&mut self, w: WheelSpeeds) {
        if let Some(p) = &mut self.cmd_vel
            && p.is_watched()
        {
            p.put(encode(&twist_of(w, self.wheel_base_m)));
        }
    }

    /// The node's part of the agent's state.
    pub(crate) fn report(&self) -> Ros2Report {
        let drive = self.inbox.as_deref();
        Ros2Report {
            domain: self.domain,
            node: self.name.clone(),
            mode: if drive.is_some() {
                "ros2-drive"
            } else {
                "controller"
            }
            .into(),
            drive: drive.map(DriveInbox::report),
        }
    }
}

/// Waits until some ROS 2 node publishes vehicle `id`'s `cmd_vel` (its
/// publisher's liveliness token), so a driven vehicle joins the run only
/// once something drives it; false if `shutdown` comes first.
pub(crate) async fn wait_for_driver(
    session: &zenoh::Session,
    domain: u32,
    id: u32,
    shutdown: &mut std::pin::Pin<&mut impl std::future::Future<Output = ()>>,
) -> anyhow::Result<bool> {
    let topic = ros2::vehicle_topic(id, "cmd_vel");
    let key = format!(
        "@ros2_lv/{domain}/*/*/*/MP/*/*/*/{}/{}/{}/*",
        ros2::names::mangle(&topic),
        types::TWIST.dds_name(),
        types::TWIST.hash()
    );
    let tokens = session
        .liveliness()
        .declare_subscriber(&key)
        .history(true)
        .await
        .map_err(|e| anyhow::anyhow!("watch the publishers of {topic}: {e}"))?;
    let started = Instant::now();
    let mut every = tokio::time::interval(Duration::from_secs(10));
    every.tick().await;
    loop {
        tokio::select! {
            s = tokens.recv_async() => match s {
                Ok(s) if s.kind() == zenoh::sample::SampleKind::Put => {
                    tracing::info!("vehicle {id}: {} drives it (after {:.1} s)", s.key_expr(), started.elapsed().as_secs_f64());
                    return Ok(true);
                }
                Ok(_) => {}
                Err(_) => return Ok(false),
            },
            _ = every.tick() => tracing::info!(
                "vehicle {id}: waiting for a ROS 2 node to publish {topic} (geometry_msgs/msg/Twist) on domain {domain}"
            ),
            () = shutdown.as_mut() => return Ok(false),
        }
    }
}
