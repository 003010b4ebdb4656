//! The control laws' tests, one binary: `closed_loop` runs them against
//! the paper's plant in lockstep, `conformance` checks what every law must
//! do on a toy plant and hostile input. (`telemetry_no_alloc` stays its
//! own binary: it installs a counting global allocator.)
//!
//! Run in release mode (`cargo test --release -p surfvib-controller --test
//! laws`); add `-- --nocapture` for the closed-loop summaries.

mod closed_loop;
mod common;
mod conformance;
