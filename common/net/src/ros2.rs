//! A ROS 2 node over rmw_zenoh on one of our Zenoh sessions: its liveliness
//! token, its publishers (each with its token, its GID and the attachment
//! every sample carries) and its subscriptions' tokens. The names come from
//! `scentswarm_protocol::ros2`; this module only declares them.

use scentswarm_protocol::ros2::names::{self, Entity};
use scentswarm_protocol::ros2::{Attachment, EntityKind, Qos, RosType};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

/// A node: its name, domain and the ids it hands its entities.
pub struct RosNode {
    session: zenoh::Session,
    domain: u32,
    zid: String,
    name: String,
    node_id: u32,
    next_id: u32,
    _token: LivelinessToken,
}

impl std::fmt::Debug for RosNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RosNode({} on domain {})", self.name, self.domain)
    }
}

fn failed(what: String) -> impl FnOnce(zenoh::Error) -> anyhow::Error {
    move |e| anyhow::anyhow!("{what}: {e}")
}

/// Nanoseconds since the Unix epoch (a sample's source timestamp).
fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

impl RosNode {
    /// Declares node `name` (default namespace and enclave) on `domain`.
    pub async fn declare(
        session: &zenoh::Session,
        domain: u32,
        name: &str,
    ) -> anyhow::Result<Self> {
        let zid = session.zid().to_string();
        let key = names::node_token(domain, &zid, 0, name);
        let token = session
            .liveliness()
            .declare_token(&key)
            .await
            .map_err(failed(format!("declare the ROS 2 node token {key}")))?;
        Ok(Self {
            session: session.clone(),
            domain,
            zid,
            name: name.to_string(),
            node_id: 0,
            next_id: 1,
            _token: token,
        })
    }

    /// The key expression of `topic` of type `ty` on this node's domain.
    pub fn key(&self, topic: &str, ty: &RosType) -> String {
        names::topic_key(self.domain, topic, ty)
    }

    fn entity<'a>(
        &'a mut self,
        kind: EntityKind,
        topic: &'a str,
        ty: &'a RosType,
        qos: Qos,
    ) -> String {
        let entity_id = self.next_id;
        self.next_id += 1;
        Entity {
            domain: self.domain,
            zid: &self.zid,
            node_id: self.node_id,
            entity_id,
            kind,
            node: &self.name,
            topic,
            ty,
            qos,
        }
        .token()
    }

    async fn token(&self, key: &str) -> anyhow::Result<LivelinessToken> {
        self.session
            .liveliness()
            .declare_token(key)
            .await
            .map_err(failed(format!("declare the ROS 2 token {key}")))
    }

    /// A publisher on `topic`: transient-local ones keep their last `depth`
    /// samples for late joiners, as rmw_zenoh's advanced publishers do (with
    /// sequence numbers, so the session needs no timestamping).
    pub async fn publisher(
        &mut self,
        topic: &str,
        ty: &'static RosType,
        qos: Qos,
    ) -> anyhow::Result<RosPublisher> {
        let key = self.key(topic, ty);
        let token_key = self.entity(EntityKind::Publisher, topic, ty, qos);
        let watched = Arc::new(AtomicBool::new(qos.transient_local));
        let inner = if qos.transient_local {
            let p = self
                .session
                .declare_publisher(key.clone())
                .cache(CacheConfig::default().max_samples(qos.depth as usize))
                .sample_miss_detection(MissDetectionConfig::default())
                .publisher_detection()
                .await
                .map_err(failed(format!("declare the ROS 2 publisher {key}")))?;
            Inner::Latched(p)
        } else {
            let p = self
                .session
                .declare_publisher(key.clone())
                .await
                .map_err(failed(format!("declare the ROS 2 publisher {key}")))?;
            let w = Arc::clone(&watched);
            p.matching_listener()
                .callback(move |m| w.store(m.matching(), Ordering::Relaxed))
                .background()
                .await
                .map_err(failed(format!("watch the subscribers of {key}")))?;
            Inner::Plain(p)
        };
        Ok(RosPublisher {
            inner,
            watched,
            gid: names::gid_of(&token_key),
            seq: 0,
            key,
            _token: self.token(&token_key).await?,
        })
    }

    /// A subscription's token on `topic`, and the key to subscribe to; the
    /// caller declares the Zenoh subscriber itself (with its own handler).
    pub async fn subscription(
        &mut self,
        topic: &str,
        ty: &'static RosType,
        qos: Qos,
    ) -> anyhow::Result<(String, LivelinessToken)> {
        let key = self.key(topic, ty);
        let token_key = self.entity(EntityKind::Subscription, topic, ty, qos);
        Ok((key, self.token(&token_key).await?))
    }
}

enum Inner {
    Plain(Publisher<'static>),
    Latched(AdvancedPublisher<'static>),
}

/// One ROS 2 publisher.
pub struct RosPublisher {
    inner: Inner,
    watched: Arc<AtomicBool>,
    gid: [u8; 16],
    seq: i64,
    key: String,
    _token: LivelinessToken,
}

impl std::fmt::Debug for RosPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RosPublisher({})", self.key)
    }
}

impl RosPublisher {
    /// Whether anyone subscribes now (always true for a latched topic, whose
    /// cache is for those who come later).
    pub fn is_watched(&self) -> bool {
        self.watched.load(Ordering::Relaxed)
    }

    /// Puts one CDR message with the next sequence number and the
    /// attachment; a failure is logged (a watcher's loss, never the run's).
    pub fn put(&mut self, cdr: Vec<u8>) {
        self.seq += 1;
        let attachment = Attachment {
            seq: self.seq,
            source_ns: now_ns(),
            gid: self.gid,
        }
        .encode();
        let r = match &self.inner {
            Inner::Plain(p) => p.put(cdr).attachment(attachment.to_vec()).wait(),
            Inner::Latched(p) => p.put(cdr).attachment(attachment.to_vec()).wait(),
        };
        if let Err(e) = r {
            tracing::warn!("publish {}: {e}", self.key);
        }
    }
}
