//! Cross-check against Debian's fuzzylite 6.0: our exported .fll and .fis,
//! loaded and evaluated by fuzzylite, against `scentswarm eval`, on 2000 random
//! inputs plus every grid point and inputs with no neighbour in range.
//!
//! 1. The `fuzzylite` program. It fires a rule only if its weight exceeds its
//!    machine epsilon, 1e-6, so where some rule's weight lies in (0, 1e-6] it
//!    drops that rule. Everywhere else the outputs must agree to 1e-9; where it
//!    drops rules, the difference must be what dropping them explains (and small).
//! 2. fuzzylite's library with its epsilon set to 1e-12 (tests/fuzzylite/harness.cpp,
//!    built here with g++): every input must agree to 1e-9.
//!
//! Ignored by default because it needs `apt-get install fuzzylite libfuzzylite-dev g++`;
//! `.ci/run` installs them and runs this with `--ignored`, and it fails if they are absent.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::controller::fuzzy::{BEARING_TERMS, FuzzyInputs, RANGE_TERMS};
use std::path::Path;
use std::process::{Command, Stdio};

/// (φ°, α°, r m or none).
type Input = (f64, f64, Option<f64>);

fn inputs() -> Vec<Input> {
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut v: Vec<Input> = (0..2000)
        .map(|_| {
            (
                360.0 * rng.random::<f64>(),
                360.0 * rng.random::<f64>(),
                Some(1.5 + 8.5 * rng.random::<f64>()),
            )
        })
        .collect();
    for phi in [0.0, 90.0, 180.0, 270.0, 360.0] {
        for alpha in [0.0, 90.0, 180.0, 270.0, 360.0] {
            for r in [1.5, 3.0, 10.0] {
                v.push((phi, alpha, Some(r)));
            }
        }
    }
    for k in 0..50 {
        v.push((7.2 * f64::from(k), 0.0, None));
    }
    v
}

