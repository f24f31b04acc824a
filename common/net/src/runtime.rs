//! `ZENOH_RUNTIME`: Zenoh's runtime threads per process, checked against the
//! schema zenoh-runtime parses (Zenoh panics at first use on a bad value).

use anyhow::bail;
use serde::Deserialize;

/// The thread budget an agent runs with when launched by `scentswarm up`: one
/// worker for everything (with [`block_on_zenoh`], an agent has 2 threads
/// instead of 7–9, with no loss of speed).
pub const LEAN_ZENOH_RUNTIME: &str = "(app:(worker_threads:1,max_blocking_threads:1),acc:(handover:app),tx:(handover:app),rx:(handover:app),net:(handover:app))";

/// Runs `future` to its end on the calling thread, with Zenoh's own
/// application runtime (its `app` worker) driving I/O, timers and spawned
/// tasks: a process that needs no threads beyond Zenoh's builds no tokio
/// runtime of its own. An agent on [`LEAN_ZENOH_RUNTIME`] so runs on two
/// threads, this one and Zenoh's one worker (ten thousand agents are near
/// `kernel.pid_max`, which every thread counts against). Call
/// [`check_zenoh_runtime_env`] first: Zenoh builds that runtime from
/// `ZENOH_RUNTIME` at first use and panics on a bad value.
pub fn block_on_zenoh<F: Future>(future: F) -> F::Output {
    zenoh::internal::runtime::ZRuntime::Application.block_on(future)
}

/// One Zenoh runtime's parameters, as zenoh-runtime reads them.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // read only to validate
struct RuntimeParam {
    worker_threads: Option<usize>,
    max_blocking_threads: Option<usize>,
    handover: Option<RuntimeName>,
}

#[derive(Debug, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
enum RuntimeName {
    App,
    Acc,
    Tx,
    Rx,
    Net,
}

/// The runtimes zenoh-runtime knows, each optional.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuntimePool {
    app: Option<RuntimeParam>,
    acc: Option<RuntimeParam>,
    tx: Option<RuntimeParam>,
    rx: Option<RuntimeParam>,
    net: Option<RuntimeParam>,
}

/// Checks a `ZENOH_RUNTIME` value against the schema zenoh-runtime parses, so a
/// bad value is one clear error at start instead of a panic at first use.
pub fn check_zenoh_runtime(value: &str) -> anyhow::Result<()> {
    // zenoh-runtime parses with RON's implicit_some extension: do the same.
    let pool: RuntimePool = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(value)
        .map_err(|e| anyhow::anyhow!("ZENOH_RUNTIME is not valid: {e}"))?;
    let named = [
        ("app", &pool.app),
        ("acc", &pool.acc),
        ("tx", &pool.tx),
        ("rx", &pool.rx),
        ("net", &pool.net),
    ];
    for (name, p) in named {
        if let Some(p) = p
            && (p.worker_threads == Some(0) || p.max_blocking_threads == Some(0))
        {
            bail!("ZENOH_RUNTIME: {name} needs at least one thread");
        }
    }
    Ok(())
}

/// Checks the `ZENOH_RUNTIME` of this process's environment, if set.
pub fn check_zenoh_runtime_env() -> anyhow::Result<()> {
    match std::env::var("ZENOH_RUNTIME") {
        Ok(v) => check_zenoh_runtime(&v),
        Err(std::env::VarError::NotPresent) => Ok(()),
        Err(e) => bail!("ZENOH_RUNTIME: {e}"),
    }
}

/// Raises this process's soft limit of open files to its hard limit (a router
/// of 1 000 agents holds more sockets than the common soft limit of 1 024) and
/// returns the limit now in force; on failure it says so in the log and keeps
/// the old one.
pub fn raise_open_file_limit() -> u64 {
    use nix::sys::resource::{Resource, getrlimit, setrlimit};
    match getrlimit(Resource::RLIMIT_NOFILE) {
        Ok((soft, hard)) if soft < hard => match setrlimit(Resource::RLIMIT_NOFILE, hard, hard) {
            Ok(()) => hard,
            Err(e) => {
                tracing::warn!("cannot raise the open-file limit from {soft} to {hard}: {e}");
                soft
            }
        },
        Ok((soft, _)) => soft,
        Err(e) => {
            tracing::warn!("cannot read the open-file limit: {e}");
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lean_runtime_is_valid_and_bad_ones_are_not() {
        check_zenoh_runtime(LEAN_ZENOH_RUNTIME).expect("the launcher's value is valid");
        check_zenoh_runtime("(rx:(handover:app),app:(worker_threads:2))")
            .expect("the zenoh docs' form");
        for bad in [
            "(",
            "(app:(worker_threads:0))",
            "(app:(workers:1))",
            "(foo:(worker_threads:1))",
            "42",
            "(rx:(handover:gpu))",
        ] {
            assert!(check_zenoh_runtime(bad).is_err(), "{bad}");
        }
    }
}
