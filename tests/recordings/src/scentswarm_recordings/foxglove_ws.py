"""A minimal client of the Foxglove WebSocket protocol (subprotocol
``foxglove.sdk.v1``): it reads the server's channel advertisements, subscribes
to topics, and decodes binary message data (opcode 1: subscription id u32,
log time u64, payload; little-endian) with the protobuf schemas advertised."""

from __future__ import annotations

import base64
import json
import struct
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


class Client:
    def __init__(self, url: str, timeout: float = 10):
        self._cm = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None)
        self.ws = self._cm.__enter__()
        assert self.ws.subprotocol == SUBPROTOCOL, f"server chose {self.ws.subprotocol!r}"
        self.channels: dict[str, dict[str, Any]] = {}
        self.subs: dict[int, str] = {}
        self.classes: dict[str, Any] = {}

    def close(self) -> None:
        self._cm.__exit__(None, None, None)

    def _text(self, msg: str) -> None:
        m = json.loads(msg)
        if m.get("op") == "advertise":
            for c in m["channels"]:
                self.channels[c["topic"]] = c
        elif m.get("op") == "unadvertise":
            gone = set(m["channelIds"])
            self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}

    def wait_topics(self, topics: list[str], timeout: float = 30) -> None:
        """Reads until every topic is advertised."""
        import time

        end = time.monotonic() + timeout
        while not all(t in self.channels for t in topics):
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"not advertised: {[t for t in topics if t not in self.channels]}")
            msg = self.ws.recv(timeout=left)
            if isinstance(msg, str):
                self._text(msg)

    def subscribe(self, topics: list[str]) -> None:
        subs = []
        for k, t in enumerate(topics, start=1):
            c = self.channels[t]
            subs.append({"id": k, "channelId": c["id"]})
            self.subs[k] = t
            if c["encoding"] == "protobuf":
                self.classes[t] = decoder(c["schemaName"], c["schema"])
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def next_message(self, timeout: float = 10) -> tuple[str, int, Any]:
        """The next message on a subscribed topic: (topic, log time ns, decoded)."""
        while True:
            msg = self.ws.recv(timeout=timeout)
            if isinstance(msg, str):
                self._text(msg)
                continue
            if msg[0] != 1:
                continue
            sub, log_time = struct.unpack_from("<IQ", msg, 1)
            topic = self.subs[sub]
            payload = msg[13:]
            if topic in self.classes:
                return topic, log_time, self.classes[topic].FromString(payload)
            return topic, log_time, json.loads(payload)


def decoder(name: str, schema_b64: str) -> Any:
    """The message class of protobuf message ``name`` in a base64 FileDescriptorSet."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    left = list(fds.file)
    while left:  # dependencies first, whatever order the set has them in
        added = []
        for fd in left:
            try:
                pool.Add(fd)
                added.append(fd)
            except TypeError:
                continue
        if not added:
            raise AssertionError(f"unresolvable schema files: {[fd.name for fd in left]}")
        left = [fd for fd in left if fd not in added]
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
