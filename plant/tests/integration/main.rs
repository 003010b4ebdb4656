//! The plant crate's integration tests, one test binary:
//! `cargo test --release -p surfvib-plant --test integration`, one file's
//! tests with a module filter (`-- recording::`).
//!
//! Two stay binaries of their own because each installs the counting global
//! allocator: `no_alloc.rs` and `scenario_events.rs`.

mod bad_commands;
mod model;
mod parse_props;
mod recording;
mod validation;
mod vibrator;
