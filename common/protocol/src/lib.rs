//! The scentswarm protocol: everything that crosses Zenoh between the world,
//! its agents and whoever watches, and nothing more. An outside controller
//! (in any language) needs only this: [`keys`] (every key expression),
//! [`wire`] (the binary Sense and Cmd and their strict decoder, with the test
//! vectors of `protocol-vectors.json`), the JSON messages (world and agent
//! state, fault lists, the frame, poses), [`spawn`] (what an agent is told
//! about its vehicle), the newer-only rule ([`TickGate`]) and an agent's whole
//! half of the protocol without the network ([`Responder`]); [`access`] holds
//! who may do what in a secure run.
//!
//! The types it carries (measurements, wheel speeds, scenarios, faults) are
//! the model's (`scentswarm-model`).

pub mod access;
mod gate;
pub mod keys;
mod messages;
mod responder;
pub mod ros2;
pub mod spawn;
pub mod wire;

pub use gate::{Freshness, TickGate};
pub use messages::*;
pub use responder::{Received, Responder, measurement_of};
pub use spawn::SpawnRecord;
