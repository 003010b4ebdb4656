//! Record -> replay over real processes: a lockstep run and a real-time run
//! replay bit-identically, two lockstep runs give the same digest, and a
//! changed command is found at the tick it takes effect.

use std::path::{Path, PathBuf};
use std::process::Command;

use surfvib_plant::recording::read_recording;
use surfvib_plant::replay::{replay, Verdict};
use surfvib_plant::rt::recorder::Record;

use crate::support::*;

fn scratch(name: &str) -> PathBuf {
    fresh_dir(&format!("replay-{name}"))
}

/// `surfvib replay PATH`: (exit code, stdout).
fn replay_cli(path: &Path) -> (i32, String) {
    let o = Command::new(surfvib())
        .arg("replay")
        .arg(path)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

fn digest_of(stdout: &str) -> String {
    stdout
        .split_whitespace()
        .last()
        .expect("a digest at the end")
        .to_string()
}

#[test]
fn lockstep_runs_replay_identically_with_one_digest() {
    let d = scratch("lockstep");
    let a = record(&d.join("a"), &["--lockstep", "--duration", "15"]);
    let b = record(&d.join("b"), &["--lockstep", "--duration", "15"]);
    let (code_a, out_a) = replay_cli(&a);
    let (code_b, out_b) = replay_cli(&b);
    assert_eq!(code_a, 0, "{out_a}");
    assert_eq!(code_b, 0, "{out_b}");
    assert!(out_a.starts_with("identical: 15001 samples"), "{out_a}");
    assert_eq!(digest_of(&out_a), digest_of(&out_b), "lockstep runs differ");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_real_time_run_replays_identically() {
    let d = scratch("realtime");
    let rec = record(&d, &["--duration", "3"]);
    let (code, out) = replay_cli(&rec);
    assert_eq!(code, 0, "{out}");
    assert!(out.starts_with("identical: 3001 samples"), "{out}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_changed_command_is_found_where_it_takes_effect() {
    let d = scratch("tampered");
    let path = record(
        &d,
        &[
            "--lockstep",
            "--duration",
            "5",
            "--controller",
            "fixed",
            "--amplitude",
            "20",
            "--frequency",
            "10",
        ],
    );
    let mut rec = read_recording(&path).unwrap();
    // The tenth command answers tick 900: make it ask for 5 kN less.
    let mut seen = 0;
    let mut changed_after_tick = None;
    let mut last_tick = 0;
    for m in rec.messages.iter_mut() {
        match &mut m.record {
            Record::Sample(s) => last_tick = s.tick,
            Record::Command(c) => {
                seen += 1;
                if seen == 10 {
                    c.amplitude_n -= 5e3;
                    changed_after_tick = Some(last_tick);
                }
            }
            _ => {}
        }
    }
    let after = changed_after_tick.expect("ten commands in 5 s");
    match replay(&rec).unwrap() {
        Verdict::Differs { tick, field, .. } => {
            assert_eq!(tick, after + 1, "the change shows at the next tick");
            // The drive moves at once: the hook load (which carries the
            // excitation) is the first field of the sample to show it.
            assert!(
                ["hook_load_n", "applied_amplitude_n"].contains(&field),
                "first differing field {field}"
            );
        }
        v => panic!("a changed command went unnoticed: {v:?}"),
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn replaying_samples_into_a_law_finds_where_its_commands_differ() {
    let d = scratch("law");
    let rec = record(&d, &["--lockstep", "--duration", "5"]);
    let run = |law: &str| {
        let o = Command::new(surfvib())
            .args(["replay"])
            .arg(&rec)
            .args(["--controller", law])
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    // The law that drove the run answers exactly as recorded...
    let (code, out) = run("adaptive");
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.starts_with("same: law adaptive answers all 50"),
        "{out}"
    );
    // ...another law does not, and the first difference is named.
    let (code, out) = run("fixed");
    assert_eq!(code, Some(1), "{out}");
    assert!(out.starts_with("differs at command"), "{out}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_recording_holds_config_version_and_both_reports() {
    let d = scratch("reports");
    let path = record(&d, &["--lockstep", "--duration", "3"]);
    let rec = read_recording(&path).unwrap();
    assert!(rec.complete, "a clean stop leaves a complete file");
    assert!(rec.config_toml().is_some_and(|c| c.contains("[friction]")));
    assert_eq!(rec.version(), Some(env!("CARGO_PKG_VERSION")));
    assert!(rec.plant_report().is_some(), "plant report attached");
    let run = rec
        .attachment("run-report.json")
        .expect("run report attached");
    let report: surfvib_shared::report::RunReport = serde_json::from_slice(&run.data).unwrap();
    let on_disk: surfvib_shared::report::RunReport =
        serde_json::from_str(&std::fs::read_to_string(d.join("run-report.json")).unwrap()).unwrap();
    assert_eq!(
        report, on_disk,
        "the attached run report is the one written beside it"
    );
    // Rewriting the file to add it changed no record.
    let (code, out) = replay_cli(&path);
    assert_eq!(code, 0, "{out}");
    let _ = std::fs::remove_dir_all(&d);
}
