//! A scentswarm vehicle's own process (spec §5).
//!
//! The agent fetches its spawn record from the world (retrying until the world
//! answers), then answers every `Sense` on `swarm/{run}/sense/{id}` with a `Cmd`
//! on `swarm/{run}/cmd/{id}` from its own controller. It holds the liveliness
//! token `swarm/{run}/alive/{id}` while it lives and answers queries on
//! `swarm/{run}/agent/{id}/state`. A malformed, stale or foreign message is
//! counted and dropped, never applied.
//!
//! [`node::run`] is the whole agent given an open Zenoh session (opened with
//! `scentswarm-net`, like every other process of the swarm).

pub mod node;
pub mod state;

pub use scentswarm_common::controller::{ControlLaw, ControllerKind, VehicleController};
