//! A scentswarm vehicle's own process (spec §5).
//!
//! The agent fetches its spawn record from the world (retrying until the world
//! answers), then answers every `Sense` on `swarm/{run}/sense/{id}` with a `Cmd`
//! on `swarm/{run}/cmd/{id}` from its own controller. It holds the liveliness
//! token `swarm/{run}/alive/{id}` while it lives and answers queries on
//! `swarm/{run}/agent/{id}/state`. A malformed, stale or foreign message is
//! counted and dropped, never applied.
//!
//! [`node::run`] is the whole agent given an open Zenoh session; [`session`]
//! builds the client configuration that the agent, the launcher and the world
//! (when it joins an outside router) share.

pub mod node;
pub mod session;
pub mod state;

pub use scentswarm_common::controller::{ControlLaw, ControllerKind, VehicleController};
