//! The swarm as a ROS 2 graph over rmw_zenoh: the one module that owns the
//! mapping from our run to what ROS 2 sees. Pure data, no network:
//!
//! - [`names`]: topic key expressions, liveliness tokens, QoS strings, entity
//!   GIDs and the attachment every sample carries, as rmw_zenoh's design
//!   document (`docs/design.md` of ros2/rmw_zenoh, rolling, 2025) and its
//!   `liveliness_utils.cpp` / `attachment_helpers.cpp` define them;
//! - [`types`]: the message types we speak, their type descriptions and their
//!   RIHS01 hashes, computed as `rosidl_generator_type_description` does;
//! - [`msg`]: the messages themselves, in CDR (little endian, with the
//!   4-byte encapsulation header), and the strict decoder for what we receive;
//! - [`drive`]: a Twist as wheel speeds and back (the paper's wheel base).
//!
//! The network half (declaring nodes, publishers and tokens) is
//! `scentswarm_net::ros2`.

pub mod drive;
pub mod msg;
pub mod names;
pub mod types;

pub use drive::{TwistRefusal, twist_of, wheels_of};
pub use msg::{CdrError, decode, encode};
pub use names::{Attachment, EntityKind, Qos, gid_of};
pub use types::RosType;

/// The default ROS domain (`ROS_DOMAIN_ID` unset).
pub const DEFAULT_DOMAIN: u32 = 0;

/// The largest domain id ROS 2 allows (`RCL_DEFAULT_DOMAIN_ID` limits: 0–232).
pub const MAX_DOMAIN: u32 = 232;

/// The world's node name.
pub const WORLD_NODE: &str = "scentswarm_world";

/// The fixed frame every pose is in.
pub const MAP_FRAME: &str = "map";

/// Vehicle `id`'s node name and its frame (`vehicle_3`).
pub fn vehicle_name(id: u32) -> String {
    format!("vehicle_{id}")
}

/// Vehicle `id`'s topic `leaf` (`/vehicle_3/odom`).
pub fn vehicle_topic(id: u32, leaf: &str) -> String {
    format!("/vehicle_{id}/{leaf}")
}

/// Whether a process is also a ROS 2 node, and on which domain: the flags
/// `--ros2 on|off` and `--ros2-domain N` of the world, the agent and `up`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct Ros2Args {
    /// Also be a ROS 2 node over rmw_zenoh (on or off): the world publishes
    /// /clock, /tf, /goal and /vehicle_{id}/odom, each agent
    /// /vehicle_{id}/cmd_vel and /vehicle_{id}/sense.
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value = "on", value_name = "on|off", action = clap::ArgAction::Set,
            value_parser = clap::builder::BoolishValueParser::new())
    )]
    pub ros2: bool,
    /// The ROS domain (the ROS_DOMAIN_ID of the ROS 2 nodes that should see the run).
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value_t = DEFAULT_DOMAIN,
            value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_DOMAIN)))
    )]
    pub ros2_domain: u32,
}

impl Default for Ros2Args {
    fn default() -> Self {
        Self {
            ros2: true,
            ros2_domain: DEFAULT_DOMAIN,
        }
    }
}

impl Ros2Args {
    /// The domain, if the process is a ROS 2 node.
    pub fn domain(&self) -> Option<u32> {
        self.ros2.then_some(self.ros2_domain)
    }

    /// The flags that parse back into these.
    pub fn to_args(&self) -> Vec<String> {
        vec![
            "--ros2".into(),
            if self.ros2 { "on" } else { "off" }.into(),
            "--ros2-domain".into(),
            self.ros2_domain.to_string(),
        ]
    }
}
