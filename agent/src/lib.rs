//! A scentswarm vehicle's own process: it will fetch its spawn record from the
//! world, answer each Sense with a Cmd from its controller, and expose its state,
//! all over Zenoh (spec §5). The controllers it runs live in `scentswarm-common`
//! ([`scentswarm_common::controller`]), shared with the in-process simulator, so a
//! vehicle computes the same command wherever it runs.

pub use scentswarm_common::controller::{ControlLaw, ControllerKind, VehicleController};
