//! Loopback ports for the processes a bench or a test starts, taken without
//! the bind-drop-reuse race.
//!
//! Binding port 0, reading the port and closing the socket leaves a window in
//! which the kernel may hand the same port to anyone else: as the ephemeral
//! port of an outgoing connection (every Zenoh client makes them), or to
//! another test that did the same. Here a port is picked *below* the kernel's
//! ephemeral range (`net.ipv4.ip_local_port_range`), which the kernel never
//! hands out by itself, and reserved with an exclusive lock on the file
//! `scentswarm-ports/PORT.lock` in the temporary directory, held until this
//! process ends; another process of ours (Rust or the Python test kit, which
//! takes the same locks) skips a port whose lock it cannot take. A port that
//! something outside listens on already is skipped too.

use anyhow::{Context, bail};
use std::fs::File;
use std::net::{Ipv4Addr, TcpListener, UdpSocket};
use std::path::PathBuf;
use std::sync::Mutex;

/// How many ports below the ephemeral range are taken from.
const SPAN: u16 = 10_000;
/// The lowest port ever picked (the ones below are for system services).
const LOWEST: u16 = 10_000;

/// The ports this process holds, with their locks (released when it ends).
static HELD: Mutex<Vec<(u16, File)>> = Mutex::new(Vec::new());

/// The range ports are picked from: the [`SPAN`] ports below the ephemeral
/// range, or above it when there is no room below.
fn range() -> std::ops::Range<u16> {
    let (lo, hi) = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|s| {
            let mut it = s.split_whitespace().map(str::parse::<u16>);
            Some((it.next()?.ok()?, it.next()?.ok()?))
        })
        .unwrap_or((32_768, 60_999));
    if lo >= LOWEST + SPAN {
        lo - SPAN..lo
    } else {
        hi.saturating_add(1).max(LOWEST)..u16::MAX
    }
}

/// Reserves a loopback port (TCP and UDP both free now) for the rest of this
/// process's life, and returns it.
pub fn reserve() -> anyhow::Result<u16> {
    let dir = std::env::temp_dir().join("scentswarm-ports");
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create the port locks' directory {}", dir.display()))?;
    let range = range();
    let len = u32::from(range.end - range.start).max(1);
    // Start where this process's id points, so that processes rarely contend.
    let offset = std::process::id() % len;
    let mut held = HELD
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    for i in 0..len {
        let port = range.start + u16::try_from((offset + i) % len).unwrap_or(0);
        if held.iter().any(|(p, _)| *p == port) {
            continue;
        }
        let Some(lock) = take_lock(dir.join(format!("{port}.lock"))) else {
            continue;
        };
        let free = TcpListener::bind((Ipv4Addr::LOCALHOST, port)).is_ok()
            && UdpSocket::bind((Ipv4Addr::LOCALHOST, port)).is_ok();
        if free {
            held.push((port, lock));
            return Ok(port);
        }
    }
    bail!(
        "no loopback port free in {}..{} (each locked by another process of ours or in use)",
        range.start,
        range.end
    )
}

/// The lock on `path`, if no other process holds it.
fn take_lock(path: PathBuf) -> Option<File> {
    let f = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .ok()?;
    f.try_lock().ok()?;
    Some(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reserved_ports_differ_sit_below_the_ephemeral_range_and_are_locked() {
        let a = reserve().expect("a port");
        let b = reserve().expect("another port");
        assert_ne!(a, b);
        let r = range();
        assert!(r.contains(&a) && r.contains(&b), "{a}, {b} outside {r:?}");
        // Another open file description cannot take the lock this process holds.
        let path = std::env::temp_dir()
            .join("scentswarm-ports")
            .join(format!("{a}.lock"));
        assert!(take_lock(path).is_none(), "port {a}'s lock is not held");
        // The port itself is free to bind for whoever it is given to.
        TcpListener::bind((Ipv4Addr::LOCALHOST, a)).expect("the reserved port binds");
    }
}
