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
use foxglove::{Channel, Context, FoxgloveError, PartialMetadata, RawChannel, Schema};
use scentswarm_common::protocol::{Frame, FrameMetrics, FrameVehicle, Scene, VehicleStatus};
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
    tf: Channel<FrameTransforms>,
    scene_ch: Channel<SceneUpdate>,
    events: Channel<Log>,
    metrics: Arc<RawChannel>,
    sense: Vec<Arc<RawChannel>>,
    cmd: Vec<Arc<RawChannel>>,
    frame_names: Vec<String>,
    /// Each vehicle's index in the scene, by id.
    index: std::collections::HashMap<u32, usize>,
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
pub fn log_time_ns(start_ns: u64, t: f64) -> u64 {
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
pub fn yaw(theta: f64) -> Quaternion {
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
            tf: ctx.channel_builder("/tf").build(),
            scene_ch: ctx.channel_builder("/scene").build(),
            events: ctx.channel_builder("/events").build(),
            metrics: json_channel(ctx, "/metrics".into(), "scentswarm.Metrics", METRICS_SCHEMA)?,
            sense,
            cmd,
            frame_names: scene.ids.iter().map(|id| format!("vehicle_{id}")).collect(),
            index: scene
                .ids
                .iter()
                .enumerate()
                .map(|(k, id)| (*id, k))
                .collect(),
            buf: Vec::with_capacity(256),
        })
    }

    /// The start of the run, Unix ns.
    pub fn start_ns(&self) -> u64 {
        self.start_ns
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

    /// Logs one sample on every channel but `/events`.
    pub fn frame(&mut self, f: &Frame) {
        let ns = log_time_ns(self.start_ns, f.t);
        let meta = || PartialMetadata::with_log_time(ns);
        let stamp = Some(timestamp(ns));
        let transforms = f
            .vehicles
            .iter()
            .enumerate()
            .map(|(k, v)| FrameTransform {
                timestamp: stamp,
                parent_frame_id: "world".into(),
                child_frame_id: self.frame_name(k, v.id),
                translation: Some(Vector3 {
                    x: v.x_c,
                    y: v.y_c,
                    z: 0.0,
                }),
                rotation: Some(yaw(v.theta)),
            })
            .collect();
        self.tf
            .log_with_meta(&FrameTransforms { transforms }, meta());
        let mut entities = Vec::with_capacity(f.vehicles.len() + 1);
        entities.push(self.goal_entity(stamp));
        for (k, v) in f.vehicles.iter().enumerate() {
            entities.push(self.vehicle_entity(k, v, f, stamp));
        }
        self.scene_ch.log_with_meta(
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
            meta(),
        );
        for (k, v) in f.vehicles.iter().enumerate() {
            let Some(k) = self.slot(k, v.id) else {
                continue;
            };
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
        let m = FrameMetrics::of(f, &self.scene);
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
        self.log_line(ns, severity, text, kind, "events.jsonl", line);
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
        self.events
            .log_with_meta(&msg, PartialMetadata::with_log_time(ns));
    }

    /// The scene slot of the vehicle at position `k` with `id` (its position
    /// when the frame is in scenario order, as the world sends it).
    fn slot(&self, k: usize, id: u32) -> Option<usize> {
        if self.scene.ids.get(k) == Some(&id) {
            Some(k)
        } else {
            self.index.get(&id).copied()
        }
    }

    fn frame_name(&self, k: usize, id: u32) -> String {
        match self.slot(k, id) {
            Some(k) => self.frame_names[k].clone(),
            None => format!("vehicle_{id}"),
        }
    }

    fn goal_entity(&self, stamp: Option<Timestamp>) -> SceneEntity {
        let g = self.scene.goal;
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
            timestamp: stamp,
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

    /// A vehicle in its own frame: body disc, heading arrow, point P, and a
    /// line from P to the sensed neighbour's P.
    fn vehicle_entity(
        &self,
        k: usize,
        v: &FrameVehicle,
        f: &Frame,
        stamp: Option<Timestamp>,
    ) -> SceneEntity {
        let r = self.scene.params.body_radius_m;
        let d = self.scene.params.a_m;
        let name = self.frame_name(k, v.id);
        let mut lines = Vec::new();
        if let Some(j) = v.neighbour.and_then(|n| self.neighbour_of(f, n)) {
            // P_j in vehicle i's frame: R(−θ)(P_j − C_i).
            let (s, c) = v.theta.sin_cos();
            let (dx, dy) = (j.x_p - v.x_c, j.y_p - v.y_c);
            lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineList as i32,
                pose: at(0.0, 0.0, BODY_HEIGHT_M),
                thickness: 0.03,
                points: vec![
                    Point3 {
                        x: d,
                        y: 0.0,
                        z: 0.0,
                    },
                    Point3 {
                        x: c * dx + s * dy,
                        y: -s * dx + c * dy,
                        z: 0.0,
                    },
                ],
                color: Some(colour(0x56B4E9, 0.9)),
                ..LinePrimitive::default()
            });
        }
        SceneEntity {
            timestamp: stamp,
            frame_id: name.clone(),
            id: name,
            frame_locked: true,
            metadata: vec![KeyValuePair {
                key: "status".into(),
                value: status_name(v.status).into(),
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
                color: Some(status_colour(v.status)),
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
            lines,
            ..SceneEntity::default()
        }
    }

    fn neighbour_of<'f>(&self, f: &'f Frame, id: u32) -> Option<&'f FrameVehicle> {
        let k = self.index.get(&id).copied()?;
        match f.vehicles.get(k) {
            Some(v) if v.id == id => Some(v),
            _ => f.vehicles.iter().find(|v| v.id == id),
        }
    }
}

fn log_json(ch: &RawChannel, buf: &mut Vec<u8>, msg: &impl Serialize, ns: u64) {
    buf.clear();
    if serde_json::to_writer(&mut *buf, msg).is_ok() {
        ch.log_with_meta(buf, PartialMetadata::with_log_time(ns));
    }
}
