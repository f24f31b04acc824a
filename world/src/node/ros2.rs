//! The world as the ROS 2 node `scentswarm_world` (rmw_zenoh): each sample it
//! publishes `/clock` (simulated time), `/tf` (`map` → `vehicle_{id}` for
//! every vehicle, ground truth) and `/vehicle_{id}/odom` (the pose and the
//! held wheel command as a body twist); `/goal` once, latched. Each message is
//! built only while someone subscribes. It is a [`Recorder`], so it sees each
//! sample exactly when the run's records do.

use crate::engine::World;
use crate::record::Recorder;
use scentswarm_model::scenario::Scenario;
use scentswarm_net::ros2::{RosNode, RosPublisher};
use scentswarm_protocol::ros2::msg::{
    Clock, Header, Odometry, PointStamped, Pose, PoseWithCovariance, Quaternion, TfMessage, Time,
    Transform, TransformStamped, TwistWithCovariance, Vector3,
};
use scentswarm_protocol::ros2::{self, Qos, encode, twist_of, types};
use scentswarm_records::Event;
use std::io;

/// Depth of `/tf`, as tf2's broadcaster declares it.
const TF_DEPTH: u32 = 100;

/// The world's ROS 2 node and publishers.
pub(crate) struct Ros2World {
    _node: RosNode,
    clock: RosPublisher,
    tf: RosPublisher,
    odom: Vec<RosPublisher>,
    _goal: RosPublisher,
    frames: Vec<String>,
    wheel_base_m: f64,
}

impl std::fmt::Debug for Ros2World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Ros2World({} vehicles)", self.odom.len())
    }
}

fn header(stamp: Time, frame: &str) -> Header {
    Header {
        stamp,
        frame_id: frame.to_string(),
    }
}

/// Vehicle `i`'s ground-truth pose: the axle centre C and the heading.
fn pose_of(w: &World, i: usize) -> Pose {
    let p = w.poses()[i];
    Pose {
        position: Vector3 {
            x: p.x_c,
            y: p.y_c,
            z: 0.0,
        },
        orientation: Quaternion::yaw(p.theta),
    }
}

impl Ros2World {
    /// Declares the node on `domain` and publishes the goal.
    pub(crate) async fn new(
        session: &zenoh::Session,
        domain: u32,
        s: &Scenario,
    ) -> anyhow::Result<Self> {
        let mut node = RosNode::declare(session, domain, ros2::WORLD_NODE).await?;
        let clock = node
            .publisher("/clock", &types::CLOCK, Qos::reliable(10))
            .await?;
        let tf = node
            .publisher("/tf", &types::TF_MESSAGE, Qos::reliable(TF_DEPTH))
            .await?;
        let mut odom = Vec::with_capacity(s.vehicles.len());
        for v in &s.vehicles {
            let topic = ros2::vehicle_topic(v.id.0, "odom");
            odom.push(
                node.publisher(&topic, &types::ODOMETRY, Qos::reliable(10))
                    .await?,
            );
        }
        let mut goal = node
            .publisher("/goal", &types::POINT_STAMPED, Qos::latched(1))
            .await?;
        goal.put(encode(&PointStamped {
            header: header(Time::default(), ros2::MAP_FRAME),
            point: Vector3 {
                x: s.goal.x,
                y: s.goal.y,
                z: 0.0,
            },
        }));
        Ok(Self {
            _node: node,
            clock,
            tf,
            odom,
            _goal: goal,
            frames: s
                .vehicles
                .iter()
                .map(|v| ros2::vehicle_name(v.id.0))
                .collect(),
            wheel_base_m: s.params.wheel_base_m,
        })
    }

    fn odometry(&self, w: &World, i: usize, stamp: Time) -> Odometry {
        Odometry {
            header: header(stamp, ros2::MAP_FRAME),
            child_frame_id: self.frames[i].clone(),
            pose: PoseWithCovariance {
                pose: pose_of(w, i),
                covariance: [0.0; 36],
            },
            twist: TwistWithCovariance {
                twist: twist_of(w.held()[i], self.wheel_base_m),
                covariance: [0.0; 36],
            },
        }
    }

    fn tf(&self, w: &World, stamp: Time) -> TfMessage {
        TfMessage {
            transforms: (0..self.frames.len())
                .map(|i| {
                    let p = pose_of(w, i);
                    TransformStamped {
                        header: header(stamp, ros2::MAP_FRAME),
                        child_frame_id: self.frames[i].clone(),
                        transform: Transform {
                            translation: p.position,
                            rotation: p.orientation,
                        },
                    }
                })
                .collect(),
        }
    }
}

impl Recorder for Ros2World {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        let stamp = Time::of_seconds(w.time_s());
        if self.clock.is_watched() {
            self.clock.put(encode(&Clock { clock: stamp }));
        }
        if self.tf.is_watched() {
            let tf = self.tf(w, stamp);
            self.tf.put(encode(&tf));
        }
        for i in 0..self.odom.len() {
            if self.odom[i].is_watched() {
                let o = encode(&self.odometry(w, i, stamp));
                self.odom[i].put(o);
            }
        }
        Ok(())
    }

    fn event(&mut self, _: &Event) -> io::Result<()> {
        Ok(())
    }
}