fn scentswarm_eval(rows: &[Input]) -> Vec<(f64, f64)> {
    use std::io::Write;
    let mut csv = String::from("phi_deg,alpha_deg,r_m\n");
    for (p, a, r) in rows {
        csv += &match r {
            Some(r) => format!("{p},{a},{r}\n"),
            None => format!("{p},{a},\n"),
        };
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_scentswarm"))
        .args(["eval", "--controller", "fuzzy"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("scentswarm starts");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(csv.as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("eval finishes");
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .skip(1)
        .map(|l| {
            let (a, b) = l.split_once(',').expect("two columns");
            (a.parse().expect("u1"), b.parse().expect("u2"))
        })
        .collect()
}

fn fuzzylite_eval(engine: &Path, format: &str, rows: &[Input], dir: &Path) -> Vec<(f64, f64)> {
    let data = dir.join(format!("in_{format}.fld"));
    let mut fld = String::from("goal_bearing neighbour_bearing neighbour_range\n");
    for (p, a, r) in rows {
        // No contact reads as α = 0°, r = 10 m (model.md §3).
        let (a, r) = r.map_or((0.0, 10.0), |r| (*a, r));
        fld += &format!("{p} {a} {r}\n");
    }
    std::fs::write(&data, fld).expect("write fld");
    let out_path = dir.join(format!("out_{format}.fld"));
    let status = Command::new("fuzzylite")
        .args(["-i"])
        .arg(engine)
        .args(["-if", format, "-of", "fld", "-o"])
        .arg(&out_path)
        .arg("-d")
        .arg(&data)
        .args(["-decimals", "15", "-dheader", "true", "-dinputs", "true"])
        .status()
        .expect("fuzzylite is not installed: apt-get install fuzzylite (.ci/run does)");
    assert!(status.success(), "fuzzylite failed on {}", engine.display());
    let text = std::fs::read_to_string(&out_path).expect("fuzzylite wrote its output");
    text.lines()
        .skip(1)
        .map(|l| {
            let cols: Vec<f64> = l
                .split_whitespace()
                .map(|v| v.parse().expect("number"))
                .collect();
            assert_eq!(cols.len(), 5, "inputs and two outputs: {l}");
            (cols[3], cols[4])
        })
        .collect()
}

/// Sum of the weights of the rules whose weight is in (0, 1e-6]: the rules the
/// `fuzzylite` program does not fire.
fn dropped_weight(row: &Input) -> f64 {
    let x = FuzzyInputs::from_degrees(row.0, row.2.map(|r| (r, row.1)));
    let mut dropped = 0.0;
    for a in BEARING_TERMS.map(|t| t.membership(x.goal_bearing_deg)) {
        for b in BEARING_TERMS.map(|t| t.membership(x.neighbour_bearing_deg)) {
            for c in RANGE_TERMS.map(|t| t.membership(x.neighbour_range_m)) {
                let w = a * b * c;
                if w > 0.0 && w <= 1e-6 {
                    dropped += w;
                }
            }
        }
    }
    dropped
}

fn export(format: &str, dir: &Path) -> std::path::PathBuf {
    let engine = dir.join(format!("scentswarm.{format}"));
    let st = Command::new(env!("CARGO_BIN_EXE_scentswarm"))
        .args(["export", "--format", format, "--out"])
        .arg(&engine)
        .status()
        .expect("export runs");
    assert!(st.success());
    engine
}

fn worst(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x.0 - y.0).abs().max((x.1 - y.1).abs()))
        .fold(0.0, f64::max)
}

#[test]
#[ignore = "needs Debian's fuzzylite; .ci/run installs it and runs this"]
fn the_fuzzylite_program_evaluates_our_exports_like_we_do() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rows = inputs();
    let ours = scentswarm_eval(&rows);
    assert_eq!(ours.len(), rows.len());
    for format in ["fll", "fis"] {
        let engine = export(format, dir.path());
        let theirs = fuzzylite_eval(&engine, format, &rows, dir.path());
        assert_eq!(theirs.len(), rows.len(), "{format}: one output per input");
        let (mut exact_rows, mut threshold_rows, mut worst_exact, mut worst_threshold) =
            (0, 0, 0.0f64, 0.0f64);
        for ((row, a), b) in rows.iter().zip(&ours).zip(&theirs) {
            let d = (a.0 - b.0).abs().max((a.1 - b.1).abs());
            let dropped = dropped_weight(row);
            if dropped == 0.0 {
                exact_rows += 1;
                worst_exact = worst_exact.max(d);
            } else {
                threshold_rows += 1;
                worst_threshold = worst_threshold.max(d);
                // Dropping weight w out of 1 moves a weighted average of values
                // within ±0.45 by at most about 0.9·w / (1 − w).
                assert!(
                    d <= 0.9 * dropped / (1.0 - dropped) + 1e-12,
                    "{format} {row:?}: {d}"
                );
            }
        }
        println!(
            "fuzzylite program, {format}: {exact_rows} inputs agree to {worst_exact:e}; \
             {threshold_rows} inputs with a rule weight below fuzzylite's 1e-6 epsilon differ by at most {worst_threshold:e}"
        );
        assert!(exact_rows >= 1000, "at least 1000 inputs compared exactly");
        assert!(
            worst_exact <= 1e-9,
            "{format}: fuzzylite differs by {worst_exact}"
        );
    }
}

#[test]
#[ignore = "needs Debian's libfuzzylite-dev and g++; .ci/run installs them and runs this"]
fn the_fuzzylite_library_at_full_precision_agrees_everywhere() {
    let dir = tempfile::tempdir().expect("temp dir");
    let harness = dir.path().join("harness");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzzylite/harness.cpp");
    let built = Command::new("g++")
        .args(["-O1", "-std=c++11", "-o"])
        .arg(&harness)
        .arg(&src)
        .arg("-lfuzzylite")
        .status()
        .expect("g++ is not installed (.ci/run installs it)");
    assert!(
        built.success(),
        "cannot build the fuzzylite harness: apt-get install libfuzzylite-dev"
    );
    let rows = inputs();
    let ours = scentswarm_eval(&rows);
    let mut data = String::new();
    for (p, a, r) in &rows {
        let (a, r) = r.map_or((0.0, 10.0), |r| (*a, r));
        data += &format!("{p} {a} {r}\n");
    }
    for format in ["fll", "fis"] {
        let engine = export(format, dir.path());
        use std::io::Write;
        let mut child = Command::new(&harness)
            .arg(&engine)
            .arg(format)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("harness starts");
        child
            .stdin
            .take()
            .expect("stdin")
            .write_all(data.as_bytes())
            .expect("write");
        let out = child.wait_with_output().expect("harness finishes");
        assert!(out.status.success(), "harness failed on {format}");
        let theirs: Vec<(f64, f64)> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| {
                let (a, b) = l.split_once(' ').expect("two numbers");
                (a.parse().expect("u1"), b.parse().expect("u2"))
            })
            .collect();
        assert_eq!(theirs.len(), rows.len(), "{format}: one output per input");
        let w = worst(&ours, &theirs);
        println!(
            "fuzzylite library (epsilon 1e-12), {format}: {} inputs, max |difference| = {w:e}",
            rows.len()
        );
        assert!(w <= 1e-9, "{format}: fuzzylite differs by {w}");
    }
}
