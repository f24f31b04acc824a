"""PROTOCOL.md's test vectors (common/protocol/protocol-vectors.json, shared with the
Rust tests) through the Python codec and responder."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import pytest

from scentswarm_agent import wire
from scentswarm_agent.protocol import Responder, measurement_of

VECTORS = json.loads((Path(__file__).resolve().parents[3] / "common" / "protocol" / "protocol-vectors.json").read_text())


def same(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b)


@pytest.mark.parametrize("v", VECTORS["vectors"], ids=lambda v: v["name"])
def test_vector(v: dict) -> None:
    assert VECTORS["wire_version"] == wire.WIRE_VERSION
    b = bytes.fromhex(v["hex"])
    decode = wire.decode_sense if v["message"] == "sense" else wire.decode_cmd
    if "rejected" in v:
        with pytest.raises(wire.DecodeError) as e:
            decode(b)
        assert e.value.kind == v["rejected"]
        return
    m = decode(b)
    want = v["decodes_to"]
    assert (m.version, m.id, m.tick) == (want["version"], want["id"], want["tick"])
    if v["message"] == "sense":
        assert same(m.t, want["t"]) and same(m.goal_bearing, want["goal_bearing"])
        if want["contact"] is None:
            assert m.contact is None
        else:
            assert m.contact is not None and all(same(x, y) for x, y in zip(m.contact, want["contact"]))
        agent = v.get("agent_id", m.id)
        if "refused" in v:
            with pytest.raises(ValueError, match=v["refused"]):
                measurement_of(m, agent)
        else:
            measurement_of(m, agent)
    else:
        assert same(m.u1, want["u1"]) and same(m.u2, want["u2"])
    assert wire.encode(m) == b, "encodes back to other bytes"


def test_the_responder_answers_newer_repeats_the_same_and_drops_older() -> None:
    r = Responder(3)
    sense = lambda tick: wire.encode(wire.Sense(3, tick, float(tick), 1.0, (2.0, 7.0)))  # noqa: E731
    what, (s, m) = r.receive(sense(5))
    assert what == "fresh" and 0 <= m.contact[1] < 2 * math.pi  # the bearing wrapped
    first = r.answer(s, 0.1, 0.2)
    assert r.receive(sense(5)) == ("repeat", first)
    assert r.receive(sense(4))[0] == "dropped"
    assert r.receive(b"\x02\x00garbage")[0] == "dropped"
    assert r.receive(wire.encode(wire.Sense(4, 6, 6.0, 1.0, None)))[0] == "dropped"
    assert r.receive(sense(6))[0] == "fresh"
    c = r.counters
    assert (c.received, c.rejected, c.out_of_order, c.replayed, c.answered) == (6, 2, 1, 1, 1)
