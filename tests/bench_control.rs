//! `surfvib bench control` and `surfvib bench merge` end to end: the
//! in-process harness against a real lockstep run of the two processes,
//! a merge of two shards against the unsharded run, an external
//! controller process against the same law in-process, and bad flags.
//!
//! Run with `cargo test --release --test bench_control` (tiny durations and
//! grids: a few seconds in all).

use std::fs;
use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

struct Out {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn surfvib<S: AsRef<str>>(args: &[S]) -> Out {
    let out = Command::new(env!("CARGO_BIN_EXE_surfvib"))
        .args(args.iter().map(AsRef::as_ref))
        .current_dir(ROOT)
        .output()
        .expect("start the surfvib binary");
    Out {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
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
        let d = std::env::temp_dir().join(format!("surfvib-bench-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).expect("create the scratch directory");
        Scratch(d)
    }
    fn path(&self, name: &str) -> String {
        self.0.join(name).to_str().unwrap().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = fs::remove_dir_all(&self.0);
        }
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
        fs::write(s.path(&format!("s{i}.json")), shard.stdout).unwrap();
    }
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
