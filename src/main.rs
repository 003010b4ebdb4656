//! # surfvib
//!
//! The command-line front end: offline simulation of the surface-vibration
//! drill-string model (`friction`, `simulate`, `sweep`, `validate`, `check`),
//! and `run`, the launcher of the real-time plant and controller processes.
//! The physics lives in `surfvib-plant`, the shared contract in
//! `surfvib-shared`; this crate parses flags, loads files, runs, and writes
//! reports. User mistakes exit with code 2 and one clear message; failures
//! of the run itself exit with code 1.

mod bench_control;
mod commands;
mod digest;
mod error;
mod input;
mod output;
mod parallel;
mod plot;
mod run;
mod summary;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "surfvib",
    version,
    about = "Surface axial vibration of a sliding drill-string: simulate, sweep, validate, run the plant and controller processes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Buoyant weight, axial weight, total static and dynamic friction, hook load.
    Friction(commands::friction::Args),
    /// Run the model as fast as it goes; write a time series and an RMS profile.
    Simulate(commands::simulate::Args),
    /// The plant model of a config as an FMI 3.0 co-simulation FMU.
    Fmu(commands::fmu::Args),
    /// The register map of the Modbus TCP device (`run --controller modbus`).
    ModbusMap(commands::modbus_map::Args),
    /// Run amplitude x frequency cases in parallel: grade by depth, mean WOB/ROP.
    Sweep(commands::sweep::Args),
    /// Run the validation cases and print expected, obtained and verdict.
    Validate(commands::validate::Args),
    /// Validate a config file.
    Check(commands::check::Args),
    /// Run the plant and a controller as processes over iceoryx2 (real time or lockstep) and report.
    Run(commands::run::Args),
    /// Write a recording's channels as CSV files.
    Export(commands::export::Args),
    /// Re-run a recording's plant with its commands and check it is bit-identical.
    Replay(commands::replay::Args),
    /// Benchmarks: control laws, latency, solver throughput, a plant tick against its kernel.
    Bench(commands::bench::Args),
}

fn main() -> ExitCode {
    // `surfvib run` checks its limits before the flags are parsed too: under
    // a very low RLIMIT_AS (16 MiB) building clap's parser is already an
    // allocation too many, and the user would see an abort instead of the
    // limit named (tests/e2e/faults.rs). The plan checks them again for a
    // `run` reached in another way.
    if std::env::args_os().nth(1).is_some_and(|a| a == "run") {
        if let Err(e) = surfvib_shared::limits::check_run_limits("surfvib run") {
            return error::CliError::failed(e).report();
        }
        surfvib_shared::limits::one_heap_under_an_address_space_limit();
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Friction(a) => commands::friction::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Fmu(a) => commands::fmu::run(a),
        Command::ModbusMap(a) => commands::modbus_map::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::Validate(a) => commands::validate::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Run(a) => commands::run::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Replay(a) => commands::replay::run(a),
        Command::Bench(a) => commands::bench::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => e.report(),
    }
}
