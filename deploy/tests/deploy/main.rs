//! Tests of the `scentswarm` command line and its exports, in one test binary:
//! the CLI's errors and outputs, the C export on the host, and the fuzzylite
//! and AVR cross-checks (ignored by default; `.ci/run` runs them with their
//! tools installed, e.g. `cargo test --workspace --release --test deploy fuzzylite:: -- --ignored`).

#![allow(clippy::too_many_lines)]

mod avr;
mod c_export;
mod cli;
mod fuzzylite;
