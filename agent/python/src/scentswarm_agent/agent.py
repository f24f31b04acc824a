"""The agent over Zenoh (PROTOCOL.md §1, §2, §6): spawn record, state
queryable, publisher, subscriber, liveliness token last; then every Sense
answered through the :class:`Responder` with the controller's wheel speeds."""

from __future__ import annotations

import json
import logging
import queue
import socket
import threading
import time
from dataclasses import asdict, dataclass
from typing import Callable

import zenoh

from . import __version__, spawn
from .controllers import BUILT_IN, Measurement
from .protocol import Responder

log = logging.getLogger("scentswarm_agent")

#: A controller: given the spawn record, returns the function called on every
#: Sense taken, measurement in, wheel speeds (u1, u2) in m/s out. It may keep
#: state between calls (a closure or an object with ``__call__``).
ControllerFactory = Callable[[spawn.SpawnRecord], Callable[[Measurement], tuple[float, float]]]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


@dataclass
class Options:
    run: str = "demo"
    id: int = 0
    connect: str = DEFAULT_ENDPOINT
    zenoh_config: str | None = None
    implementation: str = f"python scentswarm-agent {__version__}"
    #: How long to wait for the router at ``connect``, s (as ``agent --connect-timeout-s``).
    connect_timeout_s: float = 60.0


def built_in(name: str) -> ControllerFactory:
    """The factory of a built-in controller (``exact`` or ``fuzzy``)."""
    if name not in BUILT_IN:
        raise ValueError(f"unknown controller {name!r} (expected one of {sorted(BUILT_IN)})")
    cls = BUILT_IN[name]
    return lambda record: cls(record.params)


def _config(o: Options) -> zenoh.Config:
    conf = zenoh.Config.from_file(o.zenoh_config) if o.zenoh_config else zenoh.Config()
    conf.insert_json5("mode", '"client"')
    if not o.zenoh_config:
        conf.insert_json5("connect/endpoints", json.dumps([o.connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    # One short try per round, so that stop is seen between them (see _open).
    conf.insert_json5("connect/timeout_ms", "1000")
    return conf


def _open(o: Options, stop: threading.Event) -> zenoh.Session | None:
    """Opens the session, trying again until the router answers (a host's agents may start before it), ``stop``
    is set (None) or ``o.connect_timeout_s`` has passed (an error that says which router)."""
    deadline = time.monotonic() + o.connect_timeout_s
    said = False
    while True:
        try:
            return zenoh.open(_config(o))
        except Exception as e:  # noqa: BLE001 - Zenoh's error type is not part of its API
            if stop.is_set():
                return None
            if not said:
                log.info("no router answers at %s yet; trying again every 0.5 s", o.zenoh_config or o.connect)
                said = True
            if time.monotonic() >= deadline:
                where = o.zenoh_config or o.connect
                raise RuntimeError(f"cannot reach a Zenoh router at {where} within {o.connect_timeout_s:g} s ({e})") from e
        if stop.wait(0.5):
            return None


def fetch_spawn(session: zenoh.Session, o: Options, stop: threading.Event) -> spawn.SpawnRecord | None:
    """Asks for the spawn record until the world answers a valid one (None if stopped)."""
    key = f"swarm/{o.run}/world/spawn/{o.id}"
    wait = 0.1
    while not stop.is_set():
        # 10 s: a busy world answers late, and asking again adds to it (PROTOCOL.md §2).
        for reply in session.get(key, timeout=10.0):
            if reply.ok is None:
                log.warning("%s: the world refused: %s", key, reply.err.payload.to_string())
                continue
            try:
                return spawn.decode(reply.ok.payload.to_bytes(), o.id)
            except spawn.SpawnError as e:
                log.warning("%s: %s", key, e)
        log.info("no spawn record at %s yet; asking again in %.1f s", key, wait)
        stop.wait(wait)
        wait = min(wait * 2, 2.0)
    return None


def run(controller: ControllerFactory | str, options: Options, stop: threading.Event | None = None) -> None:
    """Drives vehicle ``options.id`` of run ``options.run`` until ``stop`` is set
    (or the session closes). ``controller`` is a factory, or a built-in's name."""
    stop = stop or threading.Event()
    factory = built_in(controller) if isinstance(controller, str) else controller
    o = options
    session = _open(o, stop)
    if session is None:
        return
    with session:
        record = fetch_spawn(session, o, stop)
        if record is None:
            return
        law = factory(record)
        name = controller if isinstance(controller, str) else getattr(controller, "__name__", "custom")
        log.info("vehicle %d runs the %s controller (spawn record: %s)", o.id, name, record.controller)
        responder = Responder(o.id)
        lock = threading.Lock()

        def state(query: zenoh.Query) -> None:
            with lock:
                s, c = responder.last_sense, responder.last_cmd
                body = {
                    "run": o.run,
                    "id": o.id,
                    "controller": record.controller,
                    "implementation": o.implementation,
                    "host": socket.gethostname(),
                    "last_sense": None if s is None else {
                        "tick": s.tick, "t": s.t, "goal_bearing": s.goal_bearing,
                        "range_m": None if s.contact is None else s.contact[0],
                        "neighbour_bearing": None if s.contact is None else s.contact[1],
                    },
                    "last_cmd": None if c is None else {"tick": c.tick, "u1": c.u1, "u2": c.u2},
                    "ekf": None,
                    "counters": asdict(responder.counters),
                }
            # On its own key (a query for agent/*/state would merge replies on the wildcard).
            query.reply(state_key, json.dumps(body), encoding=zenoh.Encoding.APPLICATION_JSON)

        base = f"swarm/{o.run}"
        state_key = f"{base}/agent/{o.id}/state"
        queryable = session.declare_queryable(state_key, state)
        # Block, not Zenoh's default Drop: a Cmd is never dropped at a full queue (PROTOCOL.md §2).
        publisher = session.declare_publisher(f"{base}/cmd/{o.id}", congestion_control=zenoh.CongestionControl.BLOCK)
        inbox: queue.Queue = queue.Queue()
        subscriber = session.declare_subscriber(f"{base}/sense/{o.id}", lambda s: inbox.put(s.payload.to_bytes()))
        token = session.liveliness().declare_token(f"{base}/alive/{o.id}")  # last: PROTOCOL.md §2
        try:
            while not stop.is_set():
                try:
                    payload = inbox.get(timeout=0.2)
                except queue.Empty:
                    continue
                with lock:
                    what, got = responder.receive(payload)
                    if what == "fresh":
                        sense, m = got
                        u1, u2 = law(m)
                        reply = responder.answer(sense, u1, u2)
                    elif what == "repeat":
                        reply = got
                    else:
                        log.debug("dropped a Sense: %s", got)
                        continue
                publisher.put(reply)
        finally:
            token.undeclare()
            subscriber.undeclare()
            publisher.undeclare()
            queryable.undeclare()
            log.info("vehicle %d stops", o.id)
