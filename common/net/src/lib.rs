//! The network side of scentswarm, in one place: how a process joins Zenoh
//! (as a client, or as the embedded router the agents connect to), how it
//! stops (SIGINT, SIGTERM, SIGHUP, or its launcher gone), how it logs, and the check of `ZENOH_RUNTIME`
//! (Zenoh panics at first use on a bad value, so it is checked at start).
//!
//! `scentswarm-model` and `scentswarm-protocol` stay free of I/O; the world, the agents and the
//! command line all open their sessions through this crate, so none of them
//! depends on another for it.

pub mod lifeline;
pub mod logging;
pub mod ports;
pub mod query;
pub mod ros2;
pub mod router;
pub mod runtime;
pub mod session;
pub mod shutdown;

/// The name of the machine this process runs on (its host name), for what a
/// process reports about itself; empty if the system will not say.
pub fn host_name() -> String {
    nix::unistd::gethostname()
        .ok()
        .and_then(|h| h.into_string().ok())
        .unwrap_or_default()
}

pub use router::{EmbeddedRouter, Network, WorldSession};
pub use session::{ClientOptions, DEFAULT_ENDPOINT, open_client};
pub use shutdown::shutdown_signal;
