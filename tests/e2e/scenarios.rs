//! The shipped scenario library, `configs/scenarios/*.toml`, end to end:
//! every scenario passes `surfvib check`, runs in lockstep through the
//! launcher (`surfvib run`: the real plant and controller processes over
//! shared memory, duration and controller from its `[scenario]` section)
//! and ends with the outcome its `[scenario.expect]` states, read from the
//! run report. Then the errors a broken scenario gives.
//!
//! Run with `cargo test --release --test e2e -- scenarios::` (the runs are lockstep,
//! about 100x real time in release: under a second per scenario).

use std::fs;
use std::path::Path;

use surfvib_shared::config::Config;
use surfvib_shared::report::RunReport;
use surfvib_shared::scenario::{Action, Expect, Scenario, EVENT_KINDS};

use crate::support::{cli, Scratch, ROOT};

/// Expectations (`scenario-name: expect-key`) that only hold once the
/// timeline's events are applied, which they are not yet. The test checks
/// every other expectation, and checks that each of these still fails, so
/// that wiring the events makes it fail with "remove it from
/// PENDING_EVENT_EXPECTATIONS": then delete the entry. (The launcher now
/// kills and hangs the controller, so controller-crash and faults trip the
/// watchdog: none is pending.)
const PENDING_EVENT_EXPECTATIONS: &[&str] = &[];

/// The library the issue asks for, by `[scenario] name`; the files may hold more.
const REQUIRED: &[&str] = &[
    "paper-baseline",
    "paper-100kn",
    "lateral-3000m",
    "high-friction",
    "formation-change",
    "mud-pulse",
    "wired-pipe",
    "3d-survey",
    "controller-crash",
];

// ---- harness ----

