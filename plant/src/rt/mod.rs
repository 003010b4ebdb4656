//! The real-time plant: the model stepped in fixed ticks, talking over
//! iceoryx2.
//!
//! - [`clock`]: CLOCK_MONOTONIC, absolute-deadline sleep, spin guard;
//! - [`os`]: mlockall, SCHED_FIFO, CPU affinity (asked for, never required);
//! - [`actuator`]: limits, command checks, rate limits (pure);
//! - [`watchdog`]: no fresh command -> safe state (pure);
//! - [`surface`]: running RMS of the surface accelerometer;
//! - [`metrics`]: HdrHistograms of lateness, compute and latency;
//! - [`recorder`]: the bounded queue and the I/O thread behind it;
//! - [`stages`]: a tick's time per stage (solver, RMS, sensors, ..., publish,
//!   record, lockstep wait), histograms always on;
//! - [`report`]: the plant's report from what the loop counted;
//! - [`saturation`]: vibrator saturation episodes as debounced events (pure);
//! - [`core`]: the per-tick logic without I/O (shared with replay);
//! - [`settings`]: what the plant publishes about itself to controllers;
//! - [`tick_loop`]: read -> update -> write, once per tick;
//! - [`lockstep`]: a plant and a controller in one thread, on the
//!   schedule of `surfvib run --lockstep` (the benchmark harness, tests).

pub mod actuator;
pub mod clock;
pub mod core;
pub mod lockstep;
pub mod metrics;
pub mod os;
pub mod recorder;
pub mod report;
pub mod saturation;
pub mod settings;
pub mod stages;
pub mod surface;
pub mod tick_loop;
pub mod watchdog;
