//! `surfvib bench control` and `surfvib bench merge` end to end: the
//! in-process harness against a real lockstep run of the two processes,
//! a merge of two shards against the unsharded run, an external
//! controller process against the same law in-process, failed runs kept
//! as rows (whole, sharded, merged), an external controller leaving at
//! or before the final sample, and bad flags.
//!
//! Run with `cargo test --release --test e2e -- bench_control::` (tiny durations and
//! grids: a few seconds in all).

use std::fs;
use std::path::PathBuf;

use serde_json::Value;

use crate::support::{self, Run, ROOT};

fn surfvib<S: AsRef<str>>(args: &[S]) -> Run {
    support::cli(args.iter().map(AsRef::as_ref))
}

fn surfvib_env<S: AsRef<str>>(args: &[S], env: &[(&str, &str)]) -> Run {
    support::cli_env(args.iter().map(AsRef::as_ref), env)
}

fn ok_json<S: AsRef<str>>(args: &[S]) -> Value {
    let shown: Vec<&str> = args.iter().map(AsRef::as_ref).collect();
    let o = surfvib(args);
    assert_eq!(o.code, Some(0), "{shown:?}\nstderr: {}", o.stderr);
    serde_json::from_str(&o.stdout).unwrap_or_else(|e| panic!("{shown:?}: not JSON: {e}"))
}

/// A scratch directory for one test, removed when it passes.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Scratch {
        Scratch(support::fresh_dir(&format!("bench-{test}")))
    }
    fn path(&self, name: &str) -> String {
        self.0.join(name).to_str().unwrap().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        support::remove_unless_panicking(&self.0);
    }
}

/// The in-process harness gives a real `surfvib run --lockstep` (plant
/// and controller processes over shared memory) to the bit: the wired-pipe
/// scenario (telemetry delayed 50 ms) under the adaptive law.
#[test]
fn bench_control_matches_a_lockstep_run() {
    let s = Scratch::new("equivalence");
    let file = "configs/scenarios/07-wired-pipe.toml";
    let run = ok_json(&[
        "run",
        file,
        "--lockstep",
        "--controller",
        "adaptive",
        "--duration",
        "4",
        "--json",
        "--out",
        &s.path("run"),
    ]);
    let bench = ok_json(&[
        "bench",
        "control",
        "--scenarios",
        file,
        "--duration",
        "4",
        "--laws",
        "adaptive",
        "--amplitudes",
        "20",
        "--frequencies",
        "10",
        "--json",
    ]);
    let ours = bench["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["case"] == "law" && r["law"] == "adaptive")
        .expect("the adaptive run");
    let wob = |v: &Value| v["wob_mean_kn"].as_f64().unwrap();
    assert_eq!(wob(ours).to_bits(), wob(&run).to_bits(), "mean WOB, kN");
    assert_eq!(
        ours["rop_mean_m_per_h"].as_f64().unwrap().to_bits(),
        run["rop_mean_m_per_h"].as_f64().unwrap().to_bits(),
        "mean ROP"
    );
    assert_eq!(
        ours["rms_peak_g"].as_f64().unwrap().to_bits(),
        run["rms_max_g"].as_f64().unwrap().to_bits(),
        "peak RMS"
    );
    for (g, t) in ours["time_in_grade_s"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let theirs = run["time_in_grade_s"][g.to_string()]
            .as_f64()
            .unwrap_or(0.0);
        assert_eq!(
            t.as_f64().unwrap().to_bits(),
            theirs.to_bits(),
            "time at grade {g}"
        );
    }
    assert!(wob(ours) > 60.0, "vibration raised the WOB: {}", wob(ours));
}

/// `--external CMD`: a controller in another process, here the built-in
/// adaptive law's own binary started by the command, scores to the bit as
/// the same law in-process (so the external path adds nothing of its own);
/// a scenario with controller events says the external law did not run;
/// a controller that dies is an error naming it, not a hang.
#[test]
fn an_external_controller_scores_as_the_same_law_in_process() {
    let s = Scratch::new("external");
    let controller = std::path::Path::new(env!("CARGO_BIN_EXE_surfvib")).with_file_name(format!(
        "surfvib-controller{}",
        std::env::consts::EXE_SUFFIX
    ));
    assert!(
        controller.is_file(),
        "{} (cargo test --workspace builds it)",
        controller.display()
    );
    let cmd = format!(
        "{} --instance {{instance}} --law adaptive --wait event",
        controller.display()
    );
    let bench = ok_json(&[
        "bench",
        "control",
        "--scenarios",
        "configs/scenarios/07-wired-pipe.toml",
        "configs/scenarios/09-controller-crash.toml",
        "--duration",
        "4",
        "--laws",
        "adaptive",
        "--external",
        &cmd,
        "--amplitudes",
        "20",
        "--frequencies",
        "10",
        "--json",
        "--out",
        &s.path("out"),
    ]);
    let sc = &bench["scenarios"][0];
    let row = |law: &str| {
        sc["laws"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["law"] == law)
            .unwrap_or_else(|| panic!("no {law} row: {sc}"))
            .clone()
    };
    let (ours, theirs) = (row("adaptive"), row("external"));
    for key in [
        "wob_mean_kn",
        "rop_mean_m_per_h",
        "grade2_s",
        "grade3plus_s",
        "rms_peak_g",
        "settle_s",
        "tv_amplitude_kn",
        "tv_frequency_hz",
    ] {
        assert_eq!(
            ours[key], theirs[key],
            "{key}: in-process {ours} external {theirs}"
        );
    }
    assert!(theirs["wob_mean_kn"].as_f64().unwrap() > 60.0, "{theirs}");
    // Its run's files are kept under --out.
    let run_dir = s.0.join("out/external/wired-pipe/run");
    assert!(
        run_dir.join("recording.mcap").is_file(),
        "{}",
        run_dir.display()
    );
    let crash = &bench["scenarios"][1];
    assert!(crash["laws"]
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["law"] != "external"));
    assert_eq!(crash["laws_not_run"][0]["law"], "external", "{crash}");

    let o = surfvib(&[
        "bench",
        "control",
        "--scenarios",
        "configs/scenarios/01-paper-baseline.toml",
        "--duration",
        "2",
        "--laws",
        "fixed",
        "--external",
        "echo no such controller >&2; exit 3",
        "--amplitudes",
        "20",
        "--frequencies",
        "10",
        "--out",
        &s.path("dies"),
    ]);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(
        o.stderr.contains("exit status: 3") && o.stderr.contains("no such controller"),
        "{}",
        o.stderr
    );
}

