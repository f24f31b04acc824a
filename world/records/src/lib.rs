//! A run's records: the run directory and everything written into it or read
//! back from it, apart from the engine that produces the run.
//!
//! - [`rundir`]: the one place that knows the files' names ([`RunDir`]), and
//!   the typed reads of metrics.json and timing.json;
//! - [`trajectory`]: trajectory.csv's typed row, its writer and its reader;
//! - [`events`]: events.jsonl's typed events and their reader;
//! - [`metrics`]: what metrics.json holds;
//! - [`SampleRef`]: one sample of the swarm, borrowed from the world, that
//!   every record is written from; [`Sink`]: whatever takes the samples and
//!   events (the whole run directory is [`RunRecorder`]);
//! - [`timeline`] and [`replay`]: a run's samples and events in one order,
//!   live or read back (the web view's replay, run.mcap);
//! - [`paths`] and [`pictures`]: the picture of the paths;
//! - [`mcap`]: run.mcap, with its Foxglove topics;
//! - [`check`]: a run judged from its records alone, with a reader of its own.

pub mod check;
mod decimal;
pub mod error;
pub mod events;
pub mod mcap;
pub mod metrics;
pub mod paths;
pub mod pictures;
pub mod recorder;
pub mod replay;
pub mod rundir;
pub mod sample;
pub mod timeline;
pub mod trajectory;

pub use error::RecordError;
pub use events::Event;
pub use metrics::RunMetrics;
pub use paths::PathHistory;
pub use recorder::RunRecorder;
pub use rundir::RunDir;
pub use sample::{LinkLoss, SampleRef, Sink};
pub use trajectory::{TrajectoryCsv, TrajectoryRow};
