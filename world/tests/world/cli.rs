//! The `world` binary's errors: one clear sentence, a non-zero exit, no panic.

use std::process::Command;

fn world(args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_world"))
        .args(args)
        .output()
        .expect("world starts");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_flags_and_busy_ports_are_clear_errors() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let out = out.to_str().expect("utf-8");
    let (ok, err) = world(&["--scenario", "nosuch", "--out", out]);
    assert!(!ok && err.contains("nosuch"), "{err}");
    let (ok, err) = world(&["--run", "a/b", "--out", out]);
    assert!(!ok && err.contains("a/b"), "{err}");
    let (ok, err) = world(&["--clock", "realtime", "--speed", "-1", "--out", out]);
    assert!(!ok && err.contains("--speed"), "{err}");
    let busy = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = busy.local_addr().expect("addr").port();
    let (ok, err) = world(&["--listen", &format!("tcp/127.0.0.1:{port}"), "--out", out]);
    assert!(!ok && err.contains("already in use"), "{err}");
}
