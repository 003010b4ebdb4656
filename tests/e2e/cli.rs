//! End-to-end tests of the `surfvib` CLI: each test runs the real binary
//! (`CARGO_BIN_EXE_surfvib`) in a fresh temporary directory and checks what a
//! user would see: exit code, stdout (JSON where the command offers it),
//! stderr and the files written.
//!
//! Simulations here are short (a few seconds of simulated time). They are
//! meant to run with `cargo test --workspace --release`, the command the
//! README gives, so the binary steps the model at full speed.

use std::ffi::OsStr;
use std::fs;
use std::path::Path;
use std::process::Command;

use serde_json::Value;

use crate::support::{cli, Scratch, ROOT};

// ---- harness ----

/// Number of nodes of the paper's well at dx = 5 m: 4200 m / 5 m + 1.
const PAPER_NODES: u64 = 841;

/// A path as a command-line argument (scratch paths are always UTF-8).
fn arg(p: &Path) -> &str {
    p.to_str().expect("scratch paths are UTF-8")
}

/// A number from a JSON document, with a message naming the key.
fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("JSON key {key:?} is missing or not a number in\n{v:#}"))
}

/// |a - b| / |b|.
fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The text of configs/paper.toml.
fn paper() -> String {
    fs::read_to_string(Path::new(ROOT).join("configs/paper.toml")).expect("read configs/paper.toml")
}

