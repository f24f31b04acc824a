//! Network faults at the world's boundary (model.md §6), named as netem, Toxiproxy
//! and Chaos Mesh name them: loss, burst loss (Gilbert–Elliott), delay (with
//! jitter), duplicate, corrupt and partition, each with a direction (`sense`,
//! `cmd`, `both`), a target (all vehicles, a list of ids, or a random fraction),
//! a start and a duration.
//!
//! [`FaultSpec`] is one fault as the code uses it: an [`Effect`] that carries only
//! its own parameters, and the [`Direction`], [`Target`] and [`Window`] every fault
//! has. [`FaultFields`] is the flat form a scenario's `[[faults]]` table and a
//! JSON put on `ctl/faults` spell; turning one into the other is the only check
//! a fault needs besides its ids existing in the run.
//!
//! [`FaultInjector`] decides each message's fate. Every decision is drawn from a
//! generator of its own per (vehicle, direction), seeded from the scenario seed
//! and separate from the measurement noise, and every active fault draws the
//! same number of values per message whatever happens to it, so a faulty run is
//! reproducible and one vehicle's faults do not depend on the others'.
//!
//! Semantics, the same in process and over the network:
//! - a dropped, partitioned or corrupted message never reaches its receiver
//!   (a corrupted one is rejected by the receiver's strict decoder);
//! - a delayed message arrives `samples` (+ up to `jitter_samples`) samples late;
//!   an agent takes a Sense only if it is newer than the last it took, and the
//!   world takes a command (even a late one) only if it is newer than the last
//!   it applied (the protocol's `TickGate`);
//! - a duplicated message arrives twice; the second copy is rejected as already
//!   seen.

mod injector;
mod spec;

pub use injector::{DropReason, Fate, FaultInjector, Transition};
pub use spec::{
    Direction, Effect, FaultError, FaultFields, FaultKind, FaultSpec, Link, Probability, Target,
    Window,
};

/// The most faults a list holds, in a scenario or put at run time (every
/// message passes every one of them).
pub const MAX_FAULTS: usize = 256;

/// The most vehicle ids one fault names.
pub const MAX_IDS_PER_FAULT: usize = 65_536;
