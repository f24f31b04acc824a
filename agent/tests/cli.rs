//! The `agent` binary's errors: one clear sentence, a non-zero exit, no panic.

use std::process::Command;

#[test]
fn bad_run_names_and_runtimes_are_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args(["--run", "x/y", "--id", "1"])
        .output()
        .expect("agent starts");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("x/y"));
    let o = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args(["--run", "ok", "--id", "1"])
        .env("ZENOH_RUNTIME", "(app:(worker_threads:0))")
        .output()
        .expect("agent starts");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("ZENOH_RUNTIME") && !err.contains("panicked"),
        "{err}"
    );
}
