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

use crate::events::{Event, Severity};
use foxglove::schemas::{
    ArrowPrimitive, Color, CylinderPrimitive, FrameTransform, FrameTransforms, KeyValuePair,
    LinePrimitive, Log, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3, line_primitive, log,
};
use foxglove::{Context, Encode, FoxgloveError, PartialMetadata, RawChannel, Schema};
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

/// Height of a body cylinder, m (the model is planar; this only makes it visible in 3D).
const BODY_HEIGHT_M: f64 = 0.1;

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

/// The channels of one run on a Foxglove [`Context`]: whatever sinks it has
/// (an MCAP file, a WebSocket server) get every message logged here.
pub struct Channels {
    scene: Scene,
    start_ns: u64,
    tf: Arc<RawChannel>,
    scene_ch: Arc<RawChannel>,
    events: Arc<RawChannel>,
    metrics: Arc<RawChannel>,
    sense: Vec<Arc<RawChannel>>,
    cmd: Vec<Arc<RawChannel>>,
    /// Each vehicle's index in the scene, by id.
    index: std::collections::HashMap<u32, usize>,
    /// The /tf and /scene messages, built once and updated in place each
    /// sample (no allocation per vehicle and sample).
    tf_msg: FrameTransforms,
    scene_msg: SceneUpdate,
    /// Neighbour lines not drawn this sample, kept for the next.
    spare_lines: Vec<LinePrimitive>,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Channels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Channels")
            .field("vehicles", &self.scene.ids.len())
            .field("start_ns", &self.start_ns)
            .finish_non_exhaustive()
    }
}

/// A channel of Foxglove schema `T` (protobuf), logged through [`log_proto`]:
/// encoded into one reused buffer rather than the SDK's per-message one,
/// which grows by steps for a 1 000-vehicle scene.
fn proto_channel<T: Encode>(
    ctx: &Arc<Context>,
    topic: &str,
) -> Result<Arc<RawChannel>, FoxgloveError> {
    ctx.channel_builder(topic)
        .message_encoding(T::get_message_encoding())
        .schema(T::get_schema())
        .build_raw()
}

fn log_proto(ch: &RawChannel, buf: &mut Vec<u8>, msg: &impl Encode, ns: u64) {
    buf.clear();
    if let Some(n) = msg.encoded_len() {
        buf.reserve(n);
    }
    if msg.encode(buf).is_ok() {
        ch.log_with_meta(buf, PartialMetadata::with_log_time(ns));
    }
}

fn json_channel(
    ctx: &Arc<Context>,
    topic: String,
    name: &str,
    schema: &'static str,
) -> Result<Arc<RawChannel>, FoxgloveError> {
    ctx.channel_builder(topic)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.as_bytes()))
        .build_raw()
}

/// A timestamp `t` simulated seconds after `start_ns`.
pub(crate) fn log_time_ns(start_ns: u64, t: f64) -> u64 {
    start_ns.saturating_add((t * 1e9).round().max(0.0) as u64)
}

fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn colour(hex: u32, a: f64) -> Color {
    let c = |s: u32| f64::from((hex >> s) & 0xff) / 255.0;
    Color {
        r: c(16),
        g: c(8),
        b: c(0),
        a,
    }
}

/// The web view's colours (Okabe–Ito): running blue, stale orange, gone grey, cut purple.
fn status_colour(s: VehicleStatus) -> Color {
    match s {
        VehicleStatus::Running => colour(0x0072B2, 1.0),
        VehicleStatus::Stale => colour(0xE69F00, 1.0),
        VehicleStatus::Gone => colour(0x8C8C8C, 0.6),
        VehicleStatus::Cut => colour(0xCC79A7, 1.0),
    }
}

fn status_name(s: VehicleStatus) -> &'static str {
    match s {
        VehicleStatus::Running => "running",
        VehicleStatus::Stale => "stale",
        VehicleStatus::Gone => "gone",
        VehicleStatus::Cut => "cut",
    }
}

