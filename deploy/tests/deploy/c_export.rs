//! The fixed-point C export on the host: `scentswarm export --format c` writes
//! the two files, they build as strict C99 with no floating-point registers, and
//! on all 2^24 inputs they stay within 2 mm/s of the floating-point controller
//! (within rounding at the 75 grid points). Needs only the host's C compiler.

use scentswarm_cli::avr::{
    MAX_ERROR_MM_S, float_controller, grid_inputs, host_index, host_max_error, host_outputs,
    prepare, reference_mm_s,
};
use scentswarm_model::controller::fuzzy_c::{FixedInputs, HEADER_FILE, SOURCE_FILE};
use std::process::Command;

fn scentswarm(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_scentswarm"))
        .args(args)
        .output()
        .expect("scentswarm runs")
}

#[test]
fn export_c_writes_header_and_source() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("c");
    let o = scentswarm(&[
        "export",
        "--format",
        "c",
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let header = std::fs::read_to_string(out.join(HEADER_FILE)).expect("header");
    let source = std::fs::read_to_string(out.join(SOURCE_FILE)).expect("source");
    assert!(header.contains("int16_t *u1_mm_s, int16_t *u2_mm_s);"));
    assert!(source.contains("PROGMEM"));

    let o = scentswarm(&["export", "--format", "c"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out DIR"));
    let o = scentswarm(&[
        "export",
        "--format",
        "c",
        "--and",
        "min",
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("product AND only"));
}

#[test]
fn host_build_matches_the_float_controller_on_every_input() {
    let dir = tempfile::tempdir().expect("temp dir");
    prepare(dir.path()).expect("export");
    let outputs = host_outputs(dir.path()).expect("host C builds and runs");

    let worst = host_max_error(&outputs);
    println!("host C vs floating point, all 2^24 inputs: max |error| {worst:.4} mm/s");
    assert!(worst <= MAX_ERROR_MM_S, "max error {worst} mm/s");

    // At a grid point only the final rounding to whole mm/s (and the table's 1/32 mm/s) remains.
    let fuzzy = float_controller();
    for x in grid_inputs() {
        let want = reference_mm_s(&fuzzy, x);
        let got = outputs[host_index(x)];
        for w in 0..2 {
            let e = (f64::from(got[w]) - want[w]).abs();
            assert!(e <= 0.5 + 1.0 / 32.0, "{x:?}: {} vs {}", got[w], want[w]);
        }
    }
    // No neighbour reads as 10 m straight ahead, whatever the bearing byte says.
    for n in [0u8, 77, 200] {
        let none = FixedInputs {
            goal_bearing: 50,
            neighbour_bearing: n,
            neighbour_range: 255,
        };
        let ahead = FixedInputs {
            neighbour_bearing: 0,
            neighbour_range: 160,
            ..none
        };
        assert_eq!(outputs[host_index(none)], outputs[host_index(ahead)]);
    }
}
