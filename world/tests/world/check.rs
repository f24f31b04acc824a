//! The checker (`scentswarm_records::check`) on a real run (with a collision
//! and faults) and on copies of it doctored one way each: every kind of
//! violation must be found.

use scentswarm_model::scenario::file;
use scentswarm_records::RunRecorder;
use scentswarm_records::check::{Verdict, check};
use scentswarm_world::Simulation;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};

/// Thirty fuzzy vehicles close on a ring under bursty loss with a long hold:
/// seed 3 has three collisions; a partition starts and ends.
const COLLIDING: &str = r#"
name = "collide"
seed = 3
duration_s = 120
controller = "fuzzy"
cmd_timeout_samples = 20

[layout]
kind = "ring"
count = 30
radius_m = 12

[[faults]]
kind = "burst"
p = 0.1
r = 0.1

[[faults]]
kind = "partition"
ids = [4]
start_s = 30
duration_s = 10
"#;

struct Run {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
}

fn run() -> Run {
    let tmp = tempfile::tempdir().expect("a temporary directory");
    let dir = tmp.path().join("run");
    let s = file::parse("collide.toml", COLLIDING, "collide").expect("the scenario parses");
    let mut rec = RunRecorder::create_with(&dir, &s, None).expect("the run directory");
    let metrics = Simulation::new(&s)
        .run(&mut rec, &mut |_, _| {})
        .expect("the run");
    rec.finish(&metrics, "collide", s.goal)
        .expect("the records finish");
    Run { _tmp: tmp, dir }
}

fn lines(dir: &Path, name: &str) -> Vec<String> {
    fs::read_to_string(dir.join(name))
        .expect("the file reads")
        .lines()
        .map(str::to_owned)
        .collect()
}

fn write(dir: &Path, name: &str, lines: &[String]) {
    fs::write(dir.join(name), lines.join("\n") + "\n").expect("the file writes");
}

/// The violations' lines of `kind`.
fn of(v: &Verdict, kind: &str) -> Vec<String> {
    v.violations
        .iter()
        .filter(|x| x.kind == kind)
        .map(|x| x.what.clone())
        .collect()
}

#[test]
fn a_true_run_passes_with_its_collision_and_faults() {
    let r = run();
    let v = check(&r.dir).expect("the records read");
    assert!(v.passed(), "{:#?}", v.lines());
    assert_eq!((v.vehicles, v.samples), (30, 121));
    assert!(v.contacts >= 1, "the run must hold a collision to check");
    let events = lines(&r.dir, "events.jsonl");
    assert!(events.iter().any(|l| l.contains("fault_ended")));
}

#[test]
fn a_missing_sample_is_found() {
    let r = run();
    let mut rows = lines(&r.dir, "trajectory.csv");
    // Line 1 is the header; 30 rows a sample: line 30·50 + 8 is vehicle 6 at sample 50.
    let gone = rows.remove(30 * 50 + 7);
    assert!(gone.starts_with("50,6,"), "{gone}");
    write(&r.dir, "trajectory.csv", &rows);
    let v = check(&r.dir).expect("the records read");
    assert_eq!(of(&v, "samples"), ["sample 50 is missing for vehicle 6"]);
}

#[test]
fn a_duplicated_sample_is_found() {
    let r = run();
    let mut rows = lines(&r.dir, "trajectory.csv");
    let again = rows[30 * 70 + 1].clone();
    rows.insert(30 * 70 + 2, again);
    write(&r.dir, "trajectory.csv", &rows);
    let v = check(&r.dir).expect("the records read");
    let found = of(&v, "samples");
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].starts_with("vehicle 0 has sample 70 twice"),
        "{found:?}"
    );
}

#[test]
fn a_teleport_is_found() {
    let r = run();
    let mut rows = lines(&r.dir, "trajectory.csv");
    let k = 30 * 90 + 1 + 3;
    let mut f: Vec<String> = rows[k].split(',').map(str::to_owned).collect();
    assert_eq!((f[0].as_str(), f[1].as_str()), ("90", "3"));
    let x: f64 = f[2].parse().expect("x_c");
    f[2] = (x + 1e-6).to_string();
    rows[k] = f.join(",");
    write(&r.dir, "trajectory.csv", &rows);
    let v = check(&r.dir).expect("the records read");
    let found = of(&v, "transition");
    // Sample 90 is off its transition, and sample 91 off the one from 90; P
    // no longer sits a ahead of the centre.
    assert!(
        found
            .iter()
            .any(|l| l.starts_with("vehicle 3 at sample 90 ") && l.contains("1.000e-6 m")),
        "{found:?}"
    );
    assert!(found.iter().any(|l| l.contains("P is")), "{found:?}");
}