/// `bench merge` of shards 1/2 and 2/2 gives the unsharded report (all but
/// provenance and wall time), on two scenarios, one of them seeded; and
/// `--out`, `--markdown` write their files.
#[test]
fn merge_of_two_shards_equals_the_unsharded_run() {
    let s = Scratch::new("merge");
    let base = [
        "bench",
        "control",
        "--scenarios",
        "configs/scenarios/01-paper-baseline.toml",
        "configs/scenarios/10-faults.toml",
        "--duration",
        "1.5",
        "--seeds",
        "2",
        "--laws",
        "fixed,adaptive",
        "--amplitudes",
        "10,30",
        "--frequencies",
        "5,10",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|a| a.to_string()).collect()
    };
    let whole = ok_json(&with(&["--json"]));
    for i in ["1", "2"] {
        let shard = surfvib(&with(&["--shard", &format!("{i}/2"), "--json"]));
        assert_eq!(shard.code, Some(0), "{}", shard.stderr);
        fs::write(s.path(&format!("s{i}.json")), &shard.stdout).unwrap();
        // The same shard as a scheduler gives it: task i-1 of a Slurm array
        // 0-1, completion index i-1 of a Kubernetes Indexed Job of 2.
        let task = (i.parse::<u64>().unwrap() - 1).to_string();
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", task.as_str()),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ];
        let k8s = [
            ("JOB_COMPLETION_INDEX", task.as_str()),
            ("SURFVIB_SHARD_COUNT", "2"),
        ];
        let given: Value = serde_json::from_str(&shard.stdout).unwrap();
        for env in [&slurm[..], &k8s[..]] {
            let auto = surfvib_env(&with(&["--shard", "auto", "--json"]), env);
            assert_eq!(auto.code, Some(0), "{env:?}: {}", auto.stderr);
            assert!(
                auto.stderr.contains(&format!("shard {i}/2")),
                "{}",
                auto.stderr
            );
            let auto: Value = serde_json::from_str(&auto.stdout).unwrap();
            for key in ["shard", "settings", "runs"] {
                assert_eq!(auto[key], given[key], "{env:?}: {key} differs");
            }
        }
    }
    // No scheduler: refused, saying what to give.
    let none = surfvib_env(
        &with(&["--shard", "auto"]),
        &[("SLURM_ARRAY_TASK_ID", ""), ("JOB_COMPLETION_INDEX", "")],
    );
    assert_eq!(none.code, Some(2), "{}", none.stderr);
    assert!(
        none.stderr.contains("neither SLURM_ARRAY_TASK_ID") && none.stderr.contains("--shard I/N"),
        "{}",
        none.stderr
    );
    let md = s.path("control.md");
    let merged = ok_json(&[
        "bench",
        "merge",
        &s.path("s1.json"),
        &s.path("s2.json"),
        "--json",
        "--out",
        &s.path("out"),
        "--markdown",
        &md,
    ]);
    // 2 scenarios x (baseline + 4 grid + 2 laws), the seeded one twice.
    assert_eq!(whole["runs"].as_array().unwrap().len(), 7 + 14);
    for key in ["settings", "runs", "scenarios", "target", "safe_definition"] {
        assert_eq!(merged[key], whole[key], "{key} differs");
    }
    let sc = &whole["scenarios"][1];
    assert_eq!(sc["name"], "faults");
    assert_eq!(sc["seeds"], 2);
    assert!(sc["oracle"]["amplitude_kn"].is_number(), "{}", sc["oracle"]);
    assert_eq!(sc["laws"].as_array().unwrap().len(), 2);
    let saved: Value =
        serde_json::from_str(&fs::read_to_string(s.path("out/bench-control.json")).unwrap())
            .unwrap();
    assert_eq!(saved, merged);
    let csv = fs::read_to_string(s.path("out/bench-control.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 2 * 4,
        "header + 2 laws, oracle, no vibration per scenario"
    );
    let md = fs::read_to_string(md).unwrap();
    assert!(
        md.contains("Command: `surfvib bench merge") && md.contains("| rank | law |"),
        "{md}"
    );
    assert!(md.contains("### faults"), "{md}");

    // The text table of the merge is the unsharded one.
    let text = |args: &[String]| {
        let o = surfvib(args);
        assert_eq!(o.code, Some(0), "{}", o.stderr);
        o.stdout
    };
    let t = text(&with(&[]));
    let merge_args = ["bench", "merge", &s.path("s1.json"), &s.path("s2.json")].map(String::from);
    assert_eq!(text(&merge_args), t);
    assert!(
        t.contains("[kN]") && t.contains("[m/h]") && t.contains("[g]"),
        "{t}"
    );

    // One shard alone is not the whole benchmark.
    let half = surfvib(&["bench", "merge", &s.path("s1.json")]);
    assert_eq!(half.code, Some(2), "{}", half.stderr);
    assert!(half.stderr.contains("runs are missing"), "{}", half.stderr);
}

