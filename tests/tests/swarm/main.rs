//! Cross-crate and cross-process tests of scentswarm, in one test binary (as
//! ripgrep does): the workspace links Zenoh into a few test binaries instead of
//! one per file. Run one group with a filter, e.g. `cargo test --workspace
//! --release --test swarm distributed::`.

#![allow(clippy::too_many_lines)]

mod bad_input;
mod checkpoint;
mod chip;
mod containers;
mod distributed;
mod faults;
mod fuzz_decoders;
mod guard;
mod layout;
mod lifecycle;
mod netns;
mod paper;
mod scale;
mod security;
mod soak;
mod stack;
mod support;
mod threads;
