//! The ROS 2 message types we speak: their type descriptions (the fields of
//! each `.msg`) and RIHS01 hashes (REP-2016), computed as
//! `rosidl_generator_type_description` computes them: SHA-256 of the JSON of
//! the type's description and every type it refers to (sorted by name,
//! default values left out), printed by Python's `json.dumps` defaults.

use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::sync::OnceLock;

/// A field's type, as `type_description_interfaces/msg/FieldType` numbers it.
#[derive(Debug, Clone, Copy)]
pub enum Field {
    /// A nested message.
    Nested(&'static str),
    /// An unbounded sequence of nested messages (`T[]`).
    NestedSequence(&'static str),
    /// A primitive (`FieldType` id: int32 6, uint32 7, uint64 9, float64 11,
    /// bool 15, string 17).
    Primitive(u8),
    /// A fixed array of a primitive (`float64[36]`).
    PrimitiveArray(u8, u32),
}

/// `FieldType` ids of the primitives we use.
pub mod id {
    /// int32.
    pub const INT32: u8 = 6;
    /// uint32.
    pub const UINT32: u8 = 7;
    /// uint64.
    pub const UINT64: u8 = 9;
    /// float64.
    pub const FLOAT64: u8 = 11;
    /// bool.
    pub const BOOLEAN: u8 = 15;
    /// string.
    pub const STRING: u8 = 17;
}

impl Field {
    /// (type_id, capacity, nested type name).
    fn describe(&self) -> (u32, u32, &'static str) {
        // FieldType: +48 for a fixed array, +144 for an unbounded sequence.
        match *self {
            Field::Nested(t) => (1, 0, t),
            Field::NestedSequence(t) => (1 + 144, 0, t),
            Field::Primitive(p) => (u32::from(p), 0, ""),
            Field::PrimitiveArray(p, n) => (u32::from(p) + 48, n, ""),
        }
    }
}

/// A message type's description: its full name and fields in order.
#[derive(Debug)]
pub struct Description {
    /// `package/msg/Name`.
    pub name: &'static str,
    /// (field name, type), in the `.msg` file's order.
    pub fields: &'static [(&'static str, Field)],
}

use Field::*;
use id::*;

