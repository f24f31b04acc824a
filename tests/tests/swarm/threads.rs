//! `scentswarm sim --threads N`: a run spread over any number of threads writes
//! the same trajectory, events and metrics as one thread, byte for byte.

use crate::support::bin;

fn sim(threads: &str, out: &std::path::Path) {
    let o = std::process::Command::new(bin("scentswarm"))
        .args([
            "sim",
            "--scenario",
            "random",
            "--agents",
            "5000",
            "--duration",
            "3",
        ])
        .args(["--seed", "11", "--threads", threads, "--out"])
        .arg(out)
        .output()
        .expect("scentswarm sim");
    assert!(
        o.status.success(),
        "sim --threads {threads}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn sim_writes_the_same_run_on_one_thread_and_on_two_and_three() {
    let dir = tempfile::tempdir().expect("tmp");
    let one = dir.path().join("1");
    sim("1", &one);
    // Two: on this machine's two cores, each thread pinned to its own; three: none pinned.
    for threads in ["2", "3"] {
        let many = dir.path().join(threads);
        sim(threads, &many);
        for file in ["trajectory.csv", "events.jsonl", "metrics.json"] {
            let a = std::fs::read(one.join(file)).expect(file);
            let b = std::fs::read(many.join(file)).expect(file);
            assert!(
                a.len() > 1000 || file != "trajectory.csv",
                "{file} is nearly empty"
            );
            assert!(a == b, "{file} differs between one thread and {threads}");
        }
    }
    let bad = std::process::Command::new(bin("scentswarm"))
        .args(["sim", "--threads", "0", "--out"])
        .arg(dir.path().join("bad"))
        .output()
        .expect("scentswarm sim");
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("--threads"), "{err}");
}