fn at(x: f64, y: f64, z: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    })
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

impl Channels {
    /// Declares the run's channels on `ctx`; times count from `start_ns` (Unix ns).
    pub fn new(ctx: &Arc<Context>, scene: &Scene, start_ns: u64) -> Result<Self, FoxgloveError> {
        let mut sense = Vec::with_capacity(scene.ids.len());
        let mut cmd = Vec::with_capacity(scene.ids.len());
        for id in &scene.ids {
            let topic = |what| format!("/vehicle/{id}/{what}");
            sense.push(json_channel(
                ctx,
                topic("sense"),
                "scentswarm.Sense",
                SENSE_SCHEMA,
            )?);
            cmd.push(json_channel(
                ctx,
                topic("cmd"),
                "scentswarm.Cmd",
                CMD_SCHEMA,
            )?);
        }
        Ok(Self {
            scene: scene.clone(),
            start_ns,
            tf: proto_channel::<FrameTransforms>(ctx, "/tf")?,
            scene_ch: proto_channel::<SceneUpdate>(ctx, "/scene")?,
            events: proto_channel::<Log>(ctx, "/events")?,
            metrics: json_channel(ctx, "/metrics".into(), "scentswarm.Metrics", METRICS_SCHEMA)?,
            sense,
            cmd,
            tf_msg: FrameTransforms {
                transforms: scene.ids.iter().map(|&id| transform(id)).collect(),
            },
            scene_msg: SceneUpdate {
                deletions: Vec::new(),
                entities: std::iter::once(goal_entity(scene))
                    .chain(scene.ids.iter().map(|&id| vehicle_entity(scene, id)))
                    .collect(),
            },
            spare_lines: Vec::new(),
            index: scene
                .ids
                .iter()
                .enumerate()
                .map(|(k, id)| (*id, k))
                .collect(),
            buf: Vec::with_capacity(256),
        })
    }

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
        log_proto(&self.tf, &mut self.buf, &self.tf_msg, ns);
        self.update_scene(f, stamp);
        log_proto(&self.scene_ch, &mut self.buf, &self.scene_msg, ns);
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
            log_json(&self.sense[k], &mut self.buf, &sense, ns);
            let cmd = CmdMsg {
                tick: f.tick,
                t: f.t,
                u1: v.u[0],
                u2: v.u[1],
                lost: v.cmd_lost,
                status: v.status,
            };
            log_json(&self.cmd[k], &mut self.buf, &cmd, ns);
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
        log_json(&self.metrics, &mut self.buf, &metrics, ns);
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
        log_proto(&self.events, &mut self.buf, &msg, ns);
    }

    /// The vehicles' entities of this sample: timestamps, colours, status,
    /// and the line to the sensed neighbour.
    fn update_scene(&mut self, f: &SwarmFrame, stamp: Option<Timestamp>) {
        let d = self.scene.params.a_m;
        let (goal, vehicles) = self.scene_msg.entities.split_at_mut(1);
        goal[0].timestamp = stamp;
        for (e, v) in vehicles.iter_mut().zip(&f.vehicles) {
            e.timestamp = stamp;
            e.cylinders[0].color = Some(status_colour(v.status));
            if let Some(kv) = e.metadata.first_mut() {
                kv.value.clear();
                kv.value.push_str(status_name(v.status));
            }
            let to = v.neighbour.and_then(|n| {
                let k = self.index.get(&n).copied()?;
                f.vehicles.get(k)
            });
            match to {
                Some(j) => {
                    if e.lines.is_empty() {
                        e.lines
                            .push(self.spare_lines.pop().unwrap_or_else(neighbour_line));
                    }
                    // P_j in vehicle i's frame: R(−θ)(P_j − C_i).
                    let (s, c) = v.theta.sin_cos();
                    let (dx, dy) = (j.x_p - v.x_c, j.y_p - v.y_c);
                    e.lines[0].points[0].x = d;
                    let end = &mut e.lines[0].points[1];
                    end.x = c * dx + s * dy;
                    end.y = -s * dx + c * dy;
                }
                None => self.spare_lines.extend(e.lines.pop()),
            }
        }
    }
}

