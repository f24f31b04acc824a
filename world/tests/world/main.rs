//! The world crate's one integration-test binary: the `world` binary's errors
//! (`cli`), run.mcap against the run's records (`mcap`), and the checker on
//! real and doctored runs (`check`).

mod check;
mod cli;
mod mcap;