/// The arguments of a tiny benchmark (1 scenario, 1 grid setting, law
/// fixed, `duration` s) with `--external cmd`, plus `extra`.
fn tiny_external(cmd: &str, duration: &str, extra: &[&str]) -> Vec<String> {
    [
        "bench",
        "control",
        "--scenarios",
        "configs/scenarios/01-paper-baseline.toml",
        "--duration",
        duration,
        "--laws",
        "fixed",
        "--external",
        cmd,
        "--amplitudes",
        "20",
        "--frequencies",
        "10",
    ]
    .iter()
    .chain(extra)
    .map(|a| a.to_string())
    .collect()
}

/// The JSON a run that exits 1 printed.
fn failed_json(o: &Run) -> Value {
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    serde_json::from_str(&o.stdout).unwrap_or_else(|e| panic!("not JSON: {e}\n{}", o.stdout))
}

/// A run that fails (here an external controller that exits 1 at once) is
/// a row with status "failed" and its error; the other runs are kept and
/// scored, every output is written, and the benchmark exits 1 naming it.
/// Sharded, the failed row travels in its shard's JSON and `bench merge`
/// carries it through (and exits 1 too).
#[test]
fn a_failed_run_is_a_row_and_every_other_run_is_kept() {
    let s = Scratch::new("failed-run");
    let cmd = "echo controller crashed >&2; exit 1";
    let o = surfvib(&tiny_external(
        cmd,
        "1",
        &[
            "--json",
            "--out",
            &s.path("out"),
            "--markdown",
            &s.path("c.md"),
        ],
    ));
    let whole = failed_json(&o);
    assert!(
        o.stderr.contains("1 of 4 runs failed")
            && o.stderr.contains("law external")
            && o.stderr.contains("controller crashed"),
        "{}",
        o.stderr
    );
    let runs = whole["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4, "baseline, 1 grid setting, fixed, external");
    let (bad, good): (Vec<&Value>, Vec<&Value>) =
        runs.iter().partition(|r| r["status"] == "failed");
    assert_eq!(bad.len(), 1, "{runs:?}");
    assert_eq!(bad[0]["law"], "external");
    assert!(bad[0]["error"].as_str().unwrap().contains("exit status: 1"));
    assert!(
        bad[0]["wob_mean_kn"].is_null(),
        "a failed run has no figures"
    );
    assert!(good
        .iter()
        .all(|r| r["status"] == "ok" && r["wob_mean_kn"].as_f64().unwrap() > 50.0));
    assert_eq!(whole["failed_runs"], 1);
    let sc = &whole["scenarios"][0];
    let laws = sc["laws"].as_array().unwrap();
    assert_eq!(laws.len(), 1, "only fixed is ranked: {laws:?}");
    assert_eq!(laws[0]["law"], "fixed");
    assert!(sc["oracle"]["wob_mean_kn"].is_number(), "{sc}");
    assert_eq!(sc["failed_runs"][0]["case"], "law external");
    // Every output is written and shows the failed row.
    let csv = fs::read_to_string(s.path("out/bench-control.csv")).unwrap();
    let failed_line = csv
        .lines()
        .find(|l| l.contains(",failed,\"law external\""))
        .unwrap_or_else(|| panic!("{csv}"));
    assert!(failed_line.contains("controller crashed"), "{failed_line}");
    assert!(csv.contains(",true,ok,"), "{csv}");
    let md = fs::read_to_string(s.path("c.md")).unwrap();
    assert!(
        md.contains("**FAILED law external:") && md.contains("1 of 4 runs failed"),
        "{md}"
    );
    // (Each run below keeps its failed run's logs under its own --out.)
    let text = surfvib(&tiny_external(cmd, "1", &["--out", &s.path("text")]));
    assert_eq!(text.code, Some(1));
    assert!(
        text.stdout.contains("FAILED law external"),
        "{}",
        text.stdout
    );

    // Sharded: the shard with the failed run exits 1 and keeps its row;
    // the merge carries it through.
    let mut codes = Vec::new();
    for i in ["1", "2"] {
        let shard = surfvib(&tiny_external(
            cmd,
            "1",
            &[
                "--shard",
                &format!("{i}/2"),
                "--json",
                "--out",
                &s.path(&format!("shard{i}")),
            ],
        ));
        codes.push(shard.code);
        fs::write(s.path(&format!("s{i}.json")), shard.stdout).unwrap();
    }
    codes.sort();
    assert_eq!(
        codes,
        [Some(0), Some(1)],
        "one shard holds the external run"
    );
    let merged = surfvib(&[
        "bench",
        "merge",
        &s.path("s1.json"),
        &s.path("s2.json"),
        "--json",
    ]);
    let merged = failed_json(&merged);
    // The same rows; the error names each run's own log files.
    let rows = |v: &Value| -> Vec<Value> {
        let mut runs = v["runs"].as_array().unwrap().clone();
        for r in &mut runs {
            r.as_object_mut().unwrap().remove("error");
        }
        runs
    };
    assert_eq!(rows(&merged), rows(&whole));
    assert_eq!(merged["failed_runs"], 1);
    let merged_sc = &merged["scenarios"][0];
    assert_eq!(merged_sc["laws"], sc["laws"]);
    assert_eq!(merged_sc["failed_runs"][0]["case"], "law external");

    // A model that diverges (fault injection in the external run's plant:
    // a NaN at tick 500) is a failed row naming the tick, the others kept.
    let controller =
        std::path::Path::new(env!("CARGO_BIN_EXE_surfvib")).with_file_name("surfvib-controller");
    let cmd = format!(
        "{} --instance {{instance}} --law fixed --wait event",
        controller.display()
    );
    let o = surfvib_env(
        &tiny_external(&cmd, "1", &["--json", "--out", &s.path("diverged")]),
        &[("SURFVIB_FAULT_NAN_AT_TICK", "500")],
    );
    let diverged = failed_json(&o);
    let runs = diverged["runs"].as_array().unwrap();
    assert_eq!(
        runs.iter().filter(|r| r["status"] == "ok").count(),
        3,
        "{runs:?}"
    );
    let why = diverged["scenarios"][0]["failed_runs"][0]["error"]
        .as_str()
        .unwrap();
    assert!(
        why.contains("the model diverged") && why.contains("tick 500"),
        "{why}"
    );
}

/// An external controller that exits at once upon the final sample
/// (FLAG_FINAL, as controller/python does) is a normal ending even when it
/// ends long before the launcher: the plant's recorder is slowed
/// (`SURFVIB_FAULT_RECORD_DELAY_US`, about 2,000 records at 3 ms) so the
/// plant, and so the launcher, end more than 6 s after the controller
/// (before the fix, 5 s after a controller's exit the run was declared
/// "ended before the run did" and stopped). One that exits 0 before the
/// final sample is a failed row naming the boundary it did not answer.
#[test]
fn an_external_controller_that_leaves_at_the_final_sample_ends_normally_whatever_ends_first() {
    support::require_iceoryx2();
    let s = Scratch::new("leaves");
    let py = support::python();
    let at_final = format!("{py} controller/python/surfvib_controller.py --instance {{instance}}");
    let o = surfvib_env(
        &tiny_external(&at_final, "1", &["--json", "--out", &s.path("final")]),
        &[("SURFVIB_FAULT_RECORD_DELAY_US", "3000")],
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let bench: Value = serde_json::from_str(&o.stdout).unwrap();
    let ext = bench["scenarios"][0]["laws"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["law"] == "external")
        .unwrap_or_else(|| panic!("no external row: {bench}"))
        .clone();
    assert!(ext["wob_mean_kn"].as_f64().unwrap() > 50.0, "{ext}");
    assert_eq!(ext["failed_runs"], 0);
    let dir = s.0.join("final/external/paper-baseline");
    let said = fs::read_to_string(dir.join("external-stderr.txt")).unwrap();
    assert!(said.contains("final sample at tick 1000"), "{said}");
    let plant: Value =
        serde_json::from_str(&fs::read_to_string(dir.join("run/plant-report.json")).unwrap())
            .unwrap();
    assert_eq!(plant["stopped_early"], false, "the run was not stopped");

    // Leaves (exit 0) after its third command, before the final sample.
    let early = s.path("leaves_early.py");
    fs::write(
        &early,
        format!(
            "import sys\nsys.path.insert(0, {:?})\nimport surfvib_controller as sc\n\
             made = sc.make_command\n\
             def make_command(seq, *a, **k):\n    if seq > 3:\n        sys.exit(0)\n    return made(seq, *a, **k)\n\
             sc.make_command = make_command\nsys.exit(sc.main())\n",
            format!("{ROOT}/controller/python")
        ),
    )
    .unwrap();
    let o = surfvib(&tiny_external(
        &format!("{py} {early} --instance {{instance}}"),
        "1",
        &["--json", "--out", &s.path("early")],
    ));
    let bench = failed_json(&o);
    let bad = &bench["scenarios"][0]["failed_runs"][0];
    assert_eq!(bad["case"], "law external", "{bench}");
    let why = bad["error"].as_str().unwrap();
    assert!(
        why.contains("no command answers the run's last control boundary (tick 900 of 1000; 3 commands recorded"),
        "{why}"
    );
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    let file = "configs/scenarios/01-paper-baseline.toml";
    for (args, wants) in [
        (
            vec!["--scenarios", file, "--shard", "3/2"],
            "--shard \"3/2\"",
        ),
        (
            vec!["--scenarios", "configs/scenarios/nope.toml"],
            "nope.toml",
        ),
        (
            vec!["--scenarios", file, "--laws", "fixed,bogus"],
            "unknown law \"bogus\"",
        ),
        (vec!["--scenarios", file, "--seeds", "0"], "--seeds"),
        (
            vec!["--scenarios", file, "--frequencies", "-1"],
            "--frequencies",
        ),
        (vec!["--scenarios", "configs/paper.toml"], "not a scenario"),
        (
            vec!["--scenarios", file, "--laws", "external"],
            "--laws external needs --external CMD",
        ),
        (vec!["--scenarios", file, "--external", " "], "--external"),
        (
            vec!["--scenarios", file, "--amplitudes", "60"],
            "--amplitudes 60 is not allowed: the plant's vibrator takes 0 to 50 kN",
        ),
        (
            vec!["--scenarios", file, "--frequencies", "50"],
            "--frequencies 50 is not allowed: the plant's vibrator takes 0.5 to 40 Hz",
        ),
        (vec!["--scenarios", file, "--duration", "1e9"], "(0, 86400]"),
    ] {
        let all: Vec<&str> = ["bench", "control"]
            .into_iter()
            .chain(args.clone())
            .collect();
        let o = surfvib(&all);
        assert_eq!(o.code, Some(2), "{args:?}: {}", o.stderr);
        assert!(o.stderr.contains(wants), "{args:?}: {}", o.stderr);
        assert!(!o.stderr.contains("panicked"), "{}", o.stderr);
    }
    let o = surfvib(&["bench", "merge", "/nonexistent/shard.json"]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
}
