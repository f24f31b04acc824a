//! run.mcap: a recorded run and its export are the same file, with every
//! sample, the statuses the events imply and every event; bad run directories
//! leave nothing under the requested name.

use foxglove::Decode;
use scentswarm_records::RunRecorder;
use scentswarm_records::mcap::{Compression, DEFAULT_COMPRESSION, export, part_path};
use scentswarm_records::rundir::MCAP as MCAP_FILE;
use scentswarm_world::Simulation;
use std::path::Path;

use foxglove::schemas::{FrameTransforms, Log, SceneUpdate};
use scentswarm_model::scenario::file;

fn lossy() -> scentswarm_model::scenario::Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../deploy/scenarios/lossy-multi.toml"
    );
    let mut s = file::load(Path::new(path)).expect("lossy-multi.toml");
    s.duration_s = 200.0;
    s
}

/// Every message of `path`: (topic, log time, bytes).
fn messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).expect("run.mcap");
    mcap::MessageStream::new(&bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a whole message");
            (m.channel.topic.clone(), m.log_time, m.data.into_owned())
        })
        .collect()
}

#[test]
fn a_recorded_run_and_its_export_are_the_same_file() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("run");
    let s = lossy();
    let mut rec = RunRecorder::create(&dir, &s).expect("recorder");
    let m = Simulation::new(&s)
        .run(&mut rec, &mut |_, _| {})
        .expect("run");
    rec.finish(&m, "t", s.goal).expect("finish");
    let out = tmp.path().join("again.mcap");
    let samples = export(&dir, &out, DEFAULT_COMPRESSION).expect("export");
    assert_eq!(samples, s.sample_count() + 1);
    let (a, b) = (
        std::fs::read(dir.join(MCAP_FILE)).expect("run.mcap"),
        std::fs::read(&out).expect("export"),
    );
    assert!(a == b, "the recorded run.mcap and its export differ");
    assert!(!part_path(&dir.join(MCAP_FILE)).exists());

    let msgs = messages(&out);
    let tf: Vec<_> = msgs.iter().filter(|m| m.0 == "/tf").collect();
    assert_eq!(tf.len() as u64, samples, "one /tf message per sample");
    let first = FrameTransforms::decode(&tf[0].2[..]).expect("FrameTransforms");
    assert_eq!(first.transforms.len(), s.vehicles.len());
    assert_eq!(first.transforms[3].child_frame_id, "vehicle_3");
    let scenes = msgs.iter().filter(|m| m.0 == "/scene").count() as u64;
    assert_eq!(scenes, samples);
    // Each /scene is exactly what the schema's own encoder makes of its contents.
    for m in msgs.iter().filter(|m| m.0 == "/scene") {
        let mut again = Vec::new();
        foxglove::Encode::encode(
            &SceneUpdate::decode(&m.2[..]).expect("SceneUpdate"),
            &mut again,
        )
        .expect("encodes");
        assert!(
            again == m.2,
            "a /scene message is not its contents' encoding"
        );
    }
    // The partition of vehicles 3 and 7 colours them cut in some sample.
    let cut = msgs.iter().filter(|m| m.0 == "/scene").any(|m| {
        let u = SceneUpdate::decode(&m.2[..]).expect("SceneUpdate");
        u.entities.iter().any(|e| {
            e.id == "vehicle_3" && e.cylinders[0].color.is_some_and(|c| c.b > 0.6 && c.r > 0.7)
        })
    });
    assert!(cut, "vehicle 3 is never drawn cut off");
    let lines = std::fs::read_to_string(dir.join("events.jsonl")).expect("events");
    let logs: Vec<Log> = msgs
        .iter()
        .filter(|m| m.0 == "/events")
        .map(|m| Log::decode(&m.2[..]).expect("Log"))
        .collect();
    assert_eq!(logs.len(), lines.lines().count());
    for (k, (log, line)) in logs.iter().zip(lines.lines()).enumerate() {
        assert_eq!(log.line as usize, k + 1);
        let e: serde_json::Value = serde_json::from_str(line).expect("json");
        assert_eq!(e["event"], log.name.as_str(), "line {}", k + 1);
    }
}