/// Every type we speak or that one of them refers to.
pub static DESCRIPTIONS: &[Description] = &[
    Description {
        name: "builtin_interfaces/msg/Time",
        fields: &[("sec", Primitive(INT32)), ("nanosec", Primitive(UINT32))],
    },
    Description {
        name: "std_msgs/msg/Header",
        fields: &[
            ("stamp", Nested("builtin_interfaces/msg/Time")),
            ("frame_id", Primitive(STRING)),
        ],
    },
    Description {
        name: "std_msgs/msg/String",
        fields: &[("data", Primitive(STRING))],
    },
    Description {
        name: "geometry_msgs/msg/Vector3",
        fields: &[
            ("x", Primitive(FLOAT64)),
            ("y", Primitive(FLOAT64)),
            ("z", Primitive(FLOAT64)),
        ],
    },
    Description {
        name: "geometry_msgs/msg/Point",
        fields: &[
            ("x", Primitive(FLOAT64)),
            ("y", Primitive(FLOAT64)),
            ("z", Primitive(FLOAT64)),
        ],
    },
    Description {
        name: "geometry_msgs/msg/Quaternion",
        fields: &[
            ("x", Primitive(FLOAT64)),
            ("y", Primitive(FLOAT64)),
            ("z", Primitive(FLOAT64)),
            ("w", Primitive(FLOAT64)),
        ],
    },
    Description {
        name: "geometry_msgs/msg/Pose",
        fields: &[
            ("position", Nested("geometry_msgs/msg/Point")),
            ("orientation", Nested("geometry_msgs/msg/Quaternion")),
        ],
    },
    Description {
        name: "geometry_msgs/msg/PoseWithCovariance",
        fields: &[
            ("pose", Nested("geometry_msgs/msg/Pose")),
            ("covariance", PrimitiveArray(FLOAT64, 36)),
        ],
    },
    Description {
        name: "geometry_msgs/msg/Twist",
        fields: &[
            ("linear", Nested("geometry_msgs/msg/Vector3")),
            ("angular", Nested("geometry_msgs/msg/Vector3")),
        ],
    },
    Description {
        name: "geometry_msgs/msg/TwistWithCovariance",
        fields: &[
            ("twist", Nested("geometry_msgs/msg/Twist")),
            ("covariance", PrimitiveArray(FLOAT64, 36)),
        ],
    },
    Description {
        name: "geometry_msgs/msg/Transform",
        fields: &[
            ("translation", Nested("geometry_msgs/msg/Vector3")),
            ("rotation", Nested("geometry_msgs/msg/Quaternion")),
        ],
    },
    Description {
        name: "geometry_msgs/msg/TransformStamped",
        fields: &[
            ("header", Nested("std_msgs/msg/Header")),
            ("child_frame_id", Primitive(STRING)),
            ("transform", Nested("geometry_msgs/msg/Transform")),
        ],
    },
    Description {
        name: "geometry_msgs/msg/PointStamped",
        fields: &[
            ("header", Nested("std_msgs/msg/Header")),
            ("point", Nested("geometry_msgs/msg/Point")),
        ],
    },
    Description {
        name: "nav_msgs/msg/Odometry",
        fields: &[
            ("header", Nested("std_msgs/msg/Header")),
            ("child_frame_id", Primitive(STRING)),
            ("pose", Nested("geometry_msgs/msg/PoseWithCovariance")),
            ("twist", Nested("geometry_msgs/msg/TwistWithCovariance")),
        ],
    },
    Description {
        name: "tf2_msgs/msg/TFMessage",
        fields: &[(
            "transforms",
            NestedSequence("geometry_msgs/msg/TransformStamped"),
        )],
    },
    Description {
        name: "rosgraph_msgs/msg/Clock",
        fields: &[("clock", Nested("builtin_interfaces/msg/Time"))],
    },
    // Ours: deploy/ros2/scentswarm_msgs/msg/Sense.msg, field for field.
    Description {
        name: "scentswarm_msgs/msg/Sense",
        fields: &[
            ("tick", Primitive(UINT64)),
            ("goal_bearing", Primitive(FLOAT64)),
            ("neighbour_seen", Primitive(BOOLEAN)),
            ("neighbour_range", Primitive(FLOAT64)),
            ("neighbour_bearing", Primitive(FLOAT64)),
        ],
    },
];

fn description(name: &str) -> &'static Description {
    DESCRIPTIONS
        .iter()
        .find(|d| d.name == name)
        .unwrap_or_else(|| unreachable!("{name} is not in DESCRIPTIONS"))
}

/// Every type `name` refers to, however deeply, without itself.
fn referenced(name: &str, into: &mut Vec<&'static str>) {
    for (_, f) in description(name).fields {
        if let Nested(t) | NestedSequence(t) = f
            && !into.contains(t)
        {
            into.push(t);
            referenced(t, into);
        }
    }
}

fn json_of(d: &Description, out: &mut String) {
    let _ = write!(out, "{{\"type_name\": \"{}\", \"fields\": [", d.name);
    for (k, (name, f)) in d.fields.iter().enumerate() {
        let (type_id, capacity, nested) = f.describe();
        if k > 0 {
            out.push_str(", ");
        }
        let _ = write!(
            out,
            "{{\"name\": \"{name}\", \"type\": {{\"type_id\": {type_id}, \"capacity\": {capacity}, \
             \"string_capacity\": 0, \"nested_type_name\": \"{nested}\"}}}}"
        );
    }
    out.push_str("]}");
}

/// The JSON that is hashed: the type's description, then those it refers to.
pub fn hashed_json(name: &str) -> String {
    let mut refs = Vec::new();
    referenced(name, &mut refs);
    refs.sort_unstable();
    let mut out = String::from("{\"type_description\": ");
    json_of(description(name), &mut out);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (k, r) in refs.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        json_of(description(r), &mut out);
    }
    out.push_str("]}");
    out
}

/// `RIHS01_` and the hex SHA-256 of [`hashed_json`].
pub fn rihs01(name: &str) -> String {
    let digest = Sha256::digest(hashed_json(name).as_bytes());
    let mut hex = String::with_capacity(7 + 64);
    hex.push_str("RIHS01_");
    for b in digest {
        let _ = write!(hex, "{b:02x}");
    }
    hex
}

/// A message type on a topic: its name, DDS name and hash (computed once).
#[derive(Debug)]
pub struct RosType {
    /// `package/msg/Name`.
    pub name: &'static str,
    hash: OnceLock<String>,
}

