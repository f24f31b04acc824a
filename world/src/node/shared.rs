//! What the Zenoh callbacks share with the sample loop.

use crate::faulty::FaultyLinks;
use crate::intake::CommandIntake;
use scentswarm_model::faults::FaultSpec;
use scentswarm_model::scenario::VehicleId;
use std::sync::atomic::AtomicU64;
use std::sync::{Mutex, MutexGuard, PoisonError};
use tokio::sync::Notify;

/// The world process's state that callbacks touch.
#[derive(Debug)]
pub(crate) struct Shared {
    /// Commands as they arrive (locked after `faults` wherever both are held).
    pub intake: Mutex<CommandIntake>,
    /// Woken when a command or a liveliness change arrives.
    pub notify: Notify,
    /// The latest `world/state` answer, as JSON.
    pub state: Mutex<Option<Vec<u8>>>,
    /// The same answer without its vehicles (for `world/state?vehicles=none`:
    /// a launcher watching ten thousand agents asks four times a second).
    pub brief: Mutex<Option<Vec<u8>>>,
    /// Liveliness changes not yet recorded as events.
    pub liveliness: Mutex<Vec<(VehicleId, bool)>>,
    /// Puts on `ctl/faults` refused.
    pub fault_requests: AtomicU64,
    /// Why the last refused put on `ctl/faults` was refused.
    pub fault_refusal: Mutex<Option<String>>,
    /// The faults in force (locked before `intake` wherever both are held).
    pub faults: Mutex<Option<FaultyLinks>>,
    /// A fault list put on `ctl/faults`, installed at the next sample.
    pub fault_puts: Mutex<Option<Vec<FaultSpec>>>,
    /// Fault lists installed so far (each reseeds the faults' generators).
    pub fault_profiles: AtomicU64,
}

/// Locks `m`. A callback that panicked while holding a lock leaves it
/// poisoned; what it guards is plain data that is never left half-written, so
/// the run goes on with it.
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}
