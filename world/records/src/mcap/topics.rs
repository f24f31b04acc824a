//! A run as the channels robotics tools read (Foxglove, Lichtblick, Rerun): the
//! same for run.mcap, written at the end of a run or by `scentswarm export`,
//! and for the live Foxglove WebSocket bridge of `scentswarm view`.
//!
//! | topic | schema | per |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms` (protobuf): `world` → `vehicle_{id}` | sample |
//! | `/scene` | `foxglove.SceneUpdate` (protobuf): bodies, headings, P, neighbour lines, goal | sample |
//! | `/vehicle/{id}/sense` | JSON, [`SENSE_SCHEMA`] | vehicle and sample |
//! | `/vehicle/{id}/cmd` | JSON, [`CMD_SCHEMA`] | vehicle and sample |
//! | `/metrics` | JSON, [`METRICS_SCHEMA`] | sample |
//! | `/events` | `foxglove.Log` (protobuf): one per line of events.jsonl | event |
//!
//! Log time (and every message's timestamp) is the run's start time plus the
//! simulated time of the sample or event.

use super::scene::{SceneParts, status_name};
use crate::events::{Event, Severity};
use foxglove::schemas::{
    FrameTransform, FrameTransforms, Log, Quaternion, SceneUpdate, Timestamp, Vector3, log,
};
use foxglove::{Context, Encode, PartialMetadata, RawChannel, Schema};
use scentswarm_protocol::{Scene, SwarmFrame, SwarmMetrics, VehicleStatus};
use serde::Serialize;
use std::sync::Arc;

/// JSON schema of `/vehicle/{id}/sense`.
pub const SENSE_SCHEMA: &str = r#"{
  "title": "scentswarm.Sense",
  "description": "What a vehicle measured at one sample (with the noise), and whether the Sense carrying it was lost on its way",
  "type": "object",
  "properties": {
    "tick": {"type": "integer", "description": "sample index"},
    "t": {"type": "number", "description": "simulated time, s"},
    "goal_bearing": {"type": "number", "description": "measured bearing from P to the goal in the vehicle frame, rad in [0, 2pi)"},
    "neighbour": {
      "description": "the nearest neighbour within sensing range, or null",
      "type": ["object", "null"],
      "properties": {
        "id": {"type": ["integer", "null"], "description": "its id (ground truth)"},
        "range": {"type": "number", "description": "measured range |Pj - Pi|, m"},
        "bearing": {"type": "number", "description": "measured bearing of Pj in the vehicle frame, rad"}
      },
      "required": ["range", "bearing"]
    },
    "lost": {"type": "boolean", "description": "the Sense was lost on its way"}
  },
  "required": ["tick", "t", "goal_bearing", "neighbour", "lost"]
}"#;

/// JSON schema of `/vehicle/{id}/cmd`.
pub const CMD_SCHEMA: &str = r#"{
  "title": "scentswarm.Cmd",
  "description": "The wheel speeds a vehicle holds for one sample, and whether its command for the sample was lost (the one before is held)",
  "type": "object",
  "properties": {
    "tick": {"type": "integer", "description": "sample index"},
    "t": {"type": "number", "description": "simulated time, s"},
    "u1": {"type": "number", "description": "left wheel speed held, m/s"},
    "u2": {"type": "number", "description": "right wheel speed held, m/s"},
    "lost": {"type": "boolean", "description": "no command arrived for this sample"},
    "status": {"type": "string", "enum": ["running", "stale", "gone", "cut"], "description": "the vehicle's link"}
  },
  "required": ["tick", "t", "u1", "u2", "lost", "status"]
}"#;