impl RosType {
    const fn new(name: &'static str) -> Self {
        Self {
            name,
            hash: OnceLock::new(),
        }
    }

    /// The DDS type name in keys and tokens: `package::msg::dds_::Name_`.
    pub fn dds_name(&self) -> String {
        match self.name.rsplit_once('/') {
            Some((pkg_msg, leaf)) => format!("{}::dds_::{leaf}_", pkg_msg.replace('/', "::")),
            None => self.name.to_string(),
        }
    }

    /// Its RIHS01 hash.
    pub fn hash(&self) -> &str {
        self.hash.get_or_init(|| rihs01(self.name))
    }

    #[cfg(test)]
    pub(crate) fn std_string_for_tests() -> Self {
        Self::new("std_msgs/msg/String")
    }
}

/// `tf2_msgs/msg/TFMessage` (`/tf`).
pub static TF_MESSAGE: RosType = RosType::new("tf2_msgs/msg/TFMessage");
/// `nav_msgs/msg/Odometry` (`/vehicle_{id}/odom`).
pub static ODOMETRY: RosType = RosType::new("nav_msgs/msg/Odometry");
/// `geometry_msgs/msg/PointStamped` (`/goal`).
pub static POINT_STAMPED: RosType = RosType::new("geometry_msgs/msg/PointStamped");
/// `rosgraph_msgs/msg/Clock` (`/clock`).
pub static CLOCK: RosType = RosType::new("rosgraph_msgs/msg/Clock");
/// `geometry_msgs/msg/Twist` (`/vehicle_{id}/cmd_vel`).
pub static TWIST: RosType = RosType::new("geometry_msgs/msg/Twist");
/// `scentswarm_msgs/msg/Sense` (`/vehicle_{id}/sense`).
pub static SENSE: RosType = RosType::new("scentswarm_msgs/msg/Sense");

#[cfg(test)]
mod tests {
    use super::*;

    /// ROS 2 Jazzy's own hashes, from the type description files it installs
    /// (`share/<package>/msg/<Name>.json`, field `type_hashes`).
    const JAZZY: &[(&str, &str)] = &[
        (
            "builtin_interfaces/msg/Time",
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
        ),
        (
            "std_msgs/msg/String",
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
        ),
        (
            "geometry_msgs/msg/Twist",
            "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
        ),
        (
            "nav_msgs/msg/Odometry",
            "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
        ),
        (
            "tf2_msgs/msg/TFMessage",
            "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
        ),
        (
            "rosgraph_msgs/msg/Clock",
            "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
        ),
    ];

    #[test]
    fn hashes_are_ros_2_jazzys() {
        for (name, want) in JAZZY {
            assert_eq!(rihs01(name), *want, "{name}");
        }
    }

    /// The package a ROS 2 user builds with colcon declares the same fields.
    #[test]
    fn sense_is_the_msg_file() {
        let file = include_str!("../../../../deploy/ros2/scentswarm_msgs/msg/Sense.msg");
        let fields: Vec<(String, String)> = file
            .lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut w = l.split_whitespace();
                let (t, n) = (w.next().unwrap_or(""), w.next().unwrap_or(""));
                (t.to_string(), n.to_string())
            })
            .collect();
        let ours: Vec<(String, String)> = description("scentswarm_msgs/msg/Sense")
            .fields
            .iter()
            .map(|(n, f)| {
                let t = match f {
                    Primitive(UINT64) => "uint64",
                    Primitive(FLOAT64) => "float64",
                    Primitive(BOOLEAN) => "bool",
                    other => unreachable!("{other:?} is not in Sense"),
                };
                (t.to_string(), n.to_string())
            })
            .collect();
        assert_eq!(fields, ours);
    }

    #[test]
    fn dds_names() {
        assert_eq!(TWIST.dds_name(), "geometry_msgs::msg::dds_::Twist_");
        assert_eq!(SENSE.dds_name(), "scentswarm_msgs::msg::dds_::Sense_");
    }

    #[test]
    fn every_nested_type_is_described() {
        for d in DESCRIPTIONS {
            let mut refs = Vec::new();
            referenced(d.name, &mut refs); // panics on a missing one
            assert!(!refs.contains(&d.name));
        }
    }
}
