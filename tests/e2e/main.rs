//! The end-to-end tests, one test binary: `cargo test --release --test e2e`,
//! one file's tests with a module filter (`-- faults::`). Each module runs
//! the real binaries over real iceoryx2 shared memory and real files; the
//! harness they share is [`support`].
//!
//! Every module's tests run in parallel threads of this one process (one
//! pid), so scratch directories and instance ids are claimed through
//! `support`, which refuses a name two tests would share.

mod support;

mod bench_control;
mod bench_latency;
mod cli;
mod damaged_recordings;
mod faults;
mod fmu;
mod live;
mod modbus;
mod plots;
mod python_controller;
mod replay;
mod run;
mod scenarios;