fn transform(id: u32) -> FrameTransform {
    FrameTransform {
        parent_frame_id: "world".into(),
        child_frame_id: format!("vehicle_{id}"),
        ..FrameTransform::default()
    }
}

/// The goal, in the world frame: a green sphere and its 2 m ring.
fn goal_entity(scene: &Scene) -> SceneEntity {
    let g = scene.goal;
    let ring = (0..=48)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 48.0;
            Point3 {
                x: 2.0 * a.cos(),
                y: 2.0 * a.sin(),
                z: 0.0,
            }
        })
        .collect();
    SceneEntity {
        frame_id: "world".into(),
        id: "goal".into(),
        spheres: vec![SpherePrimitive {
            pose: at(g.x, g.y, 0.1),
            size: Some(Vector3 {
                x: 0.3,
                y: 0.3,
                z: 0.3,
            }),
            color: Some(colour(0x009E73, 1.0)),
        }],
        lines: vec![LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: at(g.x, g.y, 0.0),
            thickness: 0.03,
            points: ring,
            color: Some(colour(0x009E73, 0.8)),
            ..LinePrimitive::default()
        }],
        metadata: vec![KeyValuePair {
            key: "what".into(),
            value: "the scent source, with a 2 m ring".into(),
        }],
        ..SceneEntity::default()
    }
}

/// The line from P to the sensed neighbour's P, in the vehicle's frame (its
/// far end set each sample).
fn neighbour_line() -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: at(0.0, 0.0, BODY_HEIGHT_M),
        thickness: 0.03,
        points: vec![Point3::default(), Point3::default()],
        color: Some(colour(0x56B4E9, 0.9)),
        ..LinePrimitive::default()
    }
}

/// A vehicle in its own frame: body disc, heading arrow and point P (the
/// colour, status and neighbour line are set each sample).
fn vehicle_entity(scene: &Scene, id: u32) -> SceneEntity {
    let r = scene.params.body_radius_m;
    let d = scene.params.a_m;
    let name = format!("vehicle_{id}");
    SceneEntity {
        frame_id: name.clone(),
        id: name,
        frame_locked: true,
        metadata: vec![KeyValuePair {
            key: "status".into(),
            value: String::with_capacity(8),
        }],
        cylinders: vec![CylinderPrimitive {
            pose: at(0.0, 0.0, BODY_HEIGHT_M / 2.0),
            size: Some(Vector3 {
                x: 2.0 * r,
                y: 2.0 * r,
                z: BODY_HEIGHT_M,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: None,
        }],
        arrows: vec![ArrowPrimitive {
            pose: at(0.0, 0.0, BODY_HEIGHT_M + 0.01),
            shaft_length: 0.7 * r,
            shaft_diameter: 0.05,
            head_length: 0.3 * r,
            head_diameter: 0.12,
            color: Some(colour(0xFFFFFF, 1.0)),
        }],
        spheres: vec![SpherePrimitive {
            pose: at(d, 0.0, BODY_HEIGHT_M),
            size: Some(Vector3 {
                x: 0.1,
                y: 0.1,
                z: 0.1,
            }),
            color: Some(colour(0x000000, 0.9)),
        }],
        ..SceneEntity::default()
    }
}

fn log_json(ch: &RawChannel, buf: &mut Vec<u8>, msg: &impl Serialize, ns: u64) {
    buf.clear();
    if serde_json::to_writer(&mut *buf, msg).is_ok() {
        ch.log_with_meta(buf, PartialMetadata::with_log_time(ns));
    }
}
