//! What the Zenoh callbacks share with the sample loop.

use crate::faulty::FaultyLinks;
use crate::intake::CommandIntake;
use scentswarm_model::faults::FaultSpec;
use scentswarm_model::scenario::VehicleId;
use scentswarm_protocol::keys::StateVehicles;
use scentswarm_protocol::{VehicleReport, WorldState};
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use tokio::sync::Notify;

/// The world process's state that callbacks touch.
#[derive(Debug)]
pub(crate) struct Shared {
    /// Commands as they arrive (locked after `faults` wherever both are held).
    pub intake: Mutex<CommandIntake>,
    /// Woken when a command or a liveliness change arrives.
    pub notify: Notify,
    /// The latest `world/state` answers (none before the first).
    pub state: Mutex<Option<Arc<StateAnswers>>>,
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

/// One `world/state` as each selection gets it ([`StateVehicles`]).
#[derive(Debug)]
pub(crate) struct StateAnswers {
    /// Every vehicle, as JSON.
    pub full: Vec<u8>,
    /// The state without its vehicles.
    brief: WorldState,
    /// `brief`, as JSON.
    brief_json: Vec<u8>,
    /// Every vehicle, in scenario order.
    vehicles: Vec<VehicleReport>,
}

impl StateAnswers {
    /// The answers of `state`.
    pub(crate) fn of(mut state: WorldState) -> serde_json::Result<Self> {
        let full = serde_json::to_vec(&state)?;
        let vehicles = std::mem::take(&mut state.vehicles);
        Ok(Self {
            full,
            brief_json: serde_json::to_vec(&state)?,
            brief: state,
            vehicles,
        })
    }

    /// The answer listing `selection`, as JSON.
    pub(crate) fn json(&self, selection: &StateVehicles) -> serde_json::Result<Vec<u8>> {
        match selection {
            StateVehicles::All => Ok(self.full.clone()),
            StateVehicles::None => Ok(self.brief_json.clone()),
            StateVehicles::Only(ids) => {
                let mut state = self.brief.clone();
                state.vehicles = ids
                    .iter()
                    .filter_map(|id| self.vehicles.iter().find(|v| v.pose.id == id.0))
                    .copied()
                    .collect();
                serde_json::to_vec(&state)
            }
        }
    }
}

/// Locks `m`. A callback that panicked while holding a lock leaves it
/// poisoned; what it guards is plain data that is never left half-written, so
/// the run goes on with it.
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}
