//! Logging set-up shared by every binary: one filter, colours only on a terminal.

use std::io::IsTerminal;

/// The log filter of every process: `RUST_LOG` if set, else `default` (where
/// Zenoh's connection attempts are not logged: a failure to connect is reported
/// once, as an error). Zenoh's session logs warnings only, whatever `RUST_LOG`
/// says, because at debug level it prints its whole configuration, passwords
/// included.
pub fn log_filter(default: &str) -> tracing_subscriber::EnvFilter {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            "{default},zenoh::net::runtime::orchestrator=error"
        ))
    });
    match "zenoh::api::session=warn".parse() {
        Ok(d) => filter.add_directive(d),
        Err(_) => filter,
    }
}

/// Logs to stderr with [`log_filter`]`(default)`; ANSI colours only when stderr
/// is a terminal, so log files stay plain text.
pub fn init(default: &str) {
    tracing_subscriber::fmt()
        .with_env_filter(log_filter(default))
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .init();
}
