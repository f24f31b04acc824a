//! The one shutdown signal of every process of the swarm: Ctrl-C (SIGINT),
//! SIGTERM, a closed terminal (SIGHUP), or, for a process a launcher started,
//! that launcher gone ([`crate::lifeline`]). Each process stops the same way
//! whichever comes: its records closed, its summary printed where it has one,
//! and exit code 130.

/// The exit code of a process stopped by [`shutdown_signal`] (128 + SIGINT,
/// as a shell reports Ctrl-C).
pub const INTERRUPTED: u8 = 130;

/// Resolves at the first SIGINT, SIGTERM or SIGHUP, or when the launcher
/// that started this process is gone.
pub async fn shutdown_signal() {
    use tokio::signal::unix::{SignalKind, signal};
    let gone = crate::lifeline::launcher_gone();
    match (
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
        signal(SignalKind::hangup()),
    ) {
        (Ok(mut term), Ok(mut int), Ok(mut hup)) => {
            tokio::select! {
                _ = term.recv() => {}
                _ = int.recv() => {}
                _ = hup.recv() => {}
                () = gone => {}
            }
        }
        // Without signal handlers only the lifeline is left to wait for.
        _ => gone.await,
    }
}
