"""The binary Sense and Cmd of PROTOCOL.md §3: little-endian, fixed width, a
CRC-32 (zlib's) of everything before it last; decoded strictly."""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass

WIRE_VERSION = 2
MAX_MESSAGE_BYTES = 64
_CRC = 4
_HEAD = struct.Struct("<HIQ")  # version, id, tick
_SENSE = struct.Struct("<HIQddB")  # ... t, goal bearing, contact tag
_PAIR = struct.Struct("<dd")
_CMD = struct.Struct("<HIQdd")


class DecodeError(ValueError):
    """Why bytes are not a message; ``kind`` is the name PROTOCOL.md's vectors use."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class Sense:
    """world → agent: one sample's measurements for one vehicle."""

    id: int
    tick: int
    t: float
    goal_bearing: float
    contact: tuple[float, float] | None  # (range m, bearing rad), or None
    version: int = WIRE_VERSION


@dataclass(frozen=True)
class Cmd:
    """agent → world: wheel speeds answering the Sense of ``tick``."""

    id: int
    tick: int
    u1: float
    u2: float
    version: int = WIRE_VERSION


def _seal(body: bytes) -> bytes:
    return body + struct.pack("<I", zlib.crc32(body))


def encode(m: Sense | Cmd) -> bytes:
    """The message's bytes, CRC last."""
    if isinstance(m, Cmd):
        return _seal(_CMD.pack(m.version, m.id, m.tick, m.u1, m.u2))
    body = _SENSE.pack(m.version, m.id, m.tick, m.t, m.goal_bearing, 0 if m.contact is None else 1)
    if m.contact is not None:
        body += _PAIR.pack(*m.contact)
    return _seal(body)


def _open(b: bytes) -> bytes:
    """Length, version and CRC checked; the body without its CRC."""
    if len(b) > MAX_MESSAGE_BYTES:
        raise DecodeError("too_long", f"payload of {len(b)} bytes is longer than any message ({MAX_MESSAGE_BYTES})")
    if len(b) < 2 + _CRC:
        raise DecodeError("too_short", f"payload of {len(b)} bytes is too short for a message")
    (version,) = struct.unpack_from("<H", b)
    if version != WIRE_VERSION:
        raise DecodeError("version", f"wire version {version}, expected {WIRE_VERSION}")
    body, crc = b[:-_CRC], b[-_CRC:]
    if struct.pack("<I", zlib.crc32(body)) != crc:
        raise DecodeError("checksum", "checksum mismatch: the message was corrupted")
    return body


def _finite(**fields: float) -> None:
    for name, v in fields.items():
        if not math.isfinite(v):
            raise DecodeError("not_finite", f"field {name} is not a finite number")


def decode_sense(b: bytes) -> Sense:
    body = _open(bytes(b))
    if len(body) < _SENSE.size:
        raise DecodeError("malformed", "malformed message: cut short")
    version, id_, tick, t, phi, tag = _SENSE.unpack_from(body)
    rest = body[_SENSE.size:]
    contact = None
    if tag == 1:
        if len(rest) < _PAIR.size:
            raise DecodeError("malformed", "malformed message: the contact is cut short")
        contact = _PAIR.unpack_from(rest)
        rest = rest[_PAIR.size:]
    elif tag != 0:
        raise DecodeError("malformed", f"malformed message: contact tag {tag}")
    if rest:
        raise DecodeError("trailing", f"{len(rest)} trailing bytes after the message")
    r, a = contact if contact is not None else (0.0, 0.0)
    _finite(t=t, goal_bearing=phi, **{"contact.range": r, "contact.bearing": a})
    return Sense(id_, tick, t, phi, contact, version)


def decode_cmd(b: bytes) -> Cmd:
    body = _open(bytes(b))
    if len(body) < _CMD.size:
        raise DecodeError("malformed", "malformed message: cut short")
    if len(body) > _CMD.size:
        raise DecodeError("trailing", f"{len(body) - _CMD.size} trailing bytes after the message")
    version, id_, tick, u1, u2 = _CMD.unpack(body)
    _finite(u1=u1, u2=u2)
    return Cmd(id_, tick, u1, u2, version)
