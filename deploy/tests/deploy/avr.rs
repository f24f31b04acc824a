//! The exported C controller on a simulated ATmega328P at 16 MHz: `scentswarm bench
//! avr` builds it with avr-gcc and runs it under simavr on the 75 grid points, all
//! 256 range bytes and 2000 random inputs; this test then runs `scentswarm eval
//! --controller fuzzy` (the real command) on the same quantised inputs and checks
//! every AVR output against it, and the cycle, flash and RAM bars from the report.
//!
//! Ignored by default because it needs `apt-get install gcc-avr avr-libc
//! binutils-avr libsimavr-dev libelf-dev pkg-config`; `.ci/run` installs them and
//! runs this with `--ignored`, and it fails if they are absent.

use scentswarm_cli::avr::{
    MAX_CYCLES, MAX_ERROR_MM_S, MAX_FLASH_BYTES, MAX_RAM_BYTES, parse_eval_output,
};
use std::io::Write;
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_scentswarm");

#[test]
#[ignore = "needs gcc-avr, avr-libc, libsimavr-dev (installed by .ci/run)"]
fn avr_outputs_match_scentswarm_eval_within_bars() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().to_str().expect("UTF-8 path");
    let o = Command::new(BIN)
        .args([
            "bench",
            "avr",
            "--avr-inputs",
            "2000",
            "--seed",
            "7",
            "--out",
            out,
        ])
        .output()
        .expect("scentswarm runs");
    let stdout = String::from_utf8_lossy(&o.stdout);
    println!("{stdout}");
    assert!(
        o.status.success(),
        "bench avr failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );

    let inputs = std::fs::read_to_string(dir.path().join("inputs.csv")).expect("inputs.csv");
    let mut eval = Command::new(BIN)
        .args(["eval", "--controller", "fuzzy"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("eval runs");
    eval.stdin
        .take()
        .expect("stdin")
        .write_all(inputs.as_bytes())
        .expect("write");
    let e = eval.wait_with_output().expect("eval finishes");
    assert!(e.status.success());
    let want =
        parse_eval_output(&String::from_utf8(e.stdout).expect("UTF-8")).expect("eval output");

    let avr = std::fs::read_to_string(dir.path().join("avr.csv")).expect("avr.csv");
    let rows: Vec<Vec<f64>> = avr
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), want.len());
    assert!(rows.len() >= 2000 + 75, "only {} calls", rows.len());
    let mut worst = 0.0f64;
    for (row, w) in rows.iter().zip(&want) {
        for k in 0..2 {
            worst = worst.max((row[3 + k] - w[k]).abs());
        }
        assert!(
            row[5] as u64 <= MAX_CYCLES,
            "{row:?}: more than {MAX_CYCLES} cycles"
        );
    }
    println!(
        "AVR vs scentswarm eval over {} calls: max |error| {worst:.4} mm/s",
        rows.len()
    );
    assert!(worst <= MAX_ERROR_MM_S);

    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("report.json")).expect("report.json"),
    )
    .expect("JSON");
    assert!(report["flash_bytes"].as_u64().expect("number") <= MAX_FLASH_BYTES);
    assert!(report["ram_bytes"].as_u64().expect("number") <= MAX_RAM_BYTES);
    assert_eq!(report["avr_equals_host"], true);
}

/// `fuzzy-fixed` (the Rust twin the in-process simulation runs for chip
/// vehicles) computes what the exported C computes, bit for bit, on all 2^24
/// inputs: the C built for the host (`host_all.c`) against the twin.
#[test]
#[ignore = "needs a host C compiler and the AVR tools' C sources (installed by .ci/run)"]
fn fuzzy_fixed_equals_the_exported_c_on_every_input() {
    use scentswarm_model::VehicleParams;
    use scentswarm_model::controller::FuzzyFixed;
    use scentswarm_model::controller::fuzzy_c::FixedInputs;
    let dir = tempfile::tempdir().expect("temp dir");
    scentswarm_cli::avr::prepare(dir.path()).expect("the C files");
    let c = scentswarm_cli::avr::host_outputs(dir.path()).expect("the host C runs");
    let twin = FuzzyFixed::for_params(VehicleParams::default()).expect("the table");
    let mut differ = Vec::new();
    for x in FixedInputs::all() {
        let want = c[scentswarm_cli::avr::host_index(x)];
        let got = twin.evaluate(x);
        if got != want && differ.len() < 10 {
            differ.push(format!("{x:?}: C {want:?}, twin {got:?}"));
        }
    }
    assert!(
        differ.is_empty(),
        "fuzzy-fixed differs from the C:\n{}",
        differ.join("\n")
    );
    println!("fuzzy-fixed = the exported C on all {} inputs", 1u32 << 24);
}
