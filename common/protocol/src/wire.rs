//! The binary messages between world and agents (model.md §5) and the one pair of
//! functions that encodes and decodes them.
//!
//! Layout: bincode 2 with fixed-width little-endian integers, the version first,
//! then a CRC-32 (IEEE, little-endian) of everything before it. Decoding is
//! strict: the version must match, the checksum must hold (so any 1, 2 or 3
//! flipped bits are always caught), the payload must be exactly one message with
//! no trailing bytes, every number finite. Whatever fails is an error the
//! receiver counts; it is never applied.

use serde::{Deserialize, Serialize, de::DeserializeOwned};
use thiserror::Error;

/// Version of the wire format; a message of any other version is rejected.
pub const WIRE_VERSION: u16 = 2;

/// Bytes of the CRC-32 trailer.
const CRC_BYTES: usize = 4;

/// Largest payload either message can have, bytes (a longer one is rejected unread).
pub const MAX_MESSAGE_BYTES: usize = 64;

/// One sample's measurements for one vehicle: world → agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sense {
    /// [`WIRE_VERSION`].
    pub version: u16,
    /// The vehicle it is for (must match the key).
    pub id: u32,
    /// Sample index k.
    pub tick: u64,
    /// Simulated time kT, s.
    pub t: f64,
    /// Measured goal bearing φ̃, rad in [0, 2π).
    pub goal_bearing: f64,
    /// Measured (range m, bearing rad) of the nearest neighbour, if one is in range.
    pub contact: Option<(f64, f64)>,
}

impl Sense {
    /// The Sense of vehicle `id` at sample `tick` (time `t`) carrying `m`.
    pub fn of(id: u32, tick: u64, t: f64, m: &scentswarm_model::Measurement) -> Self {
        Self {
            version: WIRE_VERSION,
            id,
            tick,
            t,
            goal_bearing: m.goal_bearing,
            contact: m.contact.map(|c| (c.range_m, c.bearing)),
        }
    }
}

/// An agent's answer to a Sense: agent → world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cmd {
    /// [`WIRE_VERSION`].
    pub version: u16,
    /// The vehicle it commands (must match the key).
    pub id: u32,
    /// The tick of the Sense it answers.
    pub tick: u64,
    /// Left wheel u1, m/s.
    pub u1: f64,
    /// Right wheel u2, m/s.
    pub u2: f64,
}

/// Why a payload was rejected.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum DecodeError {
    /// Longer than any message can be.
    #[error("payload of {0} bytes is longer than any message ({MAX_MESSAGE_BYTES})")]
    TooLong(usize),
    /// The checksum does not match: bits were flipped on the way.
    #[error("checksum mismatch: the message was corrupted")]
    Checksum,
    /// Too short to hold even the version.
    #[error("payload of {0} bytes is too short for a message")]
    TooShort(usize),
    /// A version this build does not speak.
    #[error("wire version {got}, expected {WIRE_VERSION}")]
    Version {
        /// The version found.
        got: u16,
    },
    /// Not a well-formed message.
    #[error("malformed message: {0}")]
    Malformed(String),
    /// Bytes left over after one message.
    #[error("{0} trailing bytes after the message")]
    Trailing(usize),
    /// A number that is NaN or infinite.
    #[error("field {0} is not a finite number")]
    NotFinite(&'static str),
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_fixed_int_encoding()
        .with_little_endian()
}

/// A message that can cross the wire.
pub trait WireMessage: Serialize + DeserializeOwned {
    /// The first field that is not finite, if any.
    fn first_non_finite(&self) -> Option<&'static str>;
}

impl WireMessage for Sense {
    fn first_non_finite(&self) -> Option<&'static str> {
        let (r, a) = self.contact.unwrap_or((0.0, 0.0));
        [
            ("t", self.t),
            ("goal_bearing", self.goal_bearing),
            ("contact.range", r),
            ("contact.bearing", a),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(name, _)| name)
    }
}

impl WireMessage for Cmd {
    fn first_non_finite(&self) -> Option<&'static str> {
        [("u1", self.u1), ("u2", self.u2)]
            .into_iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(n, _)| n)
    }
}

