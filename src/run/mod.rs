//! `surfvib run`: the launcher of a real-time (or lockstep) run.
//!
//! - [`supervise`]: starts the plant and the controller, forwards their logs,
//!   stops them on Ctrl-C, reports a child that died, always reaps;
//! - [`monitor`]: a std thread subscribed to the plant's samples and ground
//!   truth, feeding the live status line;
//! - [`logging`]: `tracing` on stderr, sharing it with the status line;
//! - [`after`]: stop signals after the run (the recording's rewrite
//!   abandons cleanly instead of dying halfway);
//! - [`report`]: the merged run report (JSON and text) with the
//!   no-vibration baseline.
//!
//! The command itself (flags, files, baseline) is `commands::run`.

pub mod after;
pub mod logging;
pub mod monitor;
pub mod report;
pub mod supervise;

use surfvib_shared::ipc::Instance;

/// After a run: see [`Instance::release_shared_memory`].
pub fn release_shared_memory(instance: &Instance) -> usize {
    instance.release_shared_memory()
}