/// The paper's config with the `key = value` line of `key` replaced by
/// `replacement` (the key must start a line in configs/paper.toml).
fn paper_with(key: &str, replacement: &str) -> String {
    let mut found = false;
    let text: Vec<String> = paper()
        .lines()
        .map(|l| {
            if l.split('=').next().map(str::trim) == Some(key) {
                found = true;
                replacement.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "configs/paper.toml has no line for {key}");
    text.join("\n") + "\n"
}

/// A 3D survey: vertical to 1000 m, then building and turning right to
/// horizontal at 2200 m, held to 4000 m.
const SURVEY_3D: &str = "md_m,inc_deg,azi_deg
0,0,0
1000,0,0
1300,15,10
1600,35,25
1900,60,40
2200,85,50
3000,90,50
4000,90,50
";

// ---- help ----

#[test]
fn help_lists_every_command() {
    let r = cli(["--help"]).success();
    for cmd in ["friction", "simulate", "sweep", "validate", "check"] {
        assert!(
            r.stdout.lines().any(|l| l.trim_start().starts_with(cmd)),
            "--help does not list {cmd}\n{}",
            r.describe()
        );
    }
}

// ---- friction ----

#[test]
fn friction_gravity_reproduces_paper_totals() {
    let f = cli(["friction", "--normal-force", "gravity", "--json"]).json();
    let s = num(&f, "static_friction_kn");
    let k = num(&f, "dynamic_friction_kn");
    assert!(
        rel_err(s, 173.0) < 0.02,
        "static friction {s} kN, paper 173 kN"
    );
    assert!(
        rel_err(k, 144.0) < 0.02,
        "dynamic friction {k} kN, paper 144 kN"
    );
}

#[test]
fn friction_hook_load_is_eq_12() {
    for mode in ["gravity", "full"] {
        let f = cli(["friction", "--normal-force", mode, "--json"]).json();
        let hook = num(&f, "hook_load_kn");
        let expect =
            num(&f, "axial_weight_kn") - num(&f, "nominal_wob_kn") - num(&f, "static_friction_kn");
        assert!(
            rel_err(hook, expect) < 1e-6,
            "{mode}: hook load {hook} kN, G_t - WOB - F_fs = {expect} kN"
        );
    }
}

#[test]
fn friction_full_normal_force_exceeds_gravity_at_60kn() {
    // The heel of the build is in compression at 60 kN, which presses the
    // pipe onto the low side: more friction than the weight alone gives.
    let g = cli([
        "friction",
        "--normal-force",
        "gravity",
        "--nominal-wob",
        "60",
        "--json",
    ])
    .json();
    let f = cli([
        "friction",
        "--normal-force",
        "full",
        "--nominal-wob",
        "60",
        "--json",
    ])
    .json();
    let (sg, sf) = (num(&g, "static_friction_kn"), num(&f, "static_friction_kn"));
    assert!(sf > sg, "static friction: full {sf} kN, gravity {sg} kN");
}

#[test]
fn friction_nominal_wob_changes_full_totals_only() {
    let at = |mode: &str, wob: &str| {
        cli([
            "friction",
            "--normal-force",
            mode,
            "--nominal-wob",
            wob,
            "--json",
        ])
        .json()
    };
    let (g60, g100) = (at("gravity", "60"), at("gravity", "100"));
    for key in ["static_friction_kn", "dynamic_friction_kn"] {
        let (a, b) = (num(&g60, key), num(&g100, key));
        assert!(
            rel_err(b, a) < 1e-9,
            "gravity {key}: {a} kN at 60 kN WOB, {b} kN at 100 kN"
        );
    }
    let dh = num(&g60, "hook_load_kn") - num(&g100, "hook_load_kn");
    assert!(
        (dh - 40.0).abs() < 1e-6,
        "gravity: 40 kN more WOB should take 40 kN off the hook, took {dh}"
    );

    let (f60, f100) = (at("full", "60"), at("full", "100"));
    for key in ["static_friction_kn", "dynamic_friction_kn"] {
        let (a, b) = (num(&f60, key), num(&f100, key));
        assert!(
            rel_err(b, a) > 1e-3,
            "full {key} should depend on WOB: {a} kN at 60, {b} kN at 100"
        );
    }
}

#[test]
fn friction_runs_on_a_3d_survey() {
    let s = Scratch::new("friction_runs_on_a_3d_survey");
    let survey = s.write("build-and-turn.csv", SURVEY_3D);
    let f = cli(["friction", "--survey", arg(&survey), "--json"]).json();
    let length = num(&f, "string_length_m");
    assert!(
        (length - 4000.0).abs() < 1e-9,
        "string length {length} m, survey TD 4000 m"
    );
    assert_eq!(
        f["nodes"].as_u64(),
        Some(801),
        "4000 m at 5 m: 801 nodes\n{f:#}"
    );
    let (st, dy) = (
        num(&f, "static_friction_kn"),
        num(&f, "dynamic_friction_kn"),
    );
    assert!(
        st.is_finite() && dy > 0.0 && st > dy,
        "static {st} kN, dynamic {dy} kN"
    );
    let expect = num(&f, "axial_weight_kn") - num(&f, "nominal_wob_kn") - st;
    assert!(
        rel_err(num(&f, "hook_load_kn"), expect) < 1e-6,
        "hook load is not eq. (12)\n{f:#}"
    );
}

#[test]
fn config_survey_is_relative_to_the_config_file() {
    // The binary runs from the project root; the survey sits beside the config.
    let s = Scratch::new("config_survey_is_relative_to_the_config_file");
    s.write("well.csv", SURVEY_3D);
    let cfg = s.write(
        "with-survey.toml",
        format!("[well]\nsurvey = \"well.csv\"\n\n{}", paper()),
    );
    let f = cli(["friction", arg(&cfg), "--json"]).json();
    let length = num(&f, "string_length_m");
    assert!(
        (length - 4000.0).abs() < 1e-9,
        "string length {length} m: the survey (TD 4000 m) was not used"
    );
}

// ---- simulate ----

#[test]
fn simulate_json_has_the_summary_keys() {
    let r = cli(["simulate", "--json", "--duration", "6", "--settle", "2"]).json();
    for key in [
        "wob_mean_kn",
        "wob_std_kn",
        "rop_mean_m_per_h",
        "rms_max_g",
        "rms_near_bit_g",
        "realtime_factor",
    ] {
        let v = num(&r, key);
        assert!(v.is_finite(), "{key} = {v}");
    }
    assert_eq!(r["nodes"].as_u64(), Some(PAPER_NODES), "nodes\n{r:#}");
    let steps = r["steps"]
        .as_u64()
        .unwrap_or_else(|| panic!("steps is not an integer\n{r:#}"));
    let expect = (6.0 / num(&r, "dt_s")).round() as u64;
    assert_eq!(steps, expect, "steps for 6 s at dt {} s", num(&r, "dt_s"));
    // Without vibration the bit keeps close to the nominal WOB.
    let wob = num(&r, "wob_mean_kn");
    assert!(
        wob > 0.0 && wob < 120.0,
        "mean WOB {wob} kN without vibration at 60 kN nominal"
    );
}

#[test]
fn simulate_out_writes_timeseries_and_profile() {
    let s = Scratch::new("simulate_out_writes_timeseries_and_profile");
    let out = s.path("run");
    cli([
        "simulate",
        "--duration",
        "6",
        "--settle",
        "2",
        "--out",
        arg(&out),
    ])
    .success();

    let ts = fs::read_to_string(out.join("timeseries.csv")).expect("timeseries.csv written");
    let mut lines = ts.lines();
    // The fixed columns, then displacement/velocity/acceleration at the
    // surface, kickoff, landing and bit probes.
    let mut header = String::from("time_s,wob_kn,rop_m_per_h,hook_load_kn,bit_depth_m,surface_accel_g,surface_velocity_m_per_s,excitation_force_kn,off_bottom");
    for md in [0, 1290, 2190, 4200] {
        header.push_str(&format!(",u_{md}m_m,v_{md}m_m_per_s,a_{md}m_g"));
    }
    assert_eq!(lines.next(), Some(header.as_str()), "timeseries.csv header");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(
        rows.len() > 100,
        "timeseries.csv has {} rows for 6 s at 1 ms",
        rows.len()
    );
    assert!(
        rows.iter().all(|r| r.len() == 9 + 4 * 3),
        "every timeseries row has 21 fields"
    );
    let last_t: f64 = rows.last().unwrap()[0].parse().expect("time_s is a number");
    assert!(
        (last_t - 6.0).abs() < 2e-3,
        "last time {last_t} s, duration 6 s"
    );

    let pr = fs::read_to_string(out.join("profile.csv")).expect("profile.csv written");
    let mut lines = pr.lines();
    assert_eq!(
        lines.next(),
        Some("md_m,tvd_m,inc_deg,rms_window_peak_g,rms_overall_g,max_abs_g,grade"),
        "profile.csv header"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows.len() as u64,
        PAPER_NODES,
        "profile.csv: one row per node"
    );
    assert!(
        rows.iter().all(|r| r.len() == 7),
        "every profile row has 7 fields"
    );
    let md = |r: &Vec<&str>| r[0].parse::<f64>().expect("md_m is a number");
    assert_eq!(md(&rows[0]), 0.0, "the profile starts at the surface");
    assert!(
        (md(rows.last().unwrap()) - 4200.0).abs() < 1e-6,
        "the profile ends at the bit"
    );

    let summary: Value = serde_json::from_str(
        &fs::read_to_string(out.join("summary.json")).expect("summary.json written"),
    )
    .expect("summary.json is JSON");
    assert_eq!(summary["nodes"].as_u64(), Some(PAPER_NODES));
}

#[test]
fn vibration_raises_mean_wob() {
    let wob = |amplitude: &str| {
        let r = cli([
            "simulate",
            "--amplitude",
            amplitude,
            "--frequency",
            "10",
            "--duration",
            "10",
            "--settle",
            "4",
            "--json",
        ])
        .json();
        num(&r, "wob_mean_kn")
    };
    let (still, vibrated) = (wob("0"), wob("20"));
    assert!(
        vibrated > still,
        "mean WOB {still} kN without vibration, {vibrated} kN with 20 kN at 10 Hz"
    );
}

// ---- sweep ----

#[test]
fn sweep_has_baseline_and_cases_with_contiguous_grades() {
    let r = cli([
        "sweep",
        "--amplitudes",
        "20",
        "--frequencies",
        "5,10",
        "--duration",
        "4",
        "--json",
    ])
    .json();
    let cases = r["cases"]
        .as_array()
        .unwrap_or_else(|| panic!("no cases array\n{r:#}"));
    assert_eq!(
        cases.len(),
        3,
        "baseline + 1 amplitude x 2 frequencies\n{r:#}"
    );
    let pairs: Vec<(f64, f64)> = cases
        .iter()
        .map(|c| (num(c, "amplitude_kn"), num(c, "frequency_hz")))
        .collect();
    assert_eq!(
        pairs[0].0, 0.0,
        "the first case is the baseline without vibration"
    );
    assert!(
        pairs[1..].contains(&(20.0, 5.0)) && pairs[1..].contains(&(20.0, 10.0)),
        "cases {pairs:?}"
    );

    for c in cases {
        let iv = c["grade_intervals"]
            .as_array()
            .filter(|a| !a.is_empty())
            .unwrap_or_else(|| panic!("no grade intervals in\n{c:#}"));
        let (from, to) = (|v: &Value| num(v, "from_m"), |v: &Value| num(v, "to_m"));
        assert_eq!(from(&iv[0]), 0.0, "grades start at the surface\n{c:#}");
        assert!(
            (to(iv.last().unwrap()) - 4200.0).abs() < 1e-6,
            "grades end at TD\n{c:#}"
        );
        for w in iv.windows(2) {
            assert_eq!(to(&w[0]), from(&w[1]), "intervals are contiguous\n{c:#}");
        }
        for i in iv {
            assert!(from(i) < to(i), "empty or reversed interval {i}");
            assert!(
                i["grade"].as_u64().is_some(),
                "interval without a grade {i}"
            );
        }
    }
}

// ---- check ----

#[test]
fn check_accepts_the_paper_config() {
    let r = cli(["check", "configs/paper.toml"]).success();
    assert!(r.stdout.contains("ok"), "{}", r.describe());
}

// ---- bad input: exit 2, a message that names the problem, no panic ----

#[test]
fn unknown_config_key_is_a_usage_error() {
    let s = Scratch::new("unknown_config_key_is_a_usage_error");
    let cfg = s.write("bad.toml", "no_such_section = 1\n");
    cli(["check", arg(&cfg)]).usage_error(&["no_such_section"]);
}

#[test]
fn missing_config_file_is_a_usage_error() {
    let s = Scratch::new("missing_config_file_is_a_usage_error");
    let cfg = s.path("does-not-exist.toml");
    cli(["check", arg(&cfg)]).usage_error(&["does-not-exist.toml"]);
}

#[test]
fn binary_config_is_a_usage_error() {
    let s = Scratch::new("binary_config_is_a_usage_error");
    let cfg = s.write("garbage.toml", b"\x00\xff\xfe garbage [[[");
    cli(["check", arg(&cfg)]).usage_error(&["garbage.toml"]);
}

#[test]
fn kickoff_below_landing_is_a_usage_error() {
    let s = Scratch::new("kickoff_below_landing_is_a_usage_error");
    let cfg = s.write(
        "kickoff.toml",
        paper_with("kickoff_md_m", "kickoff_md_m = 2500.0"),
    );
    cli(["check", arg(&cfg)]).usage_error(&["kickoff_md_m"]);
}

#[test]
fn negative_section_length_is_a_usage_error() {
    let s = Scratch::new("negative_section_length_is_a_usage_error");
    // The only section gets an explicit, negative length.
    let text = paper_with(
        "youngs_modulus_pa",
        "youngs_modulus_pa = 2.1e11\nlength_m = -100.0",
    );
    let cfg = s.write("section.toml", text);
    cli(["check", arg(&cfg)]).usage_error(&["length_m"]);
}

#[test]
fn bad_vibrator_values_are_usage_errors() {
    let s = Scratch::new("bad_vibrator_values_are_usage_errors");
    for (key, bad) in [
        ("stroke_m", "-0.05"),
        ("max_piston_speed_m_s", "0.0"),
        ("max_force_kn", "nan"),
        ("max_power_kw", "1e12"),
        ("max_amplitude_kn", "-1"),
        ("min_frequency_hz", "0"),
        ("max_frequency_hz", "inf"),
        ("amplitude_rate_kn_per_s", "1e9"),
        ("frequency_rate_hz_per_s", "-5"),
    ] {
        let cfg = s.write(
            &format!("vibrator-{key}.toml"),
            format!("{}\n[vibrator]\n{key} = {bad}\n", paper()),
        );
        cli(["check", arg(&cfg)]).usage_error(&[&format!("vibrator.{key}")]);
    }
    let cfg = s.write(
        "vibrator-unknown.toml",
        format!("{}\n[vibrator]\nstroke_mm = 75\n", paper()),
    );
    cli(["check", arg(&cfg)]).usage_error(&["stroke_mm"]);
    let cfg = s.write(
        "vibrator-crossed.toml",
        format!(
            "{}\n[vibrator]\nmin_frequency_hz = 30\nmax_frequency_hz = 20\n",
            paper()
        ),
    );
    cli(["check", arg(&cfg)]).usage_error(&[
        "vibrator.max_frequency_hz = 20",
        "vibrator.min_frequency_hz = 30",
    ]);
    // The envelope is a force actuator's.
    let cfg = s.write(
        "vibrator-displacement.toml",
        format!(
            "{}\n[vibrator]\nmodel = \"hydraulic\"\n",
            paper().replace("excitation = \"force\"", "excitation = \"displacement\"")
        ),
    );
    cli(["check", arg(&cfg)]).usage_error(&["vibrator.model", "force actuator"]);
    // `simulate` refuses the same config the same way.
    let cfg = s.write(
        "vibrator-rate.toml",
        format!("{}\n[vibrator]\namplitude_rate_kn_per_s = 0\n", paper()),
    );
    cli(["simulate", arg(&cfg), "--duration", "1"])
        .usage_error(&["vibrator.amplitude_rate_kn_per_s = 0"]);
    // A valid section passes.
    let cfg = s.write(
        "vibrator-ok.toml",
        format!("{}\n[vibrator]\nstroke_m = 0.05\n", paper()),
    );
    cli(["check", arg(&cfg)]).success();
}

#[test]
fn nan_config_value_is_a_usage_error() {
    let s = Scratch::new("nan_config_value_is_a_usage_error");
    let cfg = s.write(
        "nan.toml",
        paper_with("mud_density_kg_m3", "mud_density_kg_m3 = nan"),
    );
    cli(["check", arg(&cfg)]).usage_error(&["mud_density_kg_m3"]);
}

#[test]
fn unstable_time_step_is_a_usage_error() {
    cli(["simulate", "--dt", "0.01", "--duration", "1"]).usage_error(&["stability limit"]);
}

#[test]
fn negative_duration_is_a_usage_error() {
    cli(["simulate", "--duration", "-5"]).usage_error(&["--duration"]);
}

/// A duration too long to hold is refused by name before anything is
/// allocated (it used to abort allocating the time series, with a
/// backtrace).
#[test]
fn absurd_durations_are_usage_errors() {
    for cmd in ["simulate", "run"] {
        cli([cmd, "--duration", "1e9"]).usage_error(&["--duration", "(0, 86400]"]);
    }
    cli([
        "sweep",
        "--amplitudes",
        "10",
        "--frequencies",
        "5",
        "--duration",
        "1e9",
    ])
    .usage_error(&["--duration", "(0, 86400]"]);
    cli(["bench", "control", "--duration", "1e9"]).usage_error(&["--duration", "86400"]);
    cli(["simulate", "--duration", "86400"])
        .usage_error(&["--sample-interval", "time-series samples"]);
}

#[test]
fn settle_not_below_duration_is_a_usage_error() {
    cli(["simulate", "--settle", "40", "--duration", "30"])
        .usage_error(&["--settle", "--duration"]);
}

#[test]
fn unwritable_out_dir_fails_before_running() {
    let r = cli([
        "simulate",
        "--out",
        "/proc/surfvib-cannot-write",
        "--duration",
        "1",
    ])
    .usage_error(&["--out", "/proc/surfvib-cannot-write"]);
    assert!(
        r.stdout.trim().is_empty(),
        "nothing should run\n{}",
        r.describe()
    );
}

#[test]
fn survey_not_monotonic_in_md_names_the_line() {
    let s = Scratch::new("survey_not_monotonic_in_md_names_the_line");
    let survey = s.write(
        "bad.csv",
        "md_m,inc_deg,azi_deg\n0,0,0\n500,10,20\n400,12,20\n",
    );
    cli(["friction", "--survey", arg(&survey)]).usage_error(&["line 4", "md_m"]);
}

#[test]
fn survey_non_number_names_the_line_and_value() {
    let s = Scratch::new("survey_non_number_names_the_line_and_value");
    let survey = s.write("abc.csv", "md_m,inc_deg,azi_deg\n0,0,0\n100,abc,0\n");
    cli(["friction", "--survey", arg(&survey)]).usage_error(&["line 3", "abc"]);
}

#[test]
fn validate_quick_passes_every_hard_check_and_writes_markdown() {
    let s = Scratch::new("validate_quick_passes_every_hard_check_and_writes_markdown");
    let md = s.path("validation.md");
    let v = cli(["validate", "--quick", "--json", "--markdown", arg(&md)]).json();
    assert_eq!(v["failed"].as_u64(), Some(0), "hard checks failed");
    assert!(
        v["passed"].as_u64().unwrap_or(0) >= 12,
        "passed {}",
        v["passed"]
    );
    let entries = v["entries"].as_array().expect("entries");
    for e in entries {
        for key in ["section", "name", "expected", "obtained", "verdict", "note"] {
            assert!(e.get(key).is_some(), "entry lacks {key}: {e}");
        }
    }
    let page = fs::read_to_string(&md).expect("markdown written");
    assert!(
        page.contains("Generated by `surfvib validate"),
        "page header"
    );
    assert!(page.contains("Natural frequencies"), "page sections");
}

#[test]
fn export_writes_the_recording_of_a_lockstep_run_as_csv() {
    let s = Scratch::new("export_writes_the_recording_of_a_lockstep_run_as_csv");
    let run = s.path("run");
    cli([
        "run",
        "--lockstep",
        "--duration",
        "2",
        "--controller",
        "fixed",
        "--out",
        arg(&run),
    ])
    .success();
    let csv = s.path("csv");
    cli([
        "export",
        arg(&run.join("recording.mcap")),
        "--csv",
        arg(&csv),
    ])
    .success();
    let samples = fs::read_to_string(csv.join("samples.csv")).expect("samples.csv");
    // Ticks 0..=2000 at 1 ms, one row each, after the header.
    assert_eq!(samples.lines().count(), 1 + 2001, "one row per tick");
    let commands = fs::read_to_string(csv.join("commands.csv")).expect("commands.csv");
    assert_eq!(
        commands.lines().count(),
        1 + 20,
        "one command per 100 ms control period"
    );
    assert!(csv.join("ground_truth.csv").exists() && csv.join("events.csv").exists());
}

#[test]
fn export_of_a_missing_recording_is_a_usage_error() {
    let s = Scratch::new("export_of_a_missing_recording_is_a_usage_error");
    let r = cli([
        "export",
        arg(&s.path("nope.mcap")),
        "--csv",
        arg(&s.path("csv")),
    ]);
    assert_eq!(r.code, Some(2), "exit code: {}", r.stderr);
    assert!(r.stderr.contains("nope.mcap"), "{}", r.stderr);
}

#[test]
fn a_depth_trigger_below_a_surveys_td_is_refused() {
    // The survey's TD (4500 m) is only known once the survey is read.
    let s = Scratch::new("a_depth_trigger_below_a_surveys_td_is_refused");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = format!(
        "[scenario]\nname = \"deep\"\nbase = \"{}\"\nmode = \"lockstep\"\nduration_s = 10.0\n\n\
         [[scenario.events]]\nat_bit_depth_m = 9000.0\nkind = \"end\"\n\n[well]\nsurvey = \"{}\"\n",
        root.join("configs/paper.toml").display(),
        root.join("configs/surveys/3d-build-turn.csv").display()
    );
    let path = s.path("deep.toml");
    fs::write(&path, scenario).unwrap();
    let r = cli(["check", arg(&path)]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("9000") && r.stderr.contains("4500"),
        "{}",
        r.stderr
    );
}

// ---- closed pipes ----

/// A pipe whose read end is already closed: every write to the other end
/// fails with EPIPE, deterministically (no race with a reader exiting).
fn closed_pipe() -> std::os::fd::OwnedFd {
    use std::os::fd::{FromRawFd, OwnedFd};
    let mut fds = [0; 2];
    // SAFETY: pipe writes two new descriptors into `fds`.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0, "pipe");
    // SAFETY: both descriptors are fresh and owned here.
    let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(read);
    write
}

#[test]
fn a_closed_stdout_ends_quietly_like_a_unix_tool() {
    use std::os::unix::process::ExitStatusExt;
    let s = Scratch::new("closed-stdout");
    for args in [
        &["friction"][..],
        &["friction", "--json"],
        &["check", "configs/paper.toml"],
        &["simulate", "--duration", "1", "--json"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_surfvib"))
            .args(args)
            .current_dir(ROOT)
            .env("TMPDIR", &s.dir)
            .stdout(closed_pipe())
            .output()
            .expect("run surfvib");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.signal(),
            Some(libc::SIGPIPE),
            "surfvib {args:?}: {:?}, stderr {stderr}",
            out.status
        );
        assert!(stderr.is_empty(), "surfvib {args:?} printed: {stderr}");
    }
}

#[test]
fn a_closed_stderr_does_not_turn_an_error_into_a_panic() {
    let s = Scratch::new("closed-stderr");
    let bad = s.dir.join("bad.toml");
    fs::write(&bad, "[friction]\nmodel = \"nonsense\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_surfvib"))
        .arg("check")
        .arg(&bad)
        .stderr(closed_pipe())
        .output()
        .expect("run surfvib");
    assert_eq!(out.status.code(), Some(2), "{:?}", out.status);
}

// ---- endless input files ----

#[test]
fn endless_input_files_are_refused_at_their_size_limit() {
    let s = Scratch::new("endless-input");
    cli(["check", "/dev/zero"]).usage_error(&["/dev/zero", "1 MiB", "config"]);
    cli(["simulate", "--survey", "/dev/zero", "--duration", "1"]).usage_error(&[
        "/dev/zero",
        "64 MiB",
        "survey",
    ]);
    let scenario = s.dir.join("base-zero.toml");
    fs::write(
        &scenario,
        "[scenario]\nname = \"z\"\nmode = \"lockstep\"\nduration_s = 1.0\nbase = \"/dev/zero\"\n",
    )
    .unwrap();
    cli([OsStr::new("check"), scenario.as_os_str()]).usage_error(&["/dev/zero", "1 MiB"]);
    cli(["bench", "merge", "/dev/zero"]).usage_error(&["/dev/zero", "MiB"]);
}
