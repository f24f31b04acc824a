"""An agent's half of the protocol without the network (PROTOCOL.md §3, §5):
what to do with each Sense's bytes. The same rules as the Rust agents'."""

from __future__ import annotations

from dataclasses import dataclass, field

from . import wire
from .controllers import Measurement, wrap_two_pi


@dataclass
class Counters:
    """What an agent counts; reported in its state."""

    received: int = 0
    rejected: int = 0
    out_of_order: int = 0
    replayed: int = 0
    answered: int = 0


def measurement_of(s: wire.Sense, own_id: int) -> Measurement:
    """The measurement a Sense carries for vehicle ``own_id``; ValueError if refused."""
    if s.id != own_id:
        raise ValueError("for another vehicle")
    contact = None
    if s.contact is not None:
        r, a = s.contact
        if not r > 0.0:
            raise ValueError("range not positive")
        contact = (r, wrap_two_pi(a))
    return Measurement(wrap_two_pi(s.goal_bearing), contact)


@dataclass
class Responder:
    """One agent's protocol state: its id, the last tick it took, its last Cmd."""

    id: int
    last_tick: int | None = None
    last_cmd: wire.Cmd | None = None
    last_bytes: bytes | None = None
    last_sense: wire.Sense | None = None
    counters: Counters = field(default_factory=Counters)

    def receive(self, payload: bytes) -> tuple[str, object]:
        """("fresh", (sense, measurement)), ("repeat", bytes to send again) or ("dropped", why)."""
        self.counters.received += 1
        try:
            sense = wire.decode_sense(payload)
            m = measurement_of(sense, self.id)
        except ValueError as e:
            self.counters.rejected += 1
            return "dropped", str(e)
        if self.last_tick is not None and sense.tick < self.last_tick:
            self.counters.out_of_order += 1
            return "dropped", "older than the last taken"
        if self.last_tick is not None and sense.tick == self.last_tick:
            self.counters.replayed += 1
            if self.last_bytes is None:
                return "dropped", "asked again before any answer"
            return "repeat", self.last_bytes
        self.last_tick = sense.tick
        self.last_sense = sense
        return "fresh", (sense, m)

    def answer(self, sense: wire.Sense, u1: float, u2: float) -> bytes:
        """The Cmd's bytes answering ``sense`` (just taken), remembered for a repeat."""
        self.last_cmd = wire.Cmd(self.id, sense.tick, float(u1), float(u2))
        self.last_bytes = wire.encode(self.last_cmd)
        self.counters.answered += 1
        return self.last_bytes
