//! The `scentswarm` binary as a user runs it: files written, errors named, runs repeatable.

use std::path::Path;
use std::process::{Command, Output, Stdio};

fn scentswarm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scentswarm"))
}

fn run(args: &[&str]) -> Output {
    scentswarm()
        .args(args)
        .output()
        .expect("the scentswarm binary starts")
}

fn run_with_stdin(args: &[&str], input: &str) -> Output {
    use std::io::Write;
    let mut child = scentswarm()
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the scentswarm binary starts");
    child
        .stdin
        .take()
        .expect("stdin is piped")
        .write_all(input.as_bytes())
        .expect("write stdin");
    child.wait_with_output().expect("scentswarm finishes")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn sim(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sim", "--out", out.to_str().expect("utf-8 path")];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn sim_writes_the_whole_run_directory() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let o = sim(&out, &["--scenario", "multi", "--duration", "60"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("collisions"), "prints a summary");
    for f in [
        "scenario.toml",
        "trajectory.csv",
        "events.jsonl",
        "metrics.json",
        "paths.svg",
        "paths.png",
    ] {
        let meta = std::fs::metadata(out.join(f)).unwrap_or_else(|_| panic!("{f} written"));
        assert!(meta.len() > 0, "{f} is empty");
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("csv");
    let header = csv.lines().next().expect("header");
    assert!(
        header.starts_with("t,id,x_c,y_c,theta,x_p,y_p,u1,u2,phi,range,alpha"),
        "{header}"
    );
    assert_eq!(
        csv.lines().count(),
        1 + 10 * 61,
        "one row per vehicle per sample"
    );
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).expect("metrics"))
            .expect("metrics.json is JSON");
    assert_eq!(metrics["summary"]["vehicles"], 10);
    let png = std::fs::read(out.join("paths.png")).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // The resolved scenario is itself a valid scenario file.
    let v = run(&[
        "validate",
        out.join("scenario.toml").to_str().expect("utf-8"),
    ]);
    assert!(v.status.success(), "{}", text(&v.stderr));
}

#[test]
fn same_scenario_and_seed_give_byte_identical_trajectories() {
    let dir = tempfile::tempdir().expect("temp dir");
    let read = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        let o = sim(
            &out,
            &[
                "--scenario",
                "ring",
                "--agents",
                "12",
                "--seed",
                seed,
                "--duration",
                "120",
            ],
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        std::fs::read(out.join("trajectory.csv")).expect("csv")
    };
    let a = read("a", "7");
    let b = read("b", "7");
    let c = read("c", "8");
    assert!(a == b, "same seed, different bytes");
    assert!(a != c, "a different seed must change the noise");
}

#[test]
fn eval_computes_and_names_bad_lines() {
    let ok = run_with_stdin(
        &["eval", "--controller", "exact"],
        "phi_deg,alpha_deg,r_m\n0,0,\n90,0,\n",
    );
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let out = text(&ok.stdout);
    let rows: Vec<&str> = out.lines().collect();
    assert_eq!(rows[0], "u1,u2");
    assert_eq!(
        rows[1], "0.1136,0.1136",
        "goal ahead, no neighbour: both wheels at k"
    );
    let u: Vec<f64> = rows[2]
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    assert!(u[1] > u[0], "goal to the left turns left");

    let bad = run_with_stdin(
        &["eval", "--controller", "fuzzy"],
        "phi_deg,alpha_deg,r_m\n0,0,3\n10,abc,3\n",
    );
    assert!(!bad.status.success());
    let err = text(&bad.stderr);
    assert!(err.contains("line 3") && err.contains("alpha_deg"), "{err}");

    let header = run_with_stdin(&["eval", "--controller", "fuzzy"], "phi,alpha,r\n0,0,3\n");
    assert!(!header.status.success());
    assert!(
        text(&header.stderr).contains("line 1"),
        "{}",
        text(&header.stderr)
    );
}

#[test]
fn bad_scenarios_and_flags_are_clear_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("bad.toml");
    std::fs::write(
        &file,
        "duration_s = 10\n[params]\nv_max_m_s = -1\n[layout]\nkind = \"ring\"\ncount = 3\n",
    )
    .expect("write");
    let o = run(&["validate", file.to_str().expect("utf-8")]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("bad.toml:3") && err.contains("params.v_max_m_s"),
        "{err}"
    );

    let cases: [(&[&str], &str); 4] = [
        (&["--scenario", "multi", "--agents", "4"], "--agents"),
        (&["--scenario", "nosuch"], "nosuch"),
        (
            &["--scenario", "multi", "--duration", "10.5"],
            "whole number",
        ),
        (&["--scenario", "ring", "--agents", "0"], "--agents"),
    ];
    for (flags, names) in cases {
        let o = sim(&dir.path().join("x"), flags);
        let err = text(&o.stderr);
        assert!(!o.status.success(), "{flags:?} must fail");
        assert!(err.contains(names), "{flags:?}: {err}");
        assert!(!err.contains("panicked"), "{flags:?} panicked: {err}");
    }
    assert!(
        !dir.path().join("x").exists(),
        "a rejected run writes nothing"
    );
}

#[test]
fn every_shipped_scenario_file_is_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("deploy/scenarios exists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "ships example scenarios");
    for f in files {
        let o = run(&["validate", f.to_str().expect("utf-8")]);
        assert!(o.status.success(), "{}: {}", f.display(), text(&o.stderr));
    }
}

#[test]
fn export_writes_both_formats() {
    let fis = run(&["export", "--format", "fis"]);
    assert!(fis.status.success());
    assert!(text(&fis.stdout).starts_with("[System]\nName='scentswarm_fuzzy'"));
    let fll = run(&["export", "--format", "fll", "--and", "min"]);
    assert!(text(&fll.stdout).contains("conjunction: Minimum"));
}
