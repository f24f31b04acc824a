//! `/scene` (`foxglove.SceneUpdate`) encoded from parts made once.
//!
//! A protobuf message is its fields' encodings one after another, in tag
//! order, and a vehicle's entity changes little from sample to sample: its
//! timestamp (the sample's, the same for every entity), its status (the disc's
//! colour and the `status` metadata: one of four) and the line to its sensed
//! neighbour. So every other field is encoded once, by the Foxglove schemas'
//! own encoder, each status's fields once, and a sample's message is those
//! bytes put together around the timestamp and the lines. Encoding the whole
//! `SceneUpdate` anew each sample (nested lengths computed again at every
//! level) cost about 1 µs per vehicle-sample at 1 000 vehicles; the tests
//! check these bytes against that encoding for every status and line.

use foxglove::Encode;
use foxglove::schemas::{
    ArrowPrimitive, Color, CylinderPrimitive, KeyValuePair, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SpherePrimitive, Timestamp, Vector3, line_primitive,
};
use scentswarm_protocol::{Scene, SwarmFrame, VehicleStatus};
use std::collections::HashMap;

/// The four statuses, in the order of the parts kept per status.
const STATUSES: [VehicleStatus; 4] = [
    VehicleStatus::Running,
    VehicleStatus::Stale,
    VehicleStatus::Gone,
    VehicleStatus::Cut,
];

fn status_index(s: VehicleStatus) -> usize {
    match s {
        VehicleStatus::Running => 0,
        VehicleStatus::Stale => 1,
        VehicleStatus::Gone => 2,
        VehicleStatus::Cut => 3,
    }
}

/// The encoding of `e`'s fields that are set (appended to `out`).
fn fields(e: &SceneEntity, out: &mut Vec<u8>) {
    // Encoding into a Vec cannot run out of room.
    let _ = e.encode(out);
}