/// Every shipped scenario file, sorted by name, as paths relative to ROOT.
fn library() -> Vec<String> {
    let dir = Path::new(ROOT).join("configs/scenarios");
    let mut files: Vec<String> = fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").file_name())
        .filter_map(|n| n.to_str().map(str::to_owned))
        .filter(|n| n.ends_with(".toml"))
        .map(|n| format!("configs/scenarios/{n}"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no scenarios in {}", dir.display());
    files
}

/// A shipped scenario, loaded as the CLI loads it.
fn load(file: &str) -> (Config, Scenario) {
    let cfg =
        Config::from_file(&Path::new(ROOT).join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let s = cfg
        .scenario
        .clone()
        .unwrap_or_else(|| panic!("{file} has no [scenario] section"));
    (cfg, s)
}

// ---- the library ----

#[test]
fn library_is_complete_and_every_file_says_what_it_is() {
    let files = library();
    let mut names = Vec::new();
    for file in &files {
        let text = fs::read_to_string(Path::new(ROOT).join(file)).expect("read a scenario");
        let mut lines = text.lines();
        let first = lines.next().unwrap_or("");
        assert!(
            first.starts_with("# ") && first.len() > 20,
            "{file}: the first line must be a one-line `# ...` description, got {first:?}"
        );
        assert!(
            !lines.next().unwrap_or("").starts_with('#'),
            "{file}: the description is one line: leave line 2 blank"
        );
        let (_, s) = load(file);
        assert!(!s.expect.is_empty(), "{file}: no [scenario.expect]");
        let stem = Path::new(file).file_stem().unwrap().to_str().unwrap();
        assert!(
            stem.ends_with(&format!("-{}", s.name)),
            "{file}: the file name should be NN-{}.toml",
            s.name
        );
        assert!(
            !names.contains(&s.name),
            "{file}: name {} used twice",
            s.name
        );
        names.push(s.name);
    }
    assert_eq!(
        names[0], "paper-baseline",
        "the first file is the paper baseline"
    );
    for r in REQUIRED {
        assert!(
            names.iter().any(|n| n == r),
            "no scenario named {r}: {names:?}"
        );
    }
}

#[test]
fn library_scenarios_are_what_their_names_say() {
    let by_name = |name: &str| {
        library()
            .into_iter()
            .map(|f| load(&f))
            .find(|(_, s)| s.name == name)
            .unwrap_or_else(|| panic!("no scenario {name}"))
    };
    let paper = Config::paper_default();
    let (c, _) = by_name("paper-baseline");
    assert_eq!(
        (
            &c.well,
            &c.string,
            &c.fluid,
            &c.friction,
            &c.bit,
            &c.operation
        ),
        (
            &paper.well,
            &paper.string,
            &paper.fluid,
            &paper.friction,
            &paper.bit,
            &paper.operation
        ),
        "the baseline is the paper's config"
    );
    assert_eq!(c.operation.nominal_wob_kn, 60.0);
    assert_eq!(by_name("paper-100kn").0.operation.nominal_wob_kn, 100.0);
    let p = by_name("lateral-3000m").0.well.profile.expect("a profile");
    assert_eq!(p.td_md_m - p.landing_md_m, 3000.0);
    let f = by_name("high-friction").0.friction;
    assert_eq!((f.mu_static, f.mu_dynamic), (0.40, 0.333));
    let kinds =
        |s: &Scenario| -> Vec<&'static str> { s.events.iter().map(|e| e.action.kind()).collect() };
    let (_, s) = by_name("formation-change");
    assert!(
        kinds(&s).contains(&"friction") && kinds(&s).contains(&"rop_law"),
        "{:?}",
        kinds(&s)
    );
    use surfvib_shared::config::TelemetryMode;
    assert_eq!(
        by_name("mud-pulse").0.telemetry.mode,
        TelemetryMode::MudPulse
    );
    assert_eq!(by_name("wired-pipe").0.telemetry.mode, TelemetryMode::Wired);
    let (c, _) = by_name("3d-survey");
    let survey = c.well.survey.expect("a survey well");
    let csv = fs::read_to_string(Path::new(ROOT).join("configs/scenarios").join(&survey))
        .expect("the survey named by 3d-survey, relative to the scenario");
    let azimuths: Vec<f64> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().trim().parse().unwrap())
        .collect();
    assert!(
        azimuths.iter().cloned().fold(f64::MIN, f64::max)
            - azimuths.iter().cloned().fold(f64::MAX, f64::min)
            > 10.0,
        "a 3D well turns"
    );
    let (_, s) = by_name("controller-crash");
    assert!(
        s.events
            .iter()
            .any(|e| matches!(e.action, Action::ControllerKill { .. })),
        "{:?}",
        s.events
    );
    assert!(s.expect.min_watchdog_trips >= Some(1));
    // Every event kind has an example in the library.
    let used: Vec<&str> = library().iter().flat_map(|f| kinds(&load(f).1)).collect();
    for k in EVENT_KINDS {
        assert!(used.contains(&k), "no shipped scenario uses kind = {k:?}");
    }
}

#[test]
fn every_scenario_passes_check() {
    for file in library() {
        let r = cli(["check", &file]);
        assert_eq!(r.code, Some(0), "{}", r.describe());
        assert!(r.stdout.contains(": ok"), "{}", r.describe());
    }
}

/// Whether the report meets one expectation; `None` when it is not set.
/// Returns (key, holds, what was wanted and obtained).
fn expectations(e: &Expect, report: &RunReport) -> Vec<(&'static str, bool, String)> {
    let mut out = Vec::new();
    let gain = report.wob_gain_percent;
    let grade = report.max_grade.map(u64::from);
    let trips = Some(report.watchdog_trips);
    if let Some(min) = e.min_wob_gain_percent {
        let ok = gain.is_some_and(|g| g >= min);
        out.push((
            "min_wob_gain_percent",
            ok,
            format!("wob_gain_percent >= {min}, got {gain:?}"),
        ));
    }
    if let Some(max) = e.max_wob_gain_percent {
        let ok = gain.is_some_and(|g| g <= max);
        out.push((
            "max_wob_gain_percent",
            ok,
            format!("wob_gain_percent <= {max}, got {gain:?}"),
        ));
    }
    if let Some(max) = e.max_grade {
        // The report's max_grade is the highest grade with time spent in it
        // (time_in_grade_s); recompute it from there as well.
        let from_table = report
            .time_in_grade_s
            .iter()
            .filter(|(_, &t)| t > 0.0)
            .map(|(&k, _)| u64::from(k))
            .max();
        let ok = grade.is_some() && grade == from_table && grade <= Some(u64::from(max));
        out.push((
            "max_grade",
            ok,
            format!("max_grade <= {max}, got {grade:?} (time_in_grade_s gives {from_table:?})"),
        ));
    }
    if let Some(min) = e.min_watchdog_trips {
        let ok = trips.is_some_and(|t| t >= min);
        out.push((
            "min_watchdog_trips",
            ok,
            format!("watchdog_trips >= {min}, got {trips:?}"),
        ));
    }
    if let Some(max) = e.max_watchdog_trips {
        let ok = trips.is_some_and(|t| t <= max);
        out.push((
            "max_watchdog_trips",
            ok,
            format!("watchdog_trips <= {max}, got {trips:?}"),
        ));
    }
    out
}

#[test]
fn pending_expectations_name_real_scenarios_and_keys() {
    let scenarios: Vec<Scenario> = library().iter().map(|f| load(f).1).collect();
    for p in PENDING_EVENT_EXPECTATIONS {
        let (name, key) = p.split_once(": ").expect("`name: key`");
        let s = scenarios
            .iter()
            .find(|s| s.name == name)
            .unwrap_or_else(|| panic!("{p}: no scenario {name}"));
        assert!(!s.events.is_empty(), "{p}: {name} has no events");
        let set = match key {
            "min_wob_gain_percent" => s.expect.min_wob_gain_percent.is_some(),
            "max_wob_gain_percent" => s.expect.max_wob_gain_percent.is_some(),
            "max_grade" => s.expect.max_grade.is_some(),
            "min_watchdog_trips" => s.expect.min_watchdog_trips.is_some(),
            "max_watchdog_trips" => s.expect.max_watchdog_trips.is_some(),
            other => panic!("{p}: unknown expectation {other}"),
        };
        assert!(set, "{p}: {name} does not set {key}");
    }
}

#[test]
fn every_scenario_runs_in_lockstep_with_its_expected_outcome() {
    let scratch = Scratch::new("runs");
    let mut failures = Vec::new();
    for file in library() {
        let (_, s) = load(&file);
        let out = scratch.path(&s.name);
        // Duration and controller come from the scenario; --lockstep forces
        // the mode whatever the file says.
        let r = cli([
            "run",
            &file,
            "--lockstep",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ]);
        let report = r.typed::<RunReport>();
        let saved: RunReport = serde_json::from_str(
            &fs::read_to_string(out.join("run-report.json")).expect("run-report.json"),
        )
        .expect("run-report.json is a run report");
        assert_eq!(saved, report, "{file}: printed and saved reports differ");
        assert_eq!(report.mode, "lockstep", "{file}");
        assert_eq!(report.controller, s.controller.name(), "{file}");
        assert_eq!(report.duration_s, s.duration_s, "{file}");
        let sim = report.sim_time_s;
        let has_end = s.events.iter().any(|e| matches!(e.action, Action::End {}));
        if has_end {
            assert!(sim <= s.duration_s + 1e-9, "{file}: ran {sim} s");
        } else {
            assert!((sim - s.duration_s).abs() < 1e-6, "{file}: ran {sim} s");
        }
        for (key, holds, what) in expectations(&s.expect, &report) {
            let id = format!("{}: {key}", s.name);
            let pending = PENDING_EVENT_EXPECTATIONS.contains(&id.as_str());
            match (pending, holds) {
                (false, false) => failures.push(format!("{file}: expected {what}")),
                (true, true) => failures.push(format!(
                    "{file}: {key} now holds ({what}): events are applied, remove \"{id}\" \
                     from PENDING_EVENT_EXPECTATIONS"
                )),
                _ => {}
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn flags_override_the_scenario() {
    let s = Scratch::new("override");
    let r = cli([
        "run",
        "configs/scenarios/01-paper-baseline.toml",
        "--real-time",
        "--duration",
        "1",
        "--controller",
        "fixed",
        "--amplitude",
        "5",
        "--json",
        "--out",
        s.path("run").to_str().unwrap(),
    ]);
    let report = r.typed::<RunReport>();
    assert_eq!(report.mode, "real-time", "{}", r.describe());
    assert_eq!(report.controller, "fixed");
    assert_eq!(report.duration_s, 1.0);

    // A scenario's fixed-law settings are used without flags, and
    // --amplitude is accepted when the scenario's law is fixed.
    let paper = Path::new(ROOT).join("configs/paper.toml");
    let file = s.write(
        "fixed.toml",
        format!(
            "# fixed law\n[scenario]\nname = \"fixed\"\nbase = {:?}\nmode = \"lockstep\"\n\
             duration_s = 2.0\ncontroller = \"fixed\"\nfixed_amplitude_kn = 5.0\n\
             fixed_frequency_hz = 8.0\n",
            paper.to_str().unwrap()
        ),
    );
    let r = cli([
        "run",
        file.to_str().unwrap(),
        "--amplitude",
        "6",
        "--json",
        "--out",
        s.path("fixed").to_str().unwrap(),
    ]);
    let report = r.typed::<RunReport>();
    assert_eq!(
        (report.mode.as_str(), report.controller.as_str()),
        ("lockstep", "fixed"),
        "{}",
        r.describe()
    );
    assert_eq!(report.duration_s, 2.0);
    // --amplitude with a law that is not fixed is still refused.
    let r = cli([
        "run",
        "configs/scenarios/01-paper-baseline.toml",
        "--amplitude",
        "5",
    ]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("--controller fixed"), "{}", r.describe());
}

// ---- broken scenarios ----

/// A scenario on the paper's well (by reference) with these event tables.
fn broken(events: &[&str]) -> String {
    let paper = Path::new(ROOT).join("configs/paper.toml");
    let mut s = format!(
        "# broken\n[scenario]\nname = \"broken\"\nbase = {:?}\nmode = \"lockstep\"\nduration_s = 60.0\n",
        paper.to_str().unwrap()
    );
    for e in events {
        s.push_str("\n[[scenario.events]]\n");
        s.push_str(e);
        s.push('\n');
    }
    s
}

#[test]
fn broken_scenarios_exit_2_naming_the_event_and_the_problem() {
    let s = Scratch::new("broken");
    let ok = "at_s = 5.0\nkind = \"nominal_wob\"\nnominal_wob_kn = 70.0";
    for (name, second, needles) in [
        (
            "unknown-kind",
            "at_s = 10.0\nkind = \"lubricate\"",
            &["scenario.events[1]", "unknown variant `lubricate`", "nominal_wob"][..],
        ),
        (
            "unknown-field",
            "at_s = 10.0\nkind = \"command_loss\"\nduration = 1.0",
            &["scenario.events[1]", "unknown field `duration`", "duration_s"],
        ),
        (
            "out-of-order",
            "at_s = 2.0\nkind = \"end\"",
            &[
                "scenario.events[1].at_s = 2",
                "scenario.events[0].at_s = 5",
                "out of order",
            ],
        ),
        (
            "beyond-td",
            "at_bit_depth_m = 4500.0\nkind = \"end\"",
            &[
                "scenario.events[1].at_bit_depth_m = 4500",
                "beyond TD",
                "well.profile.td_md_m = 4200",
            ],
        ),
        (
            "friction-beyond-td",
            "at_s = 10.0\nkind = \"friction\"\nfrom_md_m = 4000.0\nto_md_m = 4250.0\nmu_static = 0.2\nmu_dynamic = 0.15",
            &["scenario.events[1].to_md_m = 4250", "beyond TD", "4200"],
        ),
        (
            "two-triggers",
            "at_s = 10.0\nat_bit_depth_m = 4200.5\nkind = \"end\"",
            &["scenario.events[1]", "two triggers", "exactly one"],
        ),
        (
            "no-trigger",
            "kind = \"end\"",
            &["scenario.events[1]", "no trigger", "at_s", "at_bit_depth_m"],
        ),
    ] {
        let file = s.write(&format!("{name}.toml"), broken(&[ok, second]));
        let r = cli(["check", file.to_str().unwrap()]);
        let d = r.describe();
        assert_eq!(r.code, Some(2), "{name}: expected exit code 2\n{d}");
        assert!(!r.stderr.contains("panicked"), "{name}\n{d}");
        assert_eq!(r.stderr.trim().lines().count(), 1, "{name}: one line\n{d}");
        assert!(r.stderr.contains(file.to_str().unwrap()), "{name}: names the file\n{d}");
        for n in needles {
            assert!(r.stderr.contains(n), "{name}: stderr should mention {n:?}\n{d}");
        }
        // `run` refuses it the same way, before starting anything.
        let r = cli(["run", file.to_str().unwrap(), "--lockstep"]);
        assert_eq!(r.code, Some(2), "{name}: run\n{}", r.describe());
    }
}
