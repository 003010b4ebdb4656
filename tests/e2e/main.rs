//! The end-to-end tests, one test binary: `cargo test --release --test e2e`,
//! one file's tests with a module filter (`-- faults::`). Each module runs
//! the real binaries over real iceoryx2 shared memory and real files; the
//! harness they share is [`support`].

mod support;

mod bench_control;
mod bench_latency;
mod cli;
mod damaged_recordings;
mod faults;
mod plots;
mod python_controller;
mod replay;
mod run;
mod scenarios;