fn fields_of(e: &SceneEntity) -> Vec<u8> {
    let mut out = Vec::new();
    fields(e, &mut out);
    out
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// `SceneUpdate.entities` is field 2, length-delimited.
const ENTITIES_KEY: u8 = (2 << 3) | 2;

/// The parts of a run's `/scene` message (see the module's text).
#[derive(Debug)]
pub(super) struct SceneParts {
    /// The goal's entity but its timestamp.
    goal: Vec<u8>,
    /// Each vehicle's `frame_id`, `id` and `frame_locked` (fields 2, 3, 5).
    names: Vec<Vec<u8>>,
    /// The `status` metadata (field 6) per status.
    metadata: [Vec<u8>; 4],
    /// Heading arrow and point P (fields 7 and 9), the same for every vehicle.
    shapes: Vec<u8>,
    /// The body disc (field 10) per status.
    bodies: [Vec<u8>; 4],
    /// An entity holding only the neighbour line, its far end set per vehicle.
    line: SceneEntity,
    /// Offset of P along the heading, where the line starts, m.
    a_m: f64,
    entity: Vec<u8>,
}

impl SceneParts {
    /// The parts of `scene`'s message.
    pub fn new(scene: &Scene) -> Self {
        let vehicles: Vec<SceneEntity> = scene
            .ids
            .iter()
            .map(|&id| vehicle_entity(scene, id))
            .collect();
        Self::of(
            &goal_entity(scene),
            &vehicles,
            neighbour_line(),
            scene.params.a_m,
        )
    }

    /// The parts of a scene whose goal entity is `goal` and whose vehicles'
    /// entities are `vehicles` (status, timestamp and lines unset), and whose
    /// neighbour line is `line`, starting `a_m` along the heading.
    fn of(goal: &SceneEntity, vehicles: &[SceneEntity], line: LinePrimitive, a_m: f64) -> Self {
        let mut goal = goal.clone();
        goal.timestamp = None;
        let template = vehicles.first().cloned().unwrap_or_default();
        let per_status = |f: &dyn Fn(&mut SceneEntity, VehicleStatus)| {
            STATUSES.map(|s| {
                let mut e = SceneEntity::default();
                f(&mut e, s);
                fields_of(&e)
            })
        };
        Self {
            goal: fields_of(&goal),
            names: vehicles
                .iter()
                .map(|v| {
                    fields_of(&SceneEntity {
                        frame_id: v.frame_id.clone(),
                        id: v.id.clone(),
                        frame_locked: v.frame_locked,
                        ..SceneEntity::default()
                    })
                })
                .collect(),
            metadata: per_status(&|e, s| {
                e.metadata = template.metadata.clone();
                if let Some(kv) = e.metadata.first_mut() {
                    kv.value = status_name(s).to_string();
                }
            }),
            shapes: fields_of(&SceneEntity {
                arrows: template.arrows.clone(),
                spheres: template.spheres.clone(),
                ..SceneEntity::default()
            }),
            bodies: per_status(&|e, s| {
                e.cylinders = template.cylinders.clone();
                if let Some(c) = e.cylinders.first_mut() {
                    c.color = Some(status_colour(s));
                }
            }),
            line: SceneEntity {
                lines: vec![line],
                ..SceneEntity::default()
            },
            a_m,
            entity: Vec::with_capacity(512),
        }
    }

    /// Sample `f`'s `SceneUpdate`, stamped `stamp`, into `out` (cleared);
    /// `index` gives each vehicle's place in `f` by id.
    pub fn encode(
        &mut self,
        f: &SwarmFrame,
        stamp: Timestamp,
        index: &HashMap<u32, usize>,
        out: &mut Vec<u8>,
    ) {
        out.clear();
        let stamp = fields_of(&SceneEntity {
            timestamp: Some(stamp),
            ..SceneEntity::default()
        });
        let e = &mut self.entity;
        e.clear();
        e.extend_from_slice(&stamp);
        e.extend_from_slice(&self.goal);
        out.push(ENTITIES_KEY);
        varint(out, e.len() as u64);
        out.extend_from_slice(e);
        for (v, names) in f.vehicles.iter().zip(&self.names) {
            let k = status_index(v.status);
            e.clear();
            e.extend_from_slice(&stamp);
            e.extend_from_slice(names);
            e.extend_from_slice(&self.metadata[k]);
            e.extend_from_slice(&self.shapes);
            e.extend_from_slice(&self.bodies[k]);
            let to = v
                .neighbour
                .and_then(|n| index.get(&n).and_then(|&j| f.vehicles.get(j)));
            if let Some(j) = to {
                // P_j in vehicle i's frame: R(−θ)(P_j − C_i).
                let (s, c) = v.theta.sin_cos();
                let (dx, dy) = (j.x_p - v.x_c, j.y_p - v.y_c);
                let points = &mut self.line.lines[0].points;
                points[0].x = self.a_m;
                points[1].x = c * dx + s * dy;
                points[1].y = -s * dx + c * dy;
                fields(&self.line, e);
            }
            out.push(ENTITIES_KEY);
            varint(out, e.len() as u64);
            out.extend_from_slice(e);
        }
    }
}

/// Height of a body cylinder, m (the model is planar; this only makes it visible in 3D).
const BODY_HEIGHT_M: f64 = 0.1;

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

pub(super) fn status_name(s: VehicleStatus) -> &'static str {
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

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;
    use foxglove::schemas::SceneUpdate;
    use scentswarm_model::scenario::builtin;
    use scentswarm_model::sensing::Measurement;
    use scentswarm_protocol::SwarmVehicle;

    /// The whole SceneUpdate built as a struct and encoded anew (what
    /// `/scene` was before its parts were kept), updated for sample `f`.
    fn reference(
        msg: &mut SceneUpdate,
        scene: &Scene,
        f: &SwarmFrame,
        stamp: Timestamp,
    ) -> Vec<u8> {
        let index: HashMap<u32, usize> = f
            .vehicles
            .iter()
            .enumerate()
            .map(|(k, v)| (v.id, k))
            .collect();
        let (goal, vehicles) = msg.entities.split_at_mut(1);
        goal[0].timestamp = Some(stamp);
        for (e, v) in vehicles.iter_mut().zip(&f.vehicles) {
            e.timestamp = Some(stamp);
            e.cylinders[0].color = Some(status_colour(v.status));
            e.metadata[0].value = status_name(v.status).to_string();
            e.lines.clear();
            if let Some(j) = v
                .neighbour
                .and_then(|n| index.get(&n))
                .map(|&k| &f.vehicles[k])
            {
                let mut line = neighbour_line();
                let (s, c) = v.theta.sin_cos();
                let (dx, dy) = (j.x_p - v.x_c, j.y_p - v.y_c);
                line.points[0].x = scene.params.a_m;
                line.points[1].x = c * dx + s * dy;
                line.points[1].y = -s * dx + c * dy;
                e.lines.push(line);
            }
        }
        let mut out = Vec::new();
        msg.encode(&mut out).expect("encodes");
        out
    }

    #[test]
    fn the_parts_make_the_same_bytes_as_the_whole_message_for_every_status_and_line() {
        let scene = Scene::of(&builtin::random(40).expect("random"));
        let vehicles: Vec<SceneEntity> = scene
            .ids
            .iter()
            .map(|&id| vehicle_entity(&scene, id))
            .collect();
        let mut parts = SceneParts::new(&scene);
        let mut msg = SceneUpdate {
            deletions: Vec::new(),
            entities: std::iter::once(goal_entity(&scene))
                .chain(vehicles)
                .collect(),
        };
        let index: HashMap<u32, usize> = scene
            .ids
            .iter()
            .enumerate()
            .map(|(k, id)| (*id, k))
            .collect();
        let mut out = Vec::new();
        for tick in 0..30u64 {
            let x = |i: usize| ((i as u64 * 7 + tick * 3) as f64 * 0.91).sin() * 30.0;
            let f = SwarmFrame {
                tick,
                t: tick as f64,
                vehicles: scene
                    .ids
                    .iter()
                    .enumerate()
                    .map(|(i, &id)| SwarmVehicle {
                        id,
                        x_c: x(i),
                        y_c: x(i + 1),
                        theta: x(i + 2),
                        x_p: x(i + 3),
                        y_p: if i % 11 == 0 { 0.0 } else { x(i + 4) },
                        u: [0.0; 2],
                        // None, a vehicle, itself's neighbour, or an id not in the run.
                        neighbour: match (i as u64 + tick) % 4 {
                            0 => None,
                            1 => Some(scene.ids[(i + 1) % scene.ids.len()]),
                            2 => Some(id),
                            _ => Some(9_999),
                        },
                        sense: Measurement {
                            goal_bearing: 0.0,
                            contact: None,
                        },
                        status: STATUSES[(i + tick as usize) % 4],
                        sense_lost: false,
                        cmd_lost: false,
                    })
                    .collect(),
            };
            let stamp = Timestamp::new(1_700_000_000 + tick as u32, (tick as u32) * 1_000);
            parts.encode(&f, stamp, &index, &mut out);
            let want = reference(&mut msg, &scene, &f, stamp);
            assert!(
                out == want,
                "sample {tick}: the parts' bytes differ from the whole message's"
            );
            let back = SceneUpdate::decode(&out[..]).expect("decodes");
            assert_eq!(back.entities.len(), scene.ids.len() + 1);
        }
    }
}
