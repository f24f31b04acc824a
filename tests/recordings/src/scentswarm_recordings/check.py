"""run.mcap against the run directory's own records, read independently."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from scentswarm_testkit import events as read_events

PROTOBUF = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/events": "foxglove.Log",
}


def trajectory(run_dir: Path) -> dict[str, list[dict[str, str]]]:
    """trajectory.csv's rows, by sample time (as written)."""
    by_t: dict[str, list[dict[str, str]]] = {}
    with open(run_dir / "trajectory.csv", newline="") as f:
        for row in csv.DictReader(f):
            by_t.setdefault(row["t"], []).append(row)
    return by_t


def check_run(run_dir: Path) -> dict[str, int]:
    """Every check the issue asks of run.mcap; returns counts for the caller."""
    rows = trajectory(run_dir)
    ids = [int(r["id"]) for r in next(iter(rows.values()))]
    events = read_events(run_dir)
    with open(run_dir / "run.mcap", "rb") as f:
        # Every chunk's CRC checked as it is read.
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None, "run.mcap has no summary section"
        channels = {c.topic: c for c in summary.channels.values()}
        want = {"/tf", "/scene", "/events", "/metrics"}
        want |= {f"/vehicle/{i}/{w}" for i in ids for w in ("sense", "cmd")}
        assert want <= set(channels), f"missing channels: {sorted(want - set(channels))}"
        for topic, c in channels.items():
            schema = summary.schemas[c.schema_id]
            if topic in PROTOBUF:
                assert (c.message_encoding, schema.encoding, schema.name) == ("protobuf", "protobuf", PROTOBUF[topic])
            else:
                assert (c.message_encoding, schema.encoding) == ("json", "jsonschema"), topic
                json.loads(schema.data)  # a JSON schema, not just a name
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["scenario"]["scenario.toml"] == (run_dir / "scenario.toml").read_text()
        start = int(meta["run"]["start_unix_ns"])

        tf_count, logs = 0, []
        sample_times = list(rows)
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=["/tf", "/events"]):
            if channel.topic == "/events":
                logs.append(decoded)
                continue
            t = sample_times[tf_count]
            tf_count += 1
            assert message.log_time == start + round(float(t) * 1e9), f"log time of the sample at t = {t}"
            got = {tr.child_frame_id: tr for tr in decoded.transforms}
            assert len(got) == len(ids), f"t = {t}: {len(got)} transforms for {len(ids)} vehicles"
            for row in rows[t]:
                tr = got[f"vehicle_{row['id']}"]
                assert tr.parent_frame_id == "world"
                assert abs(tr.translation.x - float(row["x_c"])) <= 1e-9
                assert abs(tr.translation.y - float(row["y_c"])) <= 1e-9
                assert tr.translation.z == 0
                theta = float(row["theta"])
                q = tr.rotation
                assert (q.x, q.y) == (0, 0)
                assert abs(q.z - math.sin(theta / 2)) <= 1e-12 and abs(q.w - math.cos(theta / 2)) <= 1e-12
        assert tf_count == len(rows), f"{tf_count} /tf messages for {len(rows)} samples"
        # Events of one time may come in any order from a time-ordered read.
        logs.sort(key=lambda log: log.line)
        assert len(logs) == len(events), f"{len(logs)} /events messages for {len(events)} lines of events.jsonl"
        for n, (log, event) in enumerate(zip(logs, events), start=1):
            assert (log.file, log.line, log.name) == ("events.jsonl", n, event["event"]), (n, log, event)
            assert log.message
        scenes = sum(1 for _ in reader.iter_messages(topics=["/scene"]))
        assert scenes == len(rows)
    return {"samples": len(rows), "vehicles": len(ids), "events": len(events)}
