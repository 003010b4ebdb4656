//! `surfvib bench`: benchmarks users run to compare control laws
//! (`control`, `merge`), to measure transport and tick latency (`latency`)
//! and solver throughput (`solver`). Every subcommand reports medians or
//! percentiles and can print JSON.

pub mod control;
pub mod latency;
pub mod merge;
pub mod solver;

use crate::error::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub which: Which,
}

#[derive(clap::Subcommand, Debug)]
pub enum Which {
    /// Score every control law on the scenario library against the best safe fixed setting.
    Control(control::Args),
    /// Combine `bench control --shard I/N --json` outputs into one table.
    Merge(merge::Args),
    /// Transport latency (iceoryx2, Unix socket, UDP) and plant tick lateness.
    Latency(latency::Args),
    /// Solver ns per node-step and real-time factor, 1k to 50k nodes.
    Solver(solver::Args),
}

pub fn run(args: Args) -> CliResult {
    match args.which {
        Which::Control(a) => control::run(a),
        Which::Merge(a) => merge::run(a),
        Which::Latency(a) => latency::run(a),
        Which::Solver(a) => solver::run(a),
    }
}
