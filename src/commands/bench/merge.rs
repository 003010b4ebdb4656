//! `surfvib bench merge A.json B.json ...`: the `bench control --shard I/N
//! --json` outputs of all shards combined into the report (and table) an
//! unsharded run gives. The shards must share their settings (scenarios
//! with their config digests, laws, grid, seeds, tick, period) and
//! together hold every job exactly once.

use std::path::PathBuf;
use surfvib_shared::input_file;

use serde_json::Value;

use crate::bench_control::jobs::{self, RunRecord, Settings};
use crate::bench_control::report;
use crate::error::{CliError, CliResult};
use crate::output::prepare_dir;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The shards' JSON outputs (`bench control --shard I/N --json`).
    #[arg(value_name = "SHARD.json", required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write bench-control.json and bench-control.csv here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write the markdown section (for docs/benchmarks.md) to this file.
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
}

pub fn run(args: Args) -> CliResult {
    let out = args.out.as_deref().map(prepare_dir).transpose()?;
    let mut settings: Option<(Settings, String)> = None;
    let mut runs: Vec<RunRecord> = Vec::new();
    for f in &args.files {
        let name = f.display().to_string();
        let text = input_file::read_to_string(f, input_file::REPORT)
            .map_err(|e| CliError::usage(format!("cannot read {name}: {e}")))?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| CliError::usage(format!("{name}: not JSON: {e}")))?;
        if v["benchmark"] != "control" {
            return Err(CliError::usage(format!(
                "{name}: not a `surfvib bench control --json` output"
            )));
        }
        let s: Settings = serde_json::from_value(v["settings"].clone())
            .map_err(|e| CliError::usage(format!("{name}: settings: {e}")))?;
        let r: Vec<RunRecord> = serde_json::from_value(v["runs"].clone())
            .map_err(|e| CliError::usage(format!("{name}: runs: {e}")))?;
        match &settings {
            None => settings = Some((s, name)),
            Some((first, first_name)) if *first != s => {
                return Err(CliError::usage(format!(
                    "{name} ran other settings than {first_name} (scenarios, laws, grid, seeds, tick or period differ): shards must come from the same command"
                )))
            }
            Some(_) => {}
        }
        runs.extend(r);
    }
    let (settings, _) = settings.expect("clap requires at least one file");
    let runs = jobs::complete(&settings, runs).map_err(CliError::usage)?;
    let command = super::control::command_line();
    let report = report::build(super::provenance(&command), &settings, &runs);
    super::control::write_outputs(&report, args.json, out.as_deref(), args.markdown.as_deref())?;
    // The shards' failed runs are rows of the merge too, and fail it.
    super::control::failed_exit(&settings, &runs)
}
