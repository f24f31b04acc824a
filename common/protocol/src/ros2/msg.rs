//! The messages, field for field as their `.msg` files declare them, and their
//! CDR: the 4-byte encapsulation header (`00 01 00 00`, little-endian CDR)
//! then the body, aligned from the body's start (what rmw_zenoh and Fast CDR
//! send). The decoder is strict: anything but one whole message is refused.

use byteorder::LittleEndian;
use serde::{Deserialize, Serialize, de::DeserializeOwned};
use serde_big_array::BigArray;

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `[0, 1e9)`.
    pub nanosec: u32,
}

impl Time {
    /// Simulated time `t` seconds (from 0), to the nanosecond.
    pub fn of_seconds(t: f64) -> Self {
        let ns = (t.max(0.0) * 1e9).round() as u64;
        Self {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Vector3` (and `Point`, the same fields).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// A turn of `theta` about z.
    pub fn yaw(theta: f64) -> Self {
        let half = 0.5 * theta;
        Self {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (a `Point`).
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// Pose.
    pub pose: Pose,
    /// Row-major 6×6 covariance (zero: ground truth).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s (body frame).
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// Twist.
    pub twist: Twist,
    /// Row-major 6×6 covariance.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the pose's frame (`map`).
    pub header: Header,
    /// The twist's frame (`vehicle_{id}`).
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Twist in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Parent → child.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `geometry_msgs/msg/PointStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The point (a `Point`).
    pub point: Vector3,
}

/// `rosgraph_msgs/msg/Clock`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// Simulated time.
    pub clock: Time,
}

/// `scentswarm_msgs/msg/Sense`: what a vehicle measured at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sense {
    /// Sample index.
    pub tick: u64,
    /// φ̃: bearing from the controlled point to the goal, vehicle frame, rad.
    pub goal_bearing: f64,
    /// Whether a neighbour was within sensing range.
    pub neighbour_seen: bool,
    /// r̃: range to it, m (0 when none was seen).
    pub neighbour_range: f64,
    /// α̃: its bearing, vehicle frame, rad (0 when none was seen).
    pub neighbour_bearing: f64,
}

/// The CDR encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why received bytes are not a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// Fewer than the 4 header bytes.
    #[error("{0} bytes: shorter than the 4-byte CDR encapsulation header")]
    NoHeader(usize),
    /// Not little-endian plain CDR.
    #[error("encapsulation header {0:02x?}: not little-endian CDR (00 01)")]
    Encapsulation([u8; 2]),
    /// The body does not decode.
    #[error("the CDR body does not decode: {0}")]
    Body(String),
    /// Bytes left after the message (beyond 4-byte alignment padding).
    #[error("{0} bytes left after the message")]
    Trailing(usize),
}

/// `msg` as CDR with its encapsulation header.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    match cdr_encoding::to_vec::<T, LittleEndian>(msg) {
        Ok(body) => out.extend_from_slice(&body),
        // Our messages hold only numbers, strings and sequences: CDR can
        // always write them.
        Err(e) => unreachable!("CDR cannot write a message of ours: {e}"),
    }
    out
}

/// One whole message from `bytes`, or why not.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::NoHeader(bytes.len()));
    }
    if bytes[..2] != CDR_LE[..2] {
        return Err(CdrError::Encapsulation([bytes[0], bytes[1]]));
    }
    let body = &bytes[4..];
    let (msg, used) = cdr_encoding::from_bytes::<T, LittleEndian>(body)
        .map_err(|e| CdrError::Body(e.to_string()))?;
    let left = body.len().saturating_sub(used);
    // Writers may pad the message to a multiple of 4 with zeros.
    if left > 3 || body[used.min(body.len())..].iter().any(|&b| b != 0) {
        return Err(CdrError::Trailing(left));
    }
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twist_is_52_bytes_and_round_trips() {
        let t = Twist {
            linear: Vector3 {
                x: 0.5,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: -0.25,
                ..Vector3::default()
            },
        };
        let b = encode(&t);
        assert_eq!(b.len(), 4 + 48);
        assert_eq!(&b[..4], &CDR_LE);
        assert_eq!(&b[4..12], &0.5f64.to_le_bytes());
        assert_eq!(decode::<Twist>(&b), Ok(t));
    }

    #[test]
    fn strings_and_alignment_follow_cdr() {
        // Header: sec, nanosec, then the string's length with its NUL, the
        // bytes, the NUL; the Point's float64 aligned to 8 from the body's start.
        let p = PointStamped {
            header: Header {
                stamp: Time { sec: 3, nanosec: 5 },
                frame_id: "map".into(),
            },
            point: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
        };
        let b = encode(&p);
        let body = &b[4..];
        assert_eq!(&body[..4], &3i32.to_le_bytes());
        assert_eq!(&body[4..8], &5u32.to_le_bytes());
        assert_eq!(&body[8..12], &4u32.to_le_bytes());
        assert_eq!(&body[12..16], b"map\0");
        assert_eq!(&body[16..24], &1.0f64.to_le_bytes());
        assert_eq!(body.len(), 16 + 24);
        assert_eq!(decode::<PointStamped>(&b), Ok(p));
    }

    #[test]
    fn bad_bytes_are_refused_with_a_reason() {
        let b = encode(&Twist::default());
        assert_eq!(decode::<Twist>(&b[..3]), Err(CdrError::NoHeader(3)));
        assert!(matches!(decode::<Twist>(&b[..40]), Err(CdrError::Body(_))));
        let mut be = b.clone();
        be[1] = 0x00;
        assert_eq!(decode::<Twist>(&be), Err(CdrError::Encapsulation([0, 0])));
        let mut long = b.clone();
        long.extend_from_slice(&[0; 8]);
        assert_eq!(decode::<Twist>(&long), Err(CdrError::Trailing(8)));
        let mut padded = b;
        padded.extend_from_slice(&[0; 2]);
        assert!(decode::<Twist>(&padded).is_ok());
    }

    #[test]
    fn time_of_seconds() {
        assert_eq!(
            Time::of_seconds(12.5),
            Time {
                sec: 12,
                nanosec: 500_000_000
            }
        );
        assert_eq!(Time::of_seconds(-1.0), Time::default());
    }
}
