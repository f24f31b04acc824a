//! rmw_zenoh's names: the key expression of a topic, the liveliness token of a
//! node or an entity, the compact QoS string, the entity's GID and the
//! attachment of each sample.

use super::types::RosType;

/// What a liveliness token announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// A message publisher (`MP`).
    Publisher,
    /// A message subscription (`MS`).
    Subscription,
}

impl EntityKind {
    fn code(self) -> &'static str {
        match self {
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
        }
    }
}

/// The QoS we declare: the policies that differ between our topics. Deadline,
/// lifespan and liveliness stay at rmw_zenoh's defaults (infinite, automatic),
/// so their fields of the string are empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliable (`true`) or best effort.
    pub reliable: bool,
    /// Transient local: late joiners get the last `depth` samples.
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl Qos {
    /// Reliable, volatile, keep last `depth` (rclcpp's default profile has 10).
    pub const fn reliable(depth: u32) -> Self {
        Self {
            reliable: true,
            transient_local: false,
            depth,
        }
    }

    /// Reliable, transient local, keep last `depth` (a latched topic).
    pub const fn latched(depth: u32) -> Self {
        Self {
            reliable: true,
            transient_local: true,
            depth,
        }
    }

    /// The compact form in liveliness tokens (`qos_to_keyexpr`): each policy's
    /// rmw enum value, empty where it equals rmw_zenoh's default (reliable,
    /// volatile, keep last, depth 42, infinite durations, automatic), as
    /// `reliability:durability:history,depth:deadline:lifespan:liveliness`.
    pub fn key(&self) -> String {
        // rmw enums: RELIABLE 1, BEST_EFFORT 2; TRANSIENT_LOCAL 1, VOLATILE 2.
        let reliability = if self.reliable { "" } else { "2" };
        let durability = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == 42 {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// `/` → `%`, as rmw_zenoh mangles names inside a token.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// A topic's key expression: `<domain>/<name without outer slashes>/<DDS type>/<hash>`.
pub fn topic_key(domain: u32, topic: &str, ty: &RosType) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.trim_matches('/'),
        ty.dds_name(),
        ty.hash()
    )
}

/// A node's liveliness token (default enclave and namespace).
pub fn node_token(domain: u32, zid: &str, node_id: u32, node: &str) -> String {
    format!("@ros2_lv/{domain}/{zid}/{node_id}/{node_id}/NN/%/%/{node}")
}

/// What names one entity of a node in its token.
#[derive(Debug, Clone, Copy)]
pub struct Entity<'a> {
    /// Domain.
    pub domain: u32,
    /// The Zenoh session id, as Zenoh prints it.
    pub zid: &'a str,
    /// The node's id within the session.
    pub node_id: u32,
    /// The entity's id within the session.
    pub entity_id: u32,
    /// Publisher or subscription.
    pub kind: EntityKind,
    /// The node's name.
    pub node: &'a str,
    /// The fully qualified topic (`/vehicle_3/odom`).
    pub topic: &'a str,
    /// Its type.
    pub ty: &'a RosType,
    /// Its QoS.
    pub qos: Qos,
}

impl Entity<'_> {
    /// The entity's liveliness token.
    pub fn token(&self) -> String {
        format!(
            "@ros2_lv/{}/{}/{}/{}/{}/%/%/{}/{}/{}/{}/{}",
            self.domain,
            self.zid,
            self.node_id,
            self.entity_id,
            self.kind.code(),
            mangle(self.node),
            mangle(self.topic),
            self.ty.dds_name(),
            self.ty.hash(),
            self.qos.key()
        )
    }
}

/// The GID rmw_zenoh gives an entity: the XXH3-128 hash of its liveliness
/// token, low 64 bits then high 64 bits, each little endian.
pub fn gid_of(token: &str) -> [u8; 16] {
    let h = xxhash_rust::xxh3::xxh3_128(token.as_bytes());
    let mut gid = [0u8; 16];
    gid[..8].copy_from_slice(&(h as u64).to_le_bytes());
    gid[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    gid
}

/// The attachment of every rmw_zenoh sample (zenoh-ext serialization): the
/// sequence number and source timestamp (ns since the Unix epoch) as
/// little-endian `i64`, then the GID's length (16) and its 16 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// Sequence number, from 1, per publisher.
    pub seq: i64,
    /// Source timestamp, ns since the Unix epoch.
    pub source_ns: i64,
    /// The publisher's GID.
    pub gid: [u8; 16],
}

