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