/// JSON schema of `/metrics`.
pub const METRICS_SCHEMA: &str = r#"{
  "title": "scentswarm.Metrics",
  "description": "The swarm's metrics at one sample",
  "type": "object",
  "properties": {
    "tick": {"type": "integer", "description": "sample index"},
    "t": {"type": "number", "description": "simulated time, s"},
    "mean_goal_distance": {"type": "number", "description": "mean distance of the points P to the goal, m"},
    "min_separation": {"type": ["number", "null"], "description": "smallest distance between two axle centres, m"},
    "lost": {"type": "integer", "description": "messages lost this sample (Senses and Cmds)"},
    "close_pairs": {"type": "integer", "description": "pairs nearer than two body diameters"},
    "running": {"type": "integer", "description": "vehicles whose link is running"}
  },
  "required": ["tick", "t", "mean_goal_distance", "min_separation", "lost", "close_pairs", "running"]
}"#;

#[derive(Serialize)]
struct SenseMsg {
    tick: u64,
    t: f64,
    goal_bearing: f64,
    neighbour: Option<NeighbourMsg>,
    lost: bool,
}

#[derive(Serialize)]
struct NeighbourMsg {
    id: Option<u32>,
    range: f64,
    bearing: f64,
}

#[derive(Serialize)]
struct CmdMsg {
    tick: u64,
    t: f64,
    u1: f64,
    u2: f64,
    lost: bool,
    status: VehicleStatus,
}