/// Encodes a message, checksum last.
pub fn encode<M: WireMessage>(m: &M) -> Vec<u8> {
    // Plain structs of numbers: bincode cannot fail on them.
    let mut b = bincode::serde::encode_to_vec(m, config()).unwrap_or_default();
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Decodes exactly one message of the current version with finite numbers.
pub fn decode<M: WireMessage>(bytes: &[u8]) -> Result<M, DecodeError> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(DecodeError::TooLong(bytes.len()));
    }
    if bytes.len() < 2 + CRC_BYTES {
        return Err(DecodeError::TooShort(bytes.len()));
    }
    let version = u16::from_le_bytes([bytes[0], bytes[1]]);
    if version != WIRE_VERSION {
        return Err(DecodeError::Version { got: version });
    }
    let (body, crc) = bytes.split_at(bytes.len() - CRC_BYTES);
    if crc32fast::hash(body).to_le_bytes() != crc {
        return Err(DecodeError::Checksum);
    }
    let (m, used): (M, usize) = bincode::serde::decode_from_slice(body, config())
        .map_err(|e| DecodeError::Malformed(e.to_string()))?;
    if used != body.len() {
        return Err(DecodeError::Trailing(body.len() - used));
    }
    if let Some(field) = m.first_non_finite() {
        return Err(DecodeError::NotFinite(field));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sense() -> Sense {
        Sense {
            version: WIRE_VERSION,
            id: 3,
            tick: 9,
            t: 9.0,
            goal_bearing: 1.25,
            contact: Some((2.5, 4.0)),
        }
    }

    #[test]
    fn round_trip_bit_for_bit() {
        let s = sense();
        assert_eq!(decode::<Sense>(&encode(&s)), Ok(s));
        let none = Sense { contact: None, ..s };
        assert_eq!(decode::<Sense>(&encode(&none)), Ok(none));
        let c = Cmd {
            version: WIRE_VERSION,
            id: 3,
            tick: 9,
            u1: 0.1,
            u2: -0.2,
        };
        assert_eq!(decode::<Cmd>(&encode(&c)), Ok(c));
        assert!(encode(&s).len() <= MAX_MESSAGE_BYTES);
    }

    /// `body` with a valid checksum, so the checks behind it are reached.
    fn sealed(body: &[u8]) -> Vec<u8> {
        let mut b = body.to_vec();
        b.extend_from_slice(&crc32fast::hash(body).to_le_bytes());
        b
    }

    #[test]
    fn rejects_what_it_must() {
        let good = encode(&sense());
        let body = &good[..good.len() - CRC_BYTES];
        let mut trailing = body.to_vec();
        trailing.push(0);
        assert_eq!(
            decode::<Sense>(&sealed(&trailing)),
            Err(DecodeError::Trailing(1))
        );
        assert!(matches!(
            decode::<Sense>(&sealed(&body[..body.len() - 1])),
            Err(DecodeError::Malformed(_))
        ));
        assert_eq!(
            decode::<Sense>(&good[..good.len() - 1]),
            Err(DecodeError::Checksum)
        );
        let mut version = good.clone();
        version[0] = 9;
        assert_eq!(
            decode::<Sense>(&version),
            Err(DecodeError::Version { got: 9 })
        );
        let nan = Sense {
            goal_bearing: f64::NAN,
            ..sense()
        };
        assert_eq!(
            decode::<Sense>(&encode(&nan)),
            Err(DecodeError::NotFinite("goal_bearing"))
        );
        let inf = Cmd {
            version: WIRE_VERSION,
            id: 1,
            tick: 1,
            u1: f64::INFINITY,
            u2: 0.0,
        };
        assert_eq!(
            decode::<Cmd>(&encode(&inf)),
            Err(DecodeError::NotFinite("u1"))
        );
        assert_eq!(decode::<Cmd>(&[]), Err(DecodeError::TooShort(0)));
        assert_eq!(decode::<Cmd>(&[0; 65]), Err(DecodeError::TooLong(65)));
        // A Sense is not a Cmd.
        assert!(decode::<Cmd>(&good).is_err());
        let mut bad_option = body.to_vec();
        bad_option[30] = 7; // 2 + 4 + 8 + 8 + 8 bytes in: the Option tag
        assert!(
            decode::<Sense>(&sealed(&bad_option)).is_err(),
            "option tag must be 0 or 1"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..80)) {
            let _ = decode::<Sense>(&bytes);
            let _ = decode::<Cmd>(&bytes);
        }

        #[test]
        fn one_two_or_three_flipped_bits_are_always_rejected(
            flips in proptest::collection::btree_set(0usize..(50 * 8), 1..=3),
        ) {
            let mut b = encode(&sense());
            let bits = b.len() * 8;
            let flips: std::collections::BTreeSet<usize> = flips.into_iter().map(|f| f % bits).collect();
            for f in &flips {
                b[f / 8] ^= 1 << (f % 8);
            }
            prop_assert!(decode::<Sense>(&b).is_err(), "{flips:?} went unnoticed");
        }
    }

    /// The vectors of PROTOCOL.md, shared with the Python agent's tests.
    mod vectors {
        use super::*;
        use crate::measurement_of;
        use scentswarm_model::scenario::VehicleId;
        use serde_json::Value;

        fn kind(e: &DecodeError) -> &'static str {
            match e {
                DecodeError::TooLong(_) => "too_long",
                DecodeError::Checksum => "checksum",
                DecodeError::TooShort(_) => "too_short",
                DecodeError::Version { .. } => "version",
                DecodeError::Malformed(_) => "malformed",
                DecodeError::Trailing(_) => "trailing",
                DecodeError::NotFinite(_) => "not_finite",
            }
        }

        fn bytes(hex: &str) -> Vec<u8> {
            (0..hex.len())
                .step_by(2)
                .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex"))
                .collect()
        }

        fn same(a: f64, b: &Value) -> bool {
            b.as_f64().is_some_and(|b| a.to_bits() == b.to_bits())
        }

        fn sense_is(s: &Sense, want: &Value) -> bool {
            let contact = match (&s.contact, &want["contact"]) {
                (None, Value::Null) => true,
                (Some((r, a)), Value::Array(v)) => same(*r, &v[0]) && same(*a, &v[1]),
                _ => false,
            };
            u64::from(s.version) == want["version"]
                && u64::from(s.id) == want["id"]
                && s.tick == want["tick"]
                && same(s.t, &want["t"])
                && same(s.goal_bearing, &want["goal_bearing"])
                && contact
        }

        fn cmd_is(c: &Cmd, want: &Value) -> bool {
            u64::from(c.version) == want["version"]
                && u64::from(c.id) == want["id"]
                && c.tick == want["tick"]
                && same(c.u1, &want["u1"])
                && same(c.u2, &want["u2"])
        }

        #[test]
        fn every_vector_decodes_or_is_rejected_as_protocol_md_says() {
            let file: Value = serde_json::from_str(include_str!("../protocol-vectors.json"))
                .expect("protocol-vectors.json");
            assert_eq!(file["wire_version"], u64::from(WIRE_VERSION));
            let vectors = file["vectors"].as_array().expect("vectors");
            assert!(vectors.len() >= 20);
            for v in vectors {
                let name = v["name"].as_str().expect("name");
                let b = bytes(v["hex"].as_str().expect("hex"));
                let got: Result<(), DecodeError> = match v["message"].as_str() {
                    Some("sense") => decode::<Sense>(&b).map(|s| {
                        assert!(sense_is(&s, &v["decodes_to"]), "{name}: decoded to {s:?}");
                        assert_eq!(encode(&s), b, "{name}: encodes back to other bytes");
                        let refused = v["refused"].as_str();
                        let agent = VehicleId(
                            v["agent_id"]
                                .as_u64()
                                .map_or(s.id, |a| u32::try_from(a).expect("id")),
                        );
                        assert_eq!(measurement_of(&s, agent).err(), refused, "{name}");
                    }),
                    Some("cmd") => decode::<Cmd>(&b).map(|c| {
                        assert!(cmd_is(&c, &v["decodes_to"]), "{name}: decoded to {c:?}");
                        assert_eq!(encode(&c), b, "{name}: encodes back to other bytes");
                    }),
                    other => panic!("{name}: unknown message {other:?}"),
                };
                match (got, v["rejected"].as_str()) {
                    (Ok(()), None) => {}
                    (Err(e), Some(want)) => assert_eq!(kind(&e), want, "{name}: {e}"),
                    (Ok(()), Some(want)) => {
                        panic!("{name}: decoded, but should be rejected ({want})")
                    }
                    (Err(e), None) => panic!("{name}: rejected ({e}), but should decode"),
                }
            }
        }
    }
}