/// Bytes of an [`Attachment`].
pub const ATTACHMENT_LEN: usize = 33;

impl Attachment {
    /// Its 33 bytes.
    pub fn encode(&self) -> [u8; ATTACHMENT_LEN] {
        let mut b = [0u8; ATTACHMENT_LEN];
        b[..8].copy_from_slice(&self.seq.to_le_bytes());
        b[8..16].copy_from_slice(&self.source_ns.to_le_bytes());
        b[16] = 16;
        b[17..].copy_from_slice(&self.gid);
        b
    }

    /// Reads one back; `None` unless it is exactly an rmw_zenoh attachment.
    pub fn decode(b: &[u8]) -> Option<Self> {
        if b.len() != ATTACHMENT_LEN || b[16] != 16 {
            return None;
        }
        let int = |r: std::ops::Range<usize>| b.get(r)?.try_into().ok().map(i64::from_le_bytes);
        Some(Self {
            seq: int(0..8)?,
            source_ns: int(8..16)?,
            gid: b[17..].try_into().ok()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::types;

    #[test]
    fn qos_strings_are_rmw_zenohs() {
        // The design document's examples: a talker's depth 7, a listener's 10.
        assert_eq!(Qos::reliable(7).key(), "::,7:,:,:,,");
        assert_eq!(Qos::reliable(10).key(), "::,10:,:,:,,");
        assert_eq!(Qos::reliable(42).key(), "::,:,:,:,,");
        // A latched /tf_static of depth 1, as static_transform_publisher declares it.
        assert_eq!(Qos::latched(1).key(), ":1:,1:,:,:,,");
        let best_effort = Qos {
            reliable: false,
            ..Qos::reliable(5)
        };
        assert_eq!(best_effort.key(), "2::,5:,:,:,,");
    }

    #[test]
    fn keys_and_tokens_are_the_design_documents() {
        let string = RosType::std_string_for_tests();
        assert_eq!(
            topic_key(0, "/chatter", &string),
            "0/chatter/std_msgs::msg::dds_::String_/\
             RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
        assert_eq!(
            node_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "listener"),
            "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
        );
        let sub = Entity {
            domain: 2,
            zid: "aac3178e146ba6f1fc6e6a4085e77f21",
            node_id: 0,
            entity_id: 10,
            kind: EntityKind::Subscription,
            node: "listener",
            topic: "/chatter",
            ty: &string,
            qos: Qos::reliable(10),
        };
        assert_eq!(
            sub.token(),
            "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/\
             std_msgs::msg::dds_::String_/\
             RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,10:,:,:,,"
        );
        assert_eq!(
            topic_key(0, "/vehicle_3/odom", &types::ODOMETRY),
            format!(
                "0/vehicle_3/odom/nav_msgs::msg::dds_::Odometry_/{}",
                types::ODOMETRY.hash()
            )
        );
    }

    #[test]
    fn an_attachment_round_trips_and_refuses_what_is_not_one() {
        let a = Attachment {
            seq: 7,
            source_ns: 1_700_000_000_123_456_789,
            gid: gid_of("@ros2_lv/0/ab/0/1/MP/%/%/n/%t/T/RIHS01_x/::,10:,:,:,,"),
        };
        let b = a.encode();
        assert_eq!(&b[..8], &7i64.to_le_bytes());
        assert_eq!(b[16], 16);
        assert_eq!(Attachment::decode(&b), Some(a));
        assert_eq!(Attachment::decode(&b[..32]), None);
        let mut bad = b;
        bad[16] = 15;
        assert_eq!(Attachment::decode(&bad), None);
    }

    #[test]
    fn the_gid_is_xxh3_128_of_the_token() {
        // XXH3-128 of the empty input is 99aa06d3014798d86001c324468d497f
        // (high, low); rmw_zenoh stores the low half first.
        let gid = gid_of("");
        assert_eq!(gid[..8], 0x6001c324468d497f_u64.to_le_bytes());
        assert_eq!(gid[8..], 0x99aa06d3014798d8_u64.to_le_bytes());
    }
}
