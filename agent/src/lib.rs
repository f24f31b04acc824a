//! A scentswarm vehicle's own process (model.md §5, PROTOCOL.md), as a library.
//!
//! The agent fetches its spawn record from the world (retrying until the world
//! answers), then answers every `Sense` on `swarm/{run}/sense/{id}` with a `Cmd`
//! on `swarm/{run}/cmd/{id}` from its controller. It holds the liveliness
//! token `swarm/{run}/alive/{id}` while it lives and answers queries on
//! `swarm/{run}/agent/{id}/state`. A malformed, stale or foreign message is
//! counted and dropped, never applied.
//!
//! The controller is anything implementing [`Controller`]: the built-in ones
//! ([`node::built_in`], what the `agent` binary runs) or a user's own, whose
//! crate builds its own agent binary with [`main`] (see [`cli`] and
//! `agent/examples/`). [`node::run`] is the whole agent given where to connect
//! and its shutdown: it opens its Zenoh session (with `scentswarm-net`, like
//! every other process of the swarm) and opens a new one when that one goes
//! deaf. It stops on Ctrl-C, SIGTERM or SIGHUP, and, when a launcher started
//! it, when that launcher is gone (`scentswarm_net::lifeline`).

pub mod chip;
pub mod cli;
pub mod node;
pub mod ros2;
pub mod state;

pub use cli::{AgentArgs, main, run};
pub use scentswarm_model::controller::{
    BuiltIn, ControlLaw, Controller, ControllerKind, VehicleController,
};
pub use scentswarm_model::{Measurement, NeighbourContact, VehicleParams, WheelSpeeds};
pub use scentswarm_protocol::spawn::SpawnRecord;
