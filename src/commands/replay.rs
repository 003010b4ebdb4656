//! `surfvib replay RECORDING`: re-run the plant on a recording's config with
//! the recorded commands and check every sample is bit-identical. Prints
//! `identical` with the digest, or the first tick and field that differ.
//! Exit 0 when identical, 1 when not, 2 when the recording cannot be read.

use std::path::PathBuf;
use std::process::ExitCode;

use serde_json::json;
use surfvib_plant::recording::read_recording;
use surfvib_plant::replay::{replay, Verdict};

use crate::error::{CliError, CliResult};
use crate::output::print_json;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// An MCAP recording written by `surfvib run` (or the plant).
    pub recording: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> CliResult {
    let rec = read_recording(&args.recording)
        .map_err(|e| CliError::usage(format!("{}: {e}", args.recording.display())))?;
    if let Some(why) = &rec.incomplete {
        eprintln!(
            "surfvib replay: warning: {} is incomplete ({why}); replaying its {} whole-chunk messages",
            args.recording.display(),
            rec.messages.len()
        );
    }
    let verdict =
        replay(&rec).map_err(|e| CliError::usage(format!("{}: {e}", args.recording.display())))?;
    match verdict {
        Verdict::Identical { samples, digest } => {
            if args.json {
                print_json(
                    &json!({"identical": true, "samples": samples, "digest": format!("{digest:016x}")}),
                );
            } else {
                println!(
                    "identical: {samples} samples and their ground truth, digest {digest:016x}"
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Verdict::Differs {
            tick,
            message,
            field,
            recorded,
            replayed,
        } => {
            if args.json {
                print_json(
                    &json!({"identical": false, "tick": tick, "message": message,
                    "field": field, "recorded": recorded, "replayed": replayed}),
                );
            } else {
                println!(
                    "differs at tick {tick}: {message} field {field}: recorded {recorded}, replayed {replayed}"
                );
            }
            Ok(ExitCode::from(1))
        }
    }
}