/// A number as serde_json writes it: `zmij`'s shortest form (serde_json's
/// own formatter), `null` when not finite.
fn json_f64(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        out.extend_from_slice(zmij::Buffer::new().format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

fn json_int(out: &mut Vec<u8>, v: impl itoa::Integer) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

fn json_bool(out: &mut Vec<u8>, v: bool) {
    out.extend_from_slice(if v { b"true" } else { b"false" });
}

/// The two messages of every vehicle and sample are written by hand, the
/// bytes serde_json writes (the tests compare them), without its serializer's
/// cost: about a quarter of run.mcap's encoding at 1 000 vehicles.
impl SenseMsg {
    fn push_json(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(br#"{"tick":"#);
        json_int(out, self.tick);
        out.extend_from_slice(br#","t":"#);
        json_f64(out, self.t);
        out.extend_from_slice(br#","goal_bearing":"#);
        json_f64(out, self.goal_bearing);
        out.extend_from_slice(br#","neighbour":"#);
        match &self.neighbour {
            None => out.extend_from_slice(b"null"),
            Some(n) => {
                out.extend_from_slice(br#"{"id":"#);
                match n.id {
                    Some(id) => json_int(out, id),
                    None => out.extend_from_slice(b"null"),
                }
                out.extend_from_slice(br#","range":"#);
                json_f64(out, n.range);
                out.extend_from_slice(br#","bearing":"#);
                json_f64(out, n.bearing);
                out.push(b'}');
            }
        }
        out.extend_from_slice(br#","lost":"#);
        json_bool(out, self.lost);
        out.push(b'}');
    }
}

impl CmdMsg {
    fn push_json(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(br#"{"tick":"#);
        json_int(out, self.tick);
        out.extend_from_slice(br#","t":"#);
        json_f64(out, self.t);
        out.extend_from_slice(br#","u1":"#);
        json_f64(out, self.u1);
        out.extend_from_slice(br#","u2":"#);
        json_f64(out, self.u2);
        out.extend_from_slice(br#","lost":"#);
        json_bool(out, self.lost);
        out.extend_from_slice(br#","status":""#);
        out.extend_from_slice(status_name(self.status).as_bytes());
        out.extend_from_slice(br#""}"#);
    }
}

#[derive(Serialize)]
struct MetricsMsg {
    tick: u64,
    t: f64,
    mean_goal_distance: f64,
    min_separation: Option<f64>,
    lost: u32,
    close_pairs: usize,
    running: usize,
}

/// Where [`Channels`] log: the Foxglove SDK's channels on a [`Context`]
/// (the live bridge's WebSocket: [`Sdk`]) or run.mcap's own writer.
pub trait Outlet {
    /// A declared channel.
    type Channel;
    /// Declares the channel of `topic`.
    fn declare(
        &mut self,
        topic: &str,
        message_encoding: &str,
        schema: &Schema,
    ) -> anyhow::Result<Self::Channel>;
    /// Logs one message at `log_time_ns`.
    fn log(&mut self, channel: &Self::Channel, data: &[u8], log_time_ns: u64);
}

/// The Foxglove SDK's channels on a context: whatever sinks it has get
/// every message.
#[derive(Debug, Clone)]
pub struct Sdk(pub Arc<Context>);

impl Outlet for Sdk {
    type Channel = Arc<RawChannel>;
    fn declare(
        &mut self,
        topic: &str,
        message_encoding: &str,
        schema: &Schema,
    ) -> anyhow::Result<Arc<RawChannel>> {
        self.0
            .channel_builder(topic)
            .message_encoding(message_encoding)
            .schema(schema.clone())
            .build_raw()
            .map_err(|e| anyhow::anyhow!("channel {topic}: {e}"))
    }
    fn log(&mut self, channel: &Arc<RawChannel>, data: &[u8], log_time_ns: u64) {
        channel.log_with_meta(data, PartialMetadata::with_log_time(log_time_ns));
    }
}

/// The channels of one run, logged to an [`Outlet`].
pub struct Channels<O: Outlet> {
    out: O,
    scene: Scene,
    start_ns: u64,
    tf: O::Channel,
    scene_ch: O::Channel,
    events: O::Channel,
    metrics: O::Channel,
    sense: Vec<O::Channel>,
    cmd: Vec<O::Channel>,
    /// Each vehicle's index in the scene, by id.
    index: std::collections::HashMap<u32, usize>,
    /// The /tf and /scene messages, built once and updated in place each
    /// sample (no allocation per vehicle and sample).
    tf_msg: FrameTransforms,
    /// The /scene message's parts, made once (see [`super::scene`]).
    scene_parts: SceneParts,
    buf: Vec<u8>,
}

impl<O: Outlet> std::fmt::Debug for Channels<O> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Channels")
            .field("vehicles", &self.scene.ids.len())
            .field("start_ns", &self.start_ns)
            .finish_non_exhaustive()
    }
}

/// The schema of Foxglove type `T` (protobuf); its messages are encoded by
/// [`log_proto`] into one reused buffer rather than the SDK's per-message
/// one, which grows by steps for a 1 000-vehicle scene.
fn proto_channel<T: Encode, O: Outlet>(out: &mut O, topic: &str) -> anyhow::Result<O::Channel> {
    let schema = T::get_schema().ok_or_else(|| anyhow::anyhow!("{topic}: no schema"))?;
    out.declare(topic, &T::get_message_encoding(), &schema)
}

fn log_proto<O: Outlet>(
    out: &mut O,
    ch: &O::Channel,
    buf: &mut Vec<u8>,
    msg: &impl Encode,
    ns: u64,
) {
    buf.clear();
    if let Some(n) = msg.encoded_len() {
        buf.reserve(n);
    }
    if msg.encode(buf).is_ok() {
        out.log(ch, buf, ns);
    }
}

fn json_channel<O: Outlet>(
    out: &mut O,
    topic: &str,
    name: &str,
    schema: &'static str,
) -> anyhow::Result<O::Channel> {
    out.declare(
        topic,
        "json",
        &Schema::new(name, "jsonschema", schema.as_bytes()),
    )
}

/// A timestamp `t` simulated seconds after `start_ns`.
pub(crate) fn log_time_ns(start_ns: u64, t: f64) -> u64 {
    start_ns.saturating_add((t * 1e9).round().max(0.0) as u64)
}

fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// The rotation θ about z.
pub(crate) fn yaw(theta: f64) -> Quaternion {
    let h = theta / 2.0;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: h.sin(),
        w: h.cos(),
    }
}

impl<O: Outlet> Channels<O> {
    /// Declares the run's channels on `out`; times count from `start_ns` (Unix ns).
    pub fn new(mut out: O, scene: &Scene, start_ns: u64) -> anyhow::Result<Self> {
        let mut sense = Vec::with_capacity(scene.ids.len());
        let mut cmd = Vec::with_capacity(scene.ids.len());
        let tf = proto_channel::<FrameTransforms, O>(&mut out, "/tf")?;
        let scene_ch = proto_channel::<SceneUpdate, O>(&mut out, "/scene")?;
        let events = proto_channel::<Log, O>(&mut out, "/events")?;
        let metrics = json_channel(&mut out, "/metrics", "scentswarm.Metrics", METRICS_SCHEMA)?;
        for id in &scene.ids {
            let topic = |what| format!("/vehicle/{id}/{what}");
            sense.push(json_channel(
                &mut out,
                &topic("sense"),
                "scentswarm.Sense",
                SENSE_SCHEMA,
            )?);
            cmd.push(json_channel(
                &mut out,
                &topic("cmd"),
                "scentswarm.Cmd",
                CMD_SCHEMA,
            )?);
        }
        Ok(Self {
            out,
            scene: scene.clone(),
            start_ns,
            tf,
            scene_ch,
            events,
            metrics,
            sense,
            cmd,
            tf_msg: FrameTransforms {
                transforms: scene.ids.iter().map(|&id| transform(id)).collect(),
            },
            scene_parts: SceneParts::new(scene),
            index: scene
                .ids
                .iter()
                .enumerate()
                .map(|(k, id)| (*id, k))
                .collect(),
            buf: Vec::with_capacity(256),
        })
    }

    /// The outlet, the channels dropped.
    pub fn into_outlet(self) -> O {
        self.out
    }

    /// Logs one sample on every channel but `/events`. Its vehicles are in
    /// scenario order (as the world sends them and the records hold them); a
    /// frame that is not is logged as a warning and skipped.
    pub fn frame(&mut self, f: &SwarmFrame) {
        if f.vehicles.len() != self.scene.ids.len()
            || f.vehicles
                .iter()
                .zip(&self.scene.ids)
                .any(|(v, id)| v.id != *id)
        {
            tracing::warn!(
                "sample {}: its vehicles are not the scenario's; not logged",
                f.tick
            );
            return;
        }
        let ns = log_time_ns(self.start_ns, f.t);
        let stamp = Some(timestamp(ns));
        for (tr, v) in self.tf_msg.transforms.iter_mut().zip(&f.vehicles) {
            tr.timestamp = stamp;
            tr.translation = Some(Vector3 {
                x: v.x_c,
                y: v.y_c,
                z: 0.0,
            });
            tr.rotation = Some(yaw(v.theta));
        }
        log_proto(&mut self.out, &self.tf, &mut self.buf, &self.tf_msg, ns);
        self.scene_parts
            .encode(f, timestamp(ns), &self.index, &mut self.buf);
        self.out.log(&self.scene_ch, &self.buf, ns);
        for (k, v) in f.vehicles.iter().enumerate() {
            let sense = SenseMsg {
                tick: f.tick,
                t: f.t,
                goal_bearing: v.sense.goal_bearing,
                neighbour: v.sense.contact.map(|c| NeighbourMsg {
                    id: v.neighbour,
                    range: c.range_m,
                    bearing: c.bearing,
                }),
                lost: v.sense_lost,
            };
            self.buf.clear();
            sense.push_json(&mut self.buf);
            self.out.log(&self.sense[k], &self.buf, ns);
            let cmd = CmdMsg {
                tick: f.tick,
                t: f.t,
                u1: v.u[0],
                u2: v.u[1],
                lost: v.cmd_lost,
                status: v.status,
            };
            self.buf.clear();
            cmd.push_json(&mut self.buf);
            self.out.log(&self.cmd[k], &self.buf, ns);
        }
        let m = SwarmMetrics::of(f, &self.scene);
        let metrics = MetricsMsg {
            tick: f.tick,
            t: f.t,
            mean_goal_distance: m.mean_goal_distance,
            min_separation: m.min_separation,
            lost: m.lost,
            close_pairs: m.close.len(),
            running: f
                .vehicles
                .iter()
                .filter(|v| v.status == VehicleStatus::Running)
                .count(),
        };
        log_json(&mut self.out, &self.metrics, &mut self.buf, &metrics, ns);
    }

    /// Logs line `line` of events.jsonl on `/events`.
    pub fn event(&mut self, line: usize, e: &Event) {
        let ns = log_time_ns(self.start_ns, e.t());
        let (kind, severity, text) = e.describe();
        self.log_line(ns, severity, text, kind, crate::rundir::EVENTS, line);
    }

    /// Logs a message of the bridge's own (no line of events.jsonl) on `/events`.
    pub fn note(&mut self, t: f64, severity: Severity, text: String, kind: &str) {
        let ns = log_time_ns(self.start_ns, t);
        self.log_line(ns, severity, text, kind, "", 0);
    }

    fn log_line(
        &mut self,
        ns: u64,
        severity: Severity,
        message: String,
        kind: &str,
        file: &str,
        line: usize,
    ) {
        let level = match severity {
            Severity::Debug => log::Level::Debug,
            Severity::Info => log::Level::Info,
            Severity::Warning => log::Level::Warning,
            Severity::Error => log::Level::Error,
        };
        let msg = Log {
            timestamp: Some(timestamp(ns)),
            level: level as i32,
            message,
            name: kind.into(),
            file: file.into(),
            line: u32::try_from(line).unwrap_or(u32::MAX),
        };
        log_proto(&mut self.out, &self.events, &mut self.buf, &msg, ns);
    }
}

fn transform(id: u32) -> FrameTransform {
    FrameTransform {
        parent_frame_id: "world".into(),
        child_frame_id: format!("vehicle_{id}"),
        ..FrameTransform::default()
    }
}

fn log_json<O: Outlet>(
    out: &mut O,
    ch: &O::Channel,
    buf: &mut Vec<u8>,
    msg: &impl Serialize,
    ns: u64,
) {
    buf.clear();
    if serde_json::to_writer(&mut *buf, msg).is_ok() {
        out.log(ch, buf, ns);
    }
}

impl Channels<Sdk> {
    /// Removes every channel from its context (a live bridge whose run changed).
    pub fn close(&self) {
        self.tf.close();
        self.scene_ch.close();
        self.events.close();
        self.metrics.close();
        for c in self.sense.iter().chain(&self.cmd) {
            c.close();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            -1e3f64..1e3,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(-0.0)
        ]
    }

    fn status() -> impl Strategy<Value = VehicleStatus> {
        prop_oneof![
            Just(VehicleStatus::Running),
            Just(VehicleStatus::Stale),
            Just(VehicleStatus::Gone),
            Just(VehicleStatus::Cut)
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(5_000))]

        #[test]
        fn sense_and_cmd_are_the_bytes_serde_json_writes(
            tick in any::<u64>(),
            (t, a, b, c) in (number(), number(), number(), number()),
            neighbour in proptest::option::of((proptest::option::of(any::<u32>()), number(), number())),
            (lost, status) in (any::<bool>(), status()),
        ) {
            let sense = SenseMsg {
                tick,
                t,
                goal_bearing: a,
                neighbour: neighbour.map(|(id, range, bearing)| NeighbourMsg { id, range, bearing }),
                lost,
            };
            let mut out = Vec::new();
            sense.push_json(&mut out);
            prop_assert_eq!(&out, &serde_json::to_vec(&sense).expect("json"));
            let cmd = CmdMsg { tick, t, u1: b, u2: c, lost, status };
            out.clear();
            cmd.push_json(&mut out);
            prop_assert_eq!(&out, &serde_json::to_vec(&cmd).expect("json"));
        }
    }
}
