//! `surfvib replay RECORDING`: re-run the plant on a recording's config with
//! the recorded commands and check every sample is bit-identical. Prints
//! `identical` with the digest, or the first tick and field that differ.
//! Exit 0 when identical, 1 when not, 2 when the recording cannot be read.
//! A damaged recording (a chunk that does not check out) is replayed on
//! what is intact, the ticks lost stepped over; exit 1, naming the file, the
//! damaged chunks, the lost messages and how many samples were skipped.
//!
//! `surfvib replay RECORDING --controller LAW`: feed the recorded samples to
//! a control law offline and report where its commands differ from the
//! recorded ones (regression testing a control-law change). Exit 0 when the
//! law answers exactly as recorded, 1 when not.

use std::path::PathBuf;
use std::process::ExitCode;
use surfvib_shared::{errln, outln};

use serde_json::json;
use surfvib_controller::law::{by_name, LawArgs};
use surfvib_controller::runner::observation;
use surfvib_plant::recording::{read_recording, Recording};
use surfvib_plant::replay::{replay, Verdict};
use surfvib_shared::units::{kn_to_n, n_to_kn};
use surfvib_shared::wire::{Command, PlantSample};

use crate::error::{CliError, CliResult};
use crate::output::print_json;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// An MCAP recording written by `surfvib run` (or the plant).
    pub recording: PathBuf,
    /// Instead of the plant, replay the samples into this control law
    /// (fixed, scan, adaptive) and compare its commands with the recorded ones.
    #[arg(long, value_name = "LAW")]
    pub controller: Option<String>,
    /// `fixed` law: amplitude, kN.
    #[arg(long, value_name = "KN", allow_negative_numbers = true)]
    pub amplitude: Option<f64>,
    /// `fixed` law: frequency, Hz.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> CliResult {
    let rec = read_recording(&args.recording)
        .map_err(|e| CliError::usage(format!("{}: {e}", args.recording.display())))?;
    if let Some(why) = &rec.incomplete {
        errln!(
            "surfvib replay: warning: {} is incomplete ({why}); replaying its {} whole-chunk messages",
            args.recording.display(),
            rec.messages.len()
        );
    }
    let loss = rec.loss_report();
    if rec.samples().next().is_none() {
        return Err(CliError::failed(format!(
            "{}: no sample could be read{}",
            args.recording.display(),
            loss.map(|l| format!(" ({l})")).unwrap_or_default()
        )));
    }
    if let Some(law) = &args.controller {
        let code = replay_controller(&args, &rec, law)?;
        return match loss {
            Some(l) => Err(CliError::failed(format!(
                "{}: {l}; the law was replayed on the intact samples only",
                args.recording.display()
            ))),
            None => Ok(code),
        };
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
                outln!("identical: {samples} samples and their ground truth, digest {digest:016x}");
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
                outln!(
                    "differs at tick {tick}: {message} field {field}: recorded {recorded}, replayed {replayed}"
                );
            }
            Ok(ExitCode::from(1))
        }
        Verdict::Partial {
            compared,
            lost,
            not_compared,
            departs_at,
            digest,
        } => {
            let departs = departs_at.map(|(t, f)| {
                format!(
                    "; {not_compared} samples from tick {t} on not compared: after the loss the replay departs there ({f}), the lost records held commands"
                )
            });
            if args.json {
                print_json(
                    &json!({"identical": false, "damaged": true, "compared": compared,
                    "lost": lost, "not_compared": not_compared,
                    "departs_at_tick": departs_at.map(|d| d.0), "digest": format!("{digest:016x}")}),
                );
            } else {
                println!(
                    "identical up to the loss: {compared} samples compared, {lost} ticks skipped (their samples were lost){}",
                    departs.as_deref().unwrap_or("")
                );
            }
            Err(CliError::failed(format!(
                "{}: {}; compared the {compared} intact samples, skipped {lost} lost ticks and {not_compared} samples after them",
                args.recording.display(),
                loss.unwrap_or_default()
            )))
        }
    }
}

/// Replays the recorded samples into `law` and compares its commands.
fn replay_controller(args: &Args, rec: &Recording, law: &str) -> CliResult {
    let period_s = rec
        .plant_report()
        .and_then(|r| r["control_period_s"].as_f64())
        .unwrap_or(0.1);
    // The live controller kept its law within the limits the plant
    // published; the recording holds them.
    let plant_limits = surfvib_plant::replay::RecordedSettings::of_recording(rec)
        .map(|s| crate::bench_control::harness::law_limits(&s.limits));
    let law_args = LawArgs {
        amplitude_n: args.amplitude.map(kn_to_n),
        frequency_hz: args.frequency,
        period_s,
        plant_limits,
    };
    let mut law = by_name(law, &law_args).map_err(CliError::usage)?;
    // The law sees exactly the samples the live controller answered, in the
    // same order: that makes lockstep and real-time recordings comparable.
    let samples: std::collections::HashMap<u64, &PlantSample> =
        rec.samples().map(|s| (s.tick, s)).collect();
    let recorded: Vec<_> = rec.commands().copied().collect();
    let mut ours = Vec::with_capacity(recorded.len());
    for c in &recorded {
        let Some(s) = samples.get(&c.answers_tick) else {
            return Err(CliError::usage(format!(
                "the recording has no sample for tick {} that command {} answers",
                c.answers_tick, c.seq
            )));
        };
        let set = law.update(&observation(s));
        ours.push(Command {
            enable: u32::from(set.enable),
            amplitude_n: set.amplitude_n,
            frequency_hz: set.frequency_hz,
            ..*c
        });
    }
    let first_diff = ours.iter().zip(&recorded).enumerate().find(|(_, (a, b))| {
        a.enable != b.enable
            || a.amplitude_n.to_bits() != b.amplitude_n.to_bits()
            || a.frequency_hz.to_bits() != b.frequency_hz.to_bits()
    });
    let name = law.name();
    let same = first_diff.is_none();
    if args.json {
        let diff = first_diff.map(|(i, (a, b))| json!({
            "index": i, "answers_tick": b.answers_tick,
            "recorded": {"enable": b.enable, "amplitude_kn": n_to_kn(b.amplitude_n), "frequency_hz": b.frequency_hz},
            "replayed": {"enable": a.enable, "amplitude_kn": n_to_kn(a.amplitude_n), "frequency_hz": a.frequency_hz},
        }));
        print_json(
            &json!({"law": name, "same": same, "recorded_commands": recorded.len(),
            "replayed_commands": ours.len(), "first_difference": diff}),
        );
    } else if same {
        outln!(
            "same: law {name} answers all {} recorded commands identically",
            recorded.len()
        );
    } else if let Some((i, (a, b))) = first_diff {
        outln!(
            "differs at command {} (answering tick {}): recorded {} kN at {} Hz (enable {}), law {name} gives {} kN at {} Hz (enable {})",
            i + 1,
            b.answers_tick,
            n_to_kn(b.amplitude_n),
            b.frequency_hz,
            b.enable,
            n_to_kn(a.amplitude_n),
            a.frequency_hz,
            a.enable
        );
    }
    Ok(if same {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