#[test]
fn a_bad_run_directory_leaves_nothing_under_the_name() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("x.mcap");
    let e = export(&tmp.path().join("missing"), &out, Compression::Lz4).expect_err("missing");
    assert!(format!("{e:#}").contains("no such run directory"), "{e:#}");
    let dir = tmp.path().join("run");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("scenario.toml"), "name = \"x\"\n").expect("toml");
    std::fs::write(dir.join("trajectory.csv"), "t,id\n0,").expect("csv");
    assert!(export(&dir, &out, Compression::Lz4).is_err());
    assert!(!out.exists() && !part_path(&out).exists());
}

/// Every record of `bytes` through the `mcap` crate's linear reader with every
/// CRC checked (data section, summary, each chunk); the messages it found.
fn messages_checked(bytes: &[u8]) -> u64 {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );
    let mut rest = bytes;
    let mut messages = 0;
    while let Some(event) = reader.next_event() {
        match event.expect("a well-formed record with its CRCs right") {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, .. } => messages += u64::from(opcode == 0x05),
        }
    }
    messages
}

#[test]
fn run_mcap_has_every_crc_index_and_summary_right_under_every_compression() {
    use scentswarm_model::scenario::{Overrides, builtin};
    // About 4 MiB of records every 25 samples: several chunks.
    let mut s = builtin::random(200).expect("random");
    s.apply(&Overrides {
        duration_s: Some(100.0),
        ..Overrides::default()
    })
    .expect("overrides");
    let tmp = tempfile::tempdir().expect("tmp");
    for c in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let dir = tmp.path().join(format!("{c:?}"));
        let mut rec = RunRecorder::create_with(&dir, &s, Some(c)).expect("recorder");
        let m = Simulation::new(&s)
            .run(&mut rec, &mut |_, _| {})
            .expect("run");
        rec.finish(&m, "t", s.goal).expect("finish");
        let bytes = std::fs::read(dir.join(MCAP_FILE)).expect("run.mcap");
        let streamed = messages(&dir.join(MCAP_FILE));
        // Per sample: /tf, /scene, /metrics and a sense and cmd per vehicle; /events on top.
        let per_sample = 3 + 2 * s.vehicles.len();
        assert!(streamed.len() >= per_sample * (s.sample_count() as usize + 1));
        assert_eq!(messages_checked(&bytes), streamed.len() as u64, "{c:?}");

        let summary = mcap::Summary::read(&bytes)
            .expect("a summary")
            .expect("a summary section");
        let stats = summary.stats.as_ref().expect("statistics");
        assert_eq!(stats.message_count, streamed.len() as u64, "{c:?}");
        assert_eq!(
            stats.channel_message_counts.values().sum::<u64>(),
            stats.message_count
        );
        assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
        assert!(
            summary.chunk_indexes.len() >= 3,
            "{c:?}: {} chunks",
            summary.chunk_indexes.len()
        );
        assert_eq!(summary.channels.len(), 4 + 2 * s.vehicles.len());
        assert_eq!(
            summary.schemas.len(),
            6,
            "FrameTransforms, SceneUpdate, Log and three JSON schemas"
        );
        assert_eq!(
            stats.message_start_time,
            streamed.iter().map(|m| m.1).min().expect("messages")
        );
        assert_eq!(
            stats.message_end_time,
            streamed.iter().map(|m| m.1).max().expect("messages")
        );
        // Every message is found again through its chunk's message index.
        let mut indexed = 0;
        for chunk in &summary.chunk_indexes {
            for (channel, entries) in summary
                .read_message_indexes(&bytes, chunk)
                .expect("indexes")
            {
                indexed += entries.len();
                for e in entries.iter().take(1) {
                    let m = summary
                        .seek_message(&bytes, chunk, e)
                        .expect("an indexed message");
                    assert_eq!((m.channel.id, m.log_time), (channel.id, e.log_time));
                }
            }
        }
        assert_eq!(indexed, streamed.len(), "{c:?}");
        let names: Vec<_> = summary
            .metadata_indexes
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        assert_eq!(names, ["scenario", "run"]);
        let toml = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).expect("metadata");
        let on_disk = std::fs::read_to_string(dir.join("scenario.toml")).expect("scenario.toml");
        assert_eq!(toml.metadata["scenario.toml"], on_disk);
    }
}
