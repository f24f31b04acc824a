//! The world crate's one integration-test binary: the `world` binary's errors
//! (`cli`) and run.mcap against the run's records (`mcap`).

mod cli;
mod mcap;
