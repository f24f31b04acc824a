//! The scentswarm world: ground truth for every vehicle, sensing with seeded noise
//! once per sample, the zero-order hold of each vehicle's last command, metrics
//! sampled along the exact arcs, and the run's records.
//!
//! [`engine::World`] knows nothing of controllers or the network: it senses,
//! holds commands it is given and advances. [`sim::Simulation`] closes the loop
//! in process with the controllers from `scentswarm-common`; the world process
//! closes it over Zenoh with the same `World`.

pub mod engine;
pub mod grid;
pub mod links;
pub mod metrics;
pub mod node;
pub mod plot;
pub mod record;
pub mod scenario_args;
pub mod sim;

pub use engine::{Event, World};
pub use metrics::{RunMetrics, Summary};
pub use sim::Simulation;