#[test]
fn an_unreported_collision_is_found() {
    let r = run();
    let events = lines(&r.dir, "events.jsonl");
    let kept: Vec<String> = events
        .iter()
        .filter(|l| !l.contains("\"collision\""))
        .cloned()
        .collect();
    assert!(kept.len() < events.len(), "the run has a collision");
    write(&r.dir, "events.jsonl", &kept);
    let v = check(&r.dir).expect("the records read");
    let found = of(&v, "collision");
    assert!(!found.is_empty(), "{:#?}", v.lines());
    assert!(
        found
            .iter()
            .all(|l| l.contains("events.jsonl reports no collision")),
        "{found:?}"
    );
    // metrics.json still counts it.
    assert!(
        of(&v, "metrics")
            .iter()
            .any(|l| l.starts_with("metrics.json summary collision_events")),
        "{:#?}",
        v.lines()
    );
}

#[test]
fn a_reported_collision_that_did_not_happen_is_found() {
    let r = run();
    let mut events = lines(&r.dir, "events.jsonl");
    let at = events.len() - 1;
    events.insert(
        at,
        r#"{"event":"collision","t":60.0,"a":1,"b":2,"x":0.0,"y":0.0}"#.into(),
    );
    write(&r.dir, "events.jsonl", &events);
    let v = check(&r.dir).expect("the records read");
    assert!(
        of(&v, "collision").iter().any(|l| l.contains(
            "collision of vehicles 1 and 2 at t = 60 s that the trajectory does not show"
        )),
        "{:#?}",
        v.lines()
    );
}

#[test]
fn counters_that_disagree_with_the_records_are_found() {
    let r = run();
    let text = fs::read_to_string(r.dir.join("metrics.json")).expect("metrics.json");
    let mut json: Value = serde_json::from_str(&text).expect("metrics.json parses");
    let n = json["summary"]["lost_samples"].as_u64().expect("a count");
    assert!(n > 0, "the run lost samples");
    json["summary"]["lost_samples"] = Value::from(n + 1);
    fs::write(r.dir.join("metrics.json"), json.to_string()).expect("metrics.json writes");
    let v = check(&r.dir).expect("the records read");
    assert_eq!(
        of(&v, "metrics"),
        [format!(
            "metrics.json summary lost_samples is {}, the records show {n}",
            n + 1
        )]
    );
}

#[test]
fn a_fault_without_its_start_or_a_run_without_its_end_is_found() {
    let r = run();
    let events = lines(&r.dir, "events.jsonl");
    let no_start: Vec<String> = events
        .iter()
        .filter(|l| !l.contains("fault_started"))
        .cloned()
        .collect();
    write(&r.dir, "events.jsonl", &no_start);
    let v = check(&r.dir).expect("the records read");
    assert!(
        of(&v, "faults")
            .iter()
            .any(|l| l.contains("fault 1 ended without having started")),
        "{:#?}",
        v.lines()
    );
    let unfinished: Vec<String> = events
        .iter()
        .filter(|l| !l.contains("run_finished") && !l.contains("fault_ended"))
        .cloned()
        .collect();
    write(&r.dir, "events.jsonl", &unfinished);
    let v = check(&r.dir).expect("the records read");
    assert!(
        of(&v, "run")
            .iter()
            .any(|l| l.starts_with("events.jsonl has no run_finished")),
        "{:#?}",
        v.lines()
    );
    assert!(
        of(&v, "faults")
            .iter()
            .any(|l| l.starts_with("fault 1 started at t = 30 s")),
        "{:#?}",
        v.lines()
    );
}

#[test]
fn a_missing_directory_is_an_error_not_a_verdict() {
    let e = check(Path::new("/nonexistent/run")).expect_err("no directory");
    assert!(e.to_string().contains("no such run directory"), "{e}");
}
