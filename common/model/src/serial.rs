//! The serial link between a vehicle's host and the chip that runs its
//! controller (`deploy/avr/firmware.c`): one request packet in, one reply packet
//! out, over USART0 at [`BAUD`] baud, 8 data bits, no parity, one stop bit.
//!
//! ```text
//! request, host → chip (6 bytes)   A5 seq goal_bearing neighbour_bearing neighbour_range crc
//! reply,   chip → host (8 bytes)   5A seq status u1_lo u1_hi u2_lo u2_hi crc
//! ```
//!
//! - The three input bytes are the exported C function's ([`FixedInputs`]):
//!   binary angles, range × 16, 255 for no neighbour in range.
//! - `u1`, `u2` are the wheel speeds in mm/s, little-endian two's complement.
//! - `seq` is the host's; the chip copies it, so a late or repeated reply is
//!   never taken for the current one.
//! - `status` is [`STATUS_OK`], or [`STATUS_BAD_CHECKSUM`] when the chip's CRC
//!   of the request did not match (the wheel speeds are then 0 and mean nothing).
//! - `crc` is CRC-8/SMBUS (polynomial 0x07, initial value 0, no reflection,
//!   no final XOR: avr-libc's `_crc8_ccitt_update`) of every byte before it.
//! - The chip hunts for [`REQUEST_START`] to find the start of a packet, so a
//!   lost or extra byte costs one request, not the link.

use crate::controller::fuzzy_c::FixedInputs;
use thiserror::Error;

/// Bits per second of the link: the chip's USART0 at 16 MHz with UBRR 25 and
/// no U2X gives 38 462 baud, 0.16% fast. (115 200 would need U2X and run 2.1%
/// fast, over avr-libc's 2% tolerance, and simavr 1.6 times U2X wrongly.)
pub const BAUD: u32 = 38_400;
/// The chip's clock, Hz.
pub const CLOCK_HZ: u64 = 16_000_000;
/// First byte of a request.
pub const REQUEST_START: u8 = 0xA5;
/// First byte of a reply.
pub const REPLY_START: u8 = 0x5A;
/// Bytes in a request packet.
pub const REQUEST_LEN: usize = 6;
/// Bytes in a reply packet.
pub const REPLY_LEN: usize = 8;
/// The chip computed the reply's wheel speeds.
pub const STATUS_OK: u8 = 0;
/// The chip found the request's CRC wrong and computed nothing.
pub const STATUS_BAD_CHECKSUM: u8 = 1;

const CRC8: crc::Crc<u8> = crc::Crc::<u8>::new(&crc::CRC_8_SMBUS);

/// The packet's CRC-8 of `bytes`.
pub fn crc8(bytes: &[u8]) -> u8 {
    CRC8.checksum(bytes)
}

/// The request packet for one call.
pub fn request(seq: u8, x: FixedInputs) -> [u8; REQUEST_LEN] {
    let mut f = [
        REQUEST_START,
        seq,
        x.goal_bearing,
        x.neighbour_bearing,
        x.neighbour_range,
        0,
    ];
    f[REQUEST_LEN - 1] = crc8(&f[..REQUEST_LEN - 1]);
    f
}

/// The reply packet the chip sends (for tests and for documentation).
pub fn reply(seq: u8, status: u8, u_mm_s: [i16; 2]) -> [u8; REPLY_LEN] {
    let [a, b] = u_mm_s[0].to_le_bytes();
    let [c, d] = u_mm_s[1].to_le_bytes();
    let mut f = [REPLY_START, seq, status, a, b, c, d, 0];
    f[REPLY_LEN - 1] = crc8(&f[..REPLY_LEN - 1]);
    f
}

/// Why a reply packet was not taken.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SerialError {
    /// Too few or too many bytes.
    #[error("{0} bytes where a reply has {REPLY_LEN}")]
    Length(usize),
    /// The first byte is not [`REPLY_START`].
    #[error("starts with 0x{0:02x}, not 0x{REPLY_START:02x}")]
    Start(u8),
    /// The CRC does not match the bytes.
    #[error("CRC 0x{got:02x} where the bytes give 0x{want:02x}")]
    Checksum {
        /// What the bytes give.
        want: u8,
        /// What the packet says.
        got: u8,
    },
    /// A reply to another request.
    #[error("sequence number {got} where {want} was asked")]
    Sequence {
        /// The request's.
        want: u8,
        /// The reply's.
        got: u8,
    },
    /// The chip refused the request.
    #[error("the chip answered status {0} (1: the request's CRC was wrong)")]
    Status(u8),
}

/// The wheel speeds (mm/s) of a reply to request `seq`, if the packet is whole.
pub fn decode_reply(f: &[u8], seq: u8) -> Result<[i16; 2], SerialError> {
    if f.len() != REPLY_LEN {
        return Err(SerialError::Length(f.len()));
    }
    if f[0] != REPLY_START {
        return Err(SerialError::Start(f[0]));
    }
    let want = crc8(&f[..REPLY_LEN - 1]);
    if want != f[REPLY_LEN - 1] {
        return Err(SerialError::Checksum {
            want,
            got: f[REPLY_LEN - 1],
        });
    }
    if f[1] != seq {
        return Err(SerialError::Sequence {
            want: seq,
            got: f[1],
        });
    }
    if f[2] != STATUS_OK {
        return Err(SerialError::Status(f[2]));
    }
    Ok([
        i16::from_le_bytes([f[3], f[4]]),
        i16::from_le_bytes([f[5], f[6]]),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// avr-libc's `_crc8_ccitt_update`, as its documentation writes it in C.
    fn avr_libc_crc8(bytes: &[u8]) -> u8 {
        bytes.iter().fold(0u8, |crc, &b| {
            let mut d = crc ^ b;
            for _ in 0..8 {
                d = if d & 0x80 != 0 {
                    (d << 1) ^ 0x07
                } else {
                    d << 1
                };
            }
            d
        })
    }

    #[test]
    fn the_crc_is_avr_libcs() {
        for f in [&b"123456789"[..], &[0xA5, 7, 1, 2, 3], &[], &[0xff; 9]] {
            assert_eq!(crc8(f), avr_libc_crc8(f), "{f:?}");
        }
        // The catalogue's check value of CRC-8/SMBUS.
        assert_eq!(crc8(b"123456789"), 0xF4);
    }

    #[test]
    fn a_reply_decodes_and_every_flipped_bit_is_caught() {
        let f = reply(9, STATUS_OK, [-123, 450]);
        assert_eq!(decode_reply(&f, 9), Ok([-123, 450]));
        assert_eq!(
            decode_reply(&f, 10),
            Err(SerialError::Sequence { want: 10, got: 9 })
        );
        for byte in 0..REPLY_LEN {
            for bit in 0..8 {
                let mut g = f;
                g[byte] ^= 1 << bit;
                assert!(decode_reply(&g, 9).is_err(), "byte {byte} bit {bit}");
            }
        }
        assert_eq!(decode_reply(&f[..7], 9), Err(SerialError::Length(7)));
        let refused = reply(9, STATUS_BAD_CHECKSUM, [0, 0]);
        assert_eq!(decode_reply(&refused, 9), Err(SerialError::Status(1)));
    }

    #[test]
    fn a_request_carries_the_inputs_and_its_crc() {
        let x = FixedInputs {
            goal_bearing: 1,
            neighbour_bearing: 2,
            neighbour_range: 255,
        };
        let f = request(200, x);
        assert_eq!(&f[..5], &[REQUEST_START, 200, 1, 2, 255]);
        assert_eq!(f[5], avr_libc_crc8(&f[..5]));
    }
}
