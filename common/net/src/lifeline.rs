//! How a process that a launcher started (`scentswarm up`, `scentswarm
//! host`, a bench) learns that its launcher is gone, however it went: Ctrl-C,
//! a closed terminal, SIGKILL, a crash, the OOM killer.
//!
//! The launcher makes one pipe, keeps its write end for its whole life and
//! never writes to it, and hands each child a copy of the read end as its
//! standard input, with [`ENV`] set to [`ON_STDIN`]. When the launcher's
//! process ends the kernel closes the write end, the child reads end-of-file,
//! and [`launcher_gone`] resolves: [`crate::shutdown_signal`] includes it, so
//! the child stops as on Ctrl-C (its records closed, exit code 130).
//!
//! Why a pipe rather than Linux's parent-death signal (`PR_SET_PDEATHSIG`):
//! that signal follows the *thread* that forked the child, so a child started
//! from one of tokio's pooled threads would be signalled when that thread
//! retires; it has to be set between fork and exec, which needs unsafe code
//! (the workspace forbids it); and it is Linux's alone. The pipe follows the
//! launcher's process, needs no unsafe code, and works on any Unix.
//!
//! A process started by hand has no lifeline ([`ENV`] unset): its standard
//! input is the user's, and nothing about it changes. An agent started by
//! `up` holds `up`'s lifeline, not the world's, so it still rides out a world
//! that is killed and resumed.

use std::io::{PipeReader, PipeWriter, Read};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use tokio::sync::watch;

/// The environment variable that tells a child it holds a lifeline.
pub const ENV: &str = "SCENTSWARM_LIFELINE";
/// [`ENV`]'s value: the lifeline is this process's standard input.
pub const ON_STDIN: &str = "stdin";

/// Whether this process was started holding a lifeline.
pub fn is_held() -> bool {
    std::env::var(ENV).is_ok_and(|v| v == ON_STDIN)
}

/// This process's end of its children's lifeline: one pipe for the whole
/// process, its write end held until the process ends (never written to), a
/// copy of its read end each child's standard input.
struct Held {
    reader: PipeReader,
    _writer: PipeWriter,
}

/// Gives the child that `cmd` will start this process's lifeline: its
/// standard input (whatever `cmd` said before) and [`ENV`]. Whatever ends
/// this process, the child then sees it and stops.
pub fn hand_to(cmd: &mut Command) -> std::io::Result<()> {
    static HELD: OnceLock<Result<Held, String>> = OnceLock::new();
    let held = HELD.get_or_init(|| {
        std::io::pipe()
            .map(|(reader, writer)| Held {
                reader,
                _writer: writer,
            })
            .map_err(|e| e.to_string())
    });
    let reader = match held {
        Ok(h) => h.reader.try_clone()?,
        Err(e) => {
            return Err(std::io::Error::other(format!(
                "cannot make the children's lifeline (a pipe): {e}"
            )));
        }
    };
    cmd.stdin(Stdio::from(reader)).env(ENV, ON_STDIN);
    Ok(())
}

/// Resolves once the launcher that started this process is gone (its end of
/// the lifeline closed); never, for a process started by hand.
pub async fn launcher_gone() {
    if !is_held() {
        return std::future::pending().await;
    }
    let mut gone = watcher().clone();
    // An error means the watching thread could not start: nothing to wait for.
    if gone.wait_for(|g| *g).await.is_err() {
        return std::future::pending().await;
    }
    tracing::warn!("the launcher that started this process is gone: stopping as on Ctrl-C");
}

/// The one thread that reads standard input until end-of-file, started at
/// the first call; its flag turns true then (and stays true).
fn watcher() -> &'static watch::Receiver<bool> {
    static GONE: OnceLock<watch::Receiver<bool>> = OnceLock::new();
    GONE.get_or_init(|| {
        let (tx, rx) = watch::channel(false);
        let started = std::thread::Builder::new()
            .name("lifeline".into())
            .spawn(move || {
                read_to_end(&mut std::io::stdin().lock());
                let _ = tx.send(true);
            });
        if let Err(e) = started {
            tracing::warn!("cannot watch the launcher's lifeline: {e}");
        }
        rx
    })
}

/// Reads (and drops) what comes until end-of-file or an error other than an
/// interrupted read: the launcher writes nothing, so either means it is gone.
fn read_to_end(r: &mut impl Read) {
    let mut buf = [0u8; 256];
    loop {
        match r.read(&mut buf) {
            Ok(0) => return,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::read_to_end;

    #[test]
    fn the_lifeline_ends_when_its_write_end_closes_and_not_before() {
        let (mut reader, writer) = std::io::pipe().expect("a pipe");
        let (tx, rx) = std::sync::mpsc::channel();
        let t = std::thread::spawn(move || {
            read_to_end(&mut reader);
            tx.send(()).expect("the test waits");
        });
        // A byte written is no end; the write end still open, no end either.
        std::io::Write::write_all(&mut &writer, b"x").expect("write");
        assert!(
            rx.recv_timeout(std::time::Duration::from_millis(300))
                .is_err(),
            "ended with its write end open"
        );
        drop(writer);
        rx.recv_timeout(std::time::Duration::from_secs(5))
            .expect("ended once the write end closed");
        t.join().expect("reader thread");
    }
}
