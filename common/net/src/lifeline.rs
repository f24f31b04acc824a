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

use std::io::{PipeReader, PipeWriter};
use std::os::fd::{AsFd, OwnedFd};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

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
    let watched = std::io::stdin()
        .as_fd()
        .try_clone_to_owned()
        .and_then(hung_up);
    match watched {
        Ok(gone) => {
            if let Err(e) = gone.await {
                tracing::warn!("cannot watch the launcher's lifeline (standard input): {e}");
                return std::future::pending().await;
            }
            tracing::warn!("the launcher that started this process is gone: stopping as on Ctrl-C");
        }
        Err(e) => {
            tracing::warn!("cannot watch the launcher's lifeline (standard input): {e}");
            std::future::pending().await
        }
    }
}

/// Resolves when every write end of the pipe `fd` reads from has closed. No
/// thread of its own (an agent is counted in threads, and ten thousand
/// agents are near `kernel.pid_max`): the pipe (a copy of standard input,
/// made non-blocking, as it is for every child sharing it) waits in the
/// runtime's epoll, and a read is only tried once it is readable.
fn hung_up(fd: OwnedFd) -> std::io::Result<impl Future<Output = std::io::Result<()>>> {
    let pipe = tokio::net::unix::pipe::Receiver::from_owned_fd(fd)?;
    Ok(async move {
        let mut buf = [0u8; 256];
        loop {
            pipe.readable().await?;
            match pipe.try_read(&mut buf) {
                Ok(0) => return Ok(()),
                // Bytes (a launcher of ours writes none) are dropped.
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::hung_up;
    use std::time::Duration;

    #[test]
    fn the_lifeline_ends_when_its_write_end_closes_and_not_before() {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(async {
            let (reader, writer) = std::io::pipe().expect("a pipe");
            let gone = tokio::spawn(hung_up(reader.into()).expect("watched"));
            // A byte written is no end; the write end still open, no end either.
            std::io::Write::write_all(&mut &writer, b"x").expect("write");
            tokio::time::sleep(Duration::from_millis(300)).await;
            assert!(!gone.is_finished(), "ended with its write end open");
            drop(writer);
            tokio::time::timeout(Duration::from_secs(5), gone)
                .await
                .expect("ended once the write end closed")
                .expect("the task")
                .expect("no error");
        });
    }
}
