//! End-to-end tests of `surfvib run` and of the two processes it starts:
//! real processes, real iceoryx2 shared memory, no timing assertions.
//!
//! The plant and controller binaries must sit next to `surfvib` (as
//! `cargo test --workspace --release` builds them). Every test uses its own
//! instance id and removes that instance's files from /dev/shm at the end.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use surfvib_plant::recording::{read_recording, EventKind};
use surfvib_shared::ipc::{Instance, Service};
use surfvib_shared::report::{ControllerReport, PlantReport, RunReport};
use surfvib_shared::wire::{
    Command as WireCommand, PlantSample, FLAG_ENVELOPE, FLAG_SATURATING, LIMIT_STROKE,
    PROTOCOL_VERSION,
};

use crate::support::*;

fn grade_time_at_or_above(report: &RunReport, g: u32) -> f64 {
    (g..8)
        .map(|k| report.time_in_grade_s.get(&k).copied().unwrap_or(0.0))
        .sum()
}

// ---- lockstep ----

#[test]
fn lockstep_adaptive_beats_no_vibration_and_stays_below_grade_3() {
    let s = Scratch::new("adaptive");
    let out = s.path("run");
    let r = run_report_ok(&[
        "run",
        "--lockstep",
        "--duration",
        "30",
        "--instance",
        &s.instance,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.controller, "adaptive");
    assert_eq!(r.mode, "lockstep");
    let baseline = r.baseline.as_ref().expect("a baseline");
    let wob = r.wob_mean_kn.expect("WOB statistics");
    assert!(
        wob > baseline.wob_mean_kn,
        "adaptive WOB {wob} kN not above the no-vibration {} kN",
        baseline.wob_mean_kn
    );
    assert!(r.wob_gain_percent.expect("a WOB gain") > 0.0);
    assert_eq!(
        grade_time_at_or_above(&r, 3),
        0.0,
        "time at grade >= 3: {:?}",
        r.time_in_grade_s
    );
    assert_eq!(r.dropped_records, 0);
    assert_eq!(r.commands_applied, 300, "one command per 100 ms period");
    assert_eq!(r.commands_sent, Some(300));
    assert_eq!(r.lockstep_timeouts, 0);
    let sample = r.latency_us.sample.as_ref().expect("latency_us.sample");
    for (k, v) in [
        ("p50", sample.p50),
        ("p99", sample.p99),
        ("p999", sample.p999),
        ("max", sample.max),
    ] {
        assert!(v.is_some(), "latency_us.sample.{k} missing: {sample:?}");
    }
    // The plant's paths (command, round_trip, tick_compute) are numbers by type.
    // The run directory holds what ran and what each process said.
    for file in [
        "config.toml",
        "plant-report.json",
        "controller-report.json",
        "run-report.json",
        "run-report.txt",
    ] {
        assert!(out.join(file).is_file(), "{file} not written");
    }
    assert_eq!(report::<RunReport>(&out.join("run-report.json")), r);
    // The pictures, drawn after the run from the series the plant gathered
    // while recording; its hand-off file is gone.
    assert!(!out.join(surfvib_plant::recording::SERIES_FILE).exists());
    for file in [
        "timeseries.svg",
        "timeseries.png",
        "profile.svg",
        "profile.png",
    ] {
        let p = out.join("plots").join(file);
        assert!(
            std::fs::metadata(&p).is_ok_and(|m| m.len() > 1000),
            "{} not written",
            p.display()
        );
    }
    let svg = std::fs::read_to_string(out.join("plots/timeseries.svg")).unwrap();
    assert!(
        svg.contains("WOB (kN)") && svg.contains("commanded"),
        "timeseries.svg labels"
    );
    let txt = std::fs::read_to_string(out.join("run-report.txt")).unwrap();
    assert!(
        txt.contains("without vibration") && txt.contains("round_trip"),
        "{txt}"
    );
}

/// `--no-plots`: the same run without pictures (nor the plant's hand-off
/// for them); the report says none were drawn.
#[test]
fn a_run_with_no_plots_draws_none_and_leaves_no_hand_off() {
    let s = Scratch::new("noplots");
    let out = s.path("run");
    let r = run_report_ok(&[
        "run",
        "--lockstep",
        "--duration",
        "3",
        "--instance",
        &s.instance,
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--json",
    ]);
    assert_eq!(r.ticks, 3000);
    assert!(out.join("recording.mcap").is_file());
    assert!(!out.join("plots").exists(), "no pictures asked for");
    assert!(!out.join(surfvib_plant::recording::SERIES_FILE).exists());
    let timing = r.timing.as_ref().expect("the launcher's timing");
    assert_eq!(timing.plots_s, None);
}

/// The paper's well with `extra` appended, a lockstep run of the fixed law
/// at 50 kN and 1 Hz for 8 s: the run report, the plant report and the
/// recording.
fn fixed_50kn_1hz(
    s: &Scratch,
    name: &str,
    extra: &str,
) -> (RunReport, PlantReport, surfvib_plant::recording::Recording) {
    let paper =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml"))
            .unwrap();
    let config = s.path(&format!("{name}.toml"));
    std::fs::write(&config, format!("{paper}\n{extra}\n")).unwrap();
    let out = s.path(name);
    let r = run_report_ok(&[
        "run",
        config.to_str().unwrap(),
        "--lockstep",
        "--duration",
        "8",
        "--controller",
        "fixed",
        "--amplitude",
        "50",
        "--frequency",
        "1",
        "--instance",
        &s.instance_n(u32::from(!extra.is_empty())),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let plant = report(&out.join("plant-report.json"));
    let rec = read_recording(&out.join("recording.mcap")).unwrap();
    (r, plant, rec)
}

fn is_limit_event(k: EventKind) -> bool {
    k.name().ends_with("_limit_bound") || k.name().ends_with("_limit_released")
}

#[test]
fn a_binding_stroke_is_reported_recorded_and_flagged_and_none_without_an_envelope() {
    let s = Scratch::new("stroke");
    let (r, plant, rec) = fixed_50kn_1hz(&s, "vib", "[vibrator]\nstroke_m = 0.03");
    // The plant report: seconds bound per limit, the peak stroke.
    let v = plant.vibrator.as_ref().expect("the vibrator's report");
    let stroke_s = v.bound_s.stroke;
    assert!(stroke_s > 0.5, "{v:#?}");
    assert!((v.peak_stroke_m - 0.03).abs() < 1e-3, "{v:#?}");
    assert_eq!(v.envelope.stroke_m, 0.03);
    // The run report carries it and its text shows it.
    assert_eq!(r.vibrator.as_ref(), Some(v));
    let txt = std::fs::read_to_string(s.path("vib").join("run-report.txt")).unwrap();
    assert!(txt.contains("vibrator limits bound, s: stroke"), "{txt}");

    // The samples: the envelope, the stroke used and the saturation bits.
    let samples: Vec<&PlantSample> = rec.samples().collect();
    assert!(samples.iter().all(|x| x.flags & FLAG_ENVELOPE != 0));
    assert!(samples.iter().all(|x| x.envelope_stroke_m == 0.03));
    let z = samples[0].top_impedance_n_s_m;
    assert!((100e3..200e3).contains(&z), "top impedance {z} N s/m");
    let saturating = samples
        .iter()
        .filter(|x| x.flags & FLAG_SATURATING != 0 && x.vibrator_limits & LIMIT_STROKE != 0)
        .count();
    assert!(saturating > 100, "{saturating} samples with the stroke bit");
    assert!(samples
        .iter()
        .all(|x| x.stroke_peak_m <= 0.03 + 1e-6 && x.stroke_used_m.abs() <= x.stroke_peak_m));
    // The controller read the envelope: 50 kN asked, Z omega X allowed.
    let cap = z * std::f64::consts::TAU * 1.0 * 0.03;
    let applied = samples.last().unwrap().applied_amplitude_n;
    assert!(
        applied <= cap + 1e-6 && applied > 0.9 * cap,
        "applied {applied} N, envelope cap {cap} N"
    );

    // The events: one episode, released at the end with the seconds bound.
    let events: Vec<_> = rec.events().filter(|e| is_limit_event(e.kind)).collect();
    assert_eq!(events.len(), 2, "{events:?}");
    assert_eq!(events[0].kind, EventKind::StrokeLimitBound);
    assert!(events[0].sim_time_s > 0.0);
    assert_eq!(events[1].kind, EventKind::StrokeLimitReleased);
    assert!(
        (events[1].value - stroke_s).abs() < 1e-9,
        "{events:?} vs {stroke_s}"
    );
    // The envelope replays bit for bit, its sample fields included.
    let rec_path = s.path("vib").join("recording.mcap");
    let o = run_surfvib(&["replay", rec_path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("identical"), "{}", text(&o.stdout));

    // `model = "ideal"` (the default is the hydraulic envelope): an ideal
    // force source, none of it.
    let (r, plant, rec) = fixed_50kn_1hz(&s, "ideal", "[vibrator]\nmodel = \"ideal\"");
    assert!(plant.vibrator.is_none(), "{plant:#?}");
    assert!(r.vibrator.is_none());
    let txt = std::fs::read_to_string(s.path("ideal").join("run-report.txt")).unwrap();
    assert!(!txt.contains("vibrator"), "{txt}");
    assert!(rec.events().all(|e| !is_limit_event(e.kind)));
    for x in rec.samples() {
        assert_eq!(x.flags & (FLAG_ENVELOPE | FLAG_SATURATING), 0);
        assert_eq!(
            (
                x.vibrator_limits,
                x.stroke_used_m,
                x.stroke_peak_m,
                x.envelope_stroke_m
            ),
            (0, 0.0, 0.0, 0.0)
        );
        assert!(x.top_impedance_n_s_m > 0.0);
    }
    // No cap: still ramping (5 kN/s) past what the envelope allowed.
    let last = rec.samples().last().unwrap();
    assert!(
        last.applied_amplitude_n > cap + 5e3,
        "{}",
        last.applied_amplitude_n
    );
}

#[test]
fn two_lockstep_runs_in_parallel_do_not_interfere() {
    let s = Scratch::new("parallel");
    let runs: Vec<_> = (1..=2)
        .map(|n| {
            let id = s.instance_n(n);
            let out = s.path(&format!("run{n}"));
            std::thread::spawn(move || {
                run_report_ok(&[
                    "run",
                    "--lockstep",
                    "--duration",
                    "10",
                    "--instance",
                    &id,
                    "--out",
                    out.to_str().unwrap(),
                    "--json",
                ])
            })
        })
        .collect();
    let reports: Vec<RunReport> = runs.into_iter().map(|t| t.join().unwrap()).collect();
    for r in &reports {
        assert_eq!(r.commands_applied, 100, "10 s / 100 ms periods: {r:?}");
        assert_eq!(r.commands_rejected, 0);
        assert_eq!(r.commands_stale, 0);
    }
    assert_ne!(reports[0].instance, reports[1].instance);
    // Lockstep is deterministic: without timeouts the two runs are the same run.
    if reports.iter().all(|r| r.lockstep_timeouts == 0) {
        assert_eq!(reports[0].wob_mean_kn, reports[1].wob_mean_kn);
        assert_eq!(reports[0].time_in_grade_s, reports[1].time_in_grade_s);
    }
}

#[test]
fn fixed_law_in_lockstep_reproduces_offline_simulate() {
    // The plant and the fixed law ramp the amplitude up from 0 (a soft start
    // of about 2 s at the default slew rates) where `simulate` applies 20 kN
    // from t = 0; the statistics start at 10 s, when the ramp is long over,
    // so the means agree closely but not to the last digit.
    let s = Scratch::new("fixed");
    let offline = run_ok(&[
        "simulate",
        "--amplitude",
        "20",
        "--frequency",
        "10",
        "--json",
    ]);
    let r = run_report_ok(&[
        "run",
        "--lockstep",
        "--duration",
        "30",
        "--controller",
        "fixed",
        "--amplitude",
        "20",
        "--frequency",
        "10",
        "--instance",
        &s.instance,
        "--out",
        s.path("run").to_str().unwrap(),
        "--json",
    ]);
    let (a, b) = (r.wob_mean_kn.unwrap(), f(&offline, "wob_mean_kn"));
    assert!(
        (a - b).abs() <= 0.01 * b,
        "lockstep fixed 20 kN / 10 Hz: WOB {a:.2} kN, offline simulate {b:.2} kN (more than 1% apart)"
    );
    // The baseline is the same offline model without vibration.
    let still = run_ok(&["simulate", "--amplitude", "0", "--json"]);
    let base = r.baseline.as_ref().unwrap().wob_mean_kn;
    assert!((base - f(&still, "wob_mean_kn")).abs() < 1e-9 * base.abs().max(1.0));
}

#[test]
fn an_external_controller_connects_by_instance() {
    let s = Scratch::new("external");
    let out = s.path("run");
    let mut launcher = Watched::spawn(Command::new(surfvib()).args([
        "run",
        "--controller",
        "external",
        "--lockstep",
        "--duration",
        "2",
        "--instance",
        &s.instance,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    launcher.wait_for("external controller", Duration::from_secs(30));
    launcher.wait_for(
        &format!("surfvib/{}/controller/commands", s.instance),
        Duration::from_secs(5),
    );
    // The settings service too: a controller reads it before it publishes.
    launcher.wait_for(
        &format!("surfvib/{}/plant/settings", s.instance),
        Duration::from_secs(5),
    );
    // Any client speaking the contract will do; here: our own controller binary.
    let ctl = Watched::spawn(Command::new(sibling("surfvib-controller")).args([
        "--instance",
        &s.instance,
        "--law",
        "fixed",
        "--wait",
        "busy",
    ]));
    let (st, err) = ctl.finish(Duration::from_secs(60));
    assert!(st.success(), "controller: {st:?}\n{err}");
    let (st, err) = launcher.finish(Duration::from_secs(60));
    assert!(st.success(), "launcher: {st:?}\n{err}");
    let r: RunReport = report(&out.join("run-report.json"));
    assert_eq!(r.controller, "external");
    assert_eq!(r.commands_applied, 20);
    assert!(
        r.latency_us.sample.is_none(),
        "no controller report to take it from"
    );
}

// ---- real time ----

#[test]
fn a_short_real_time_run_with_the_event_driven_controller() {
    let s = Scratch::new("realtime");
    let r = run_report_ok(&[
        "run",
        "--duration",
        "2",
        "--controller",
        "fixed",
        "--wait",
        "event",
        "--instance",
        &s.instance,
        "--out",
        s.path("run").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.mode, "real-time");
    assert_eq!(r.wait.as_deref(), Some("event"));
    assert!(r.latency_us.sample.as_ref().unwrap().count > 0);
    assert!(r.latency_us.tick_lateness.count > 0);
    // overruns and dropped_records are counts by type.
    assert!(r.commands_applied > 0);
}

/// Whether this process may write the kernel's CPU wake-up latency
/// request (root's by default): then a plant run here may too.
fn may_bound_wake_latency() -> bool {
    std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .is_ok()
}

#[test]
fn a_real_time_plant_bounds_the_cpu_wake_up_latency_and_lockstep_only_when_asked() {
    let s = Scratch::new("wake");
    let may = may_bound_wake_latency();
    // Beside the bound: the spin before each real-time deadline (default
    // 100 us, `--spin-us`; none in lockstep, which keeps no deadlines).
    for (name, extra, asked, spin) in [
        ("rt", &["--real-time"][..], Some(0), Some(100.0)),
        (
            "rt-off",
            &["--real-time", "--wake-latency-us", "off", "--spin-us", "0"][..],
            None,
            Some(0.0),
        ),
        ("ls", &["--lockstep"][..], None, None),
        (
            "ls-5",
            &["--lockstep", "--wake-latency-us", "5"][..],
            Some(5),
            None,
        ),
    ] {
        let dir = s.path(name);
        let mut args = vec![
            "run",
            "--duration",
            "1",
            "--controller",
            "fixed",
            "--out",
            dir.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        run_report_ok(&args);
        let plant: PlantReport = report(&dir.join("plant-report.json"));
        assert_eq!(plant.deadline_spin_us, spin, "{name}");
        let lines = plant.rt_setup.join("\n");
        let line = plant
            .rt_setup
            .iter()
            .find(|l| l.starts_with("CPU wake-up latency"));
        match asked {
            None => {
                assert_eq!(plant.cpu_wake_latency_us, None, "{name}: {lines}");
                assert_eq!(plant.cpu_idle_driver, None, "{name}: {lines}");
                assert!(line.is_none(), "{name}: {lines}");
            }
            Some(us) if may => {
                assert_eq!(plant.cpu_wake_latency_us, Some(us), "{name}: {lines}");
                let line = line.unwrap_or_else(|| panic!("{name}: {lines}"));
                assert!(line.contains(&format!("at most {us} us")), "{name}: {line}");
                // Whether the bound does anything is the kernel's cpuidle
                // driver's to say, and the report says which.
                let driver =
                    std::fs::read_to_string("/sys/devices/system/cpu/cpuidle/current_driver")
                        .map(|d| d.trim().to_string())
                        .ok()
                        .filter(|d| !d.is_empty() && d != "none");
                assert_eq!(plant.cpu_idle_driver, driver, "{name}: {lines}");
                assert_eq!(
                    line.contains("no cpuidle driver"),
                    driver.is_none(),
                    "{name}: {line}"
                );
            }
            Some(us) => {
                // Refused: said, and the run went on without it.
                assert_eq!(plant.cpu_wake_latency_us, None, "{name}: {lines}");
                let line = line.unwrap_or_else(|| panic!("{name}: {lines}"));
                assert!(
                    line.contains(&format!("bound of {us} us refused")),
                    "{name}: {line}"
                );
            }
        }
    }
}

#[test]
fn ctrl_c_stops_both_processes_which_flush_their_reports() {
    let s = Scratch::new("ctrlc");
    let out = s.path("run");
    let mut launcher = Watched::spawn(Command::new(surfvib()).args([
        "run",
        "--duration",
        "60",
        "--controller",
        "fixed",
        "--instance",
        &s.instance,
        "--out",
        out.to_str().unwrap(),
    ]));
    launcher.wait_for("surfvib-controller: ready", Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(700));
    // SAFETY: kill(2) on our own child, not yet reaped.
    unsafe { libc::kill(launcher.pid(), libc::SIGINT) };
    let (st, err) = launcher.finish(Duration::from_secs(30));
    assert_eq!(st.code(), Some(130), "{err}");
    let r: RunReport = report(&out.join("run-report.json"));
    assert!(r.interrupted);
    assert!(r.sim_time_s < 60.0);
    let plant: PlantReport = report(&out.join("plant-report.json"));
    assert!(plant.stopped_early);
    let ctl: ControllerReport = report(&out.join("controller-report.json"));
    assert!(ctl.ending == "stopped" || ctl.ending == "final", "{ctl:?}");
    // No pictures for a stopped run, and the plant's hand-off for them is
    // not left behind.
    assert!(!out.join(surfvib_plant::recording::SERIES_FILE).exists());
    assert_none_left(&s.instance);
}

// ---- failures ----

#[test]
fn the_controller_says_the_plant_is_gone_when_it_is_killed() {
    let s = Scratch::new("gone");
    for (n, wait) in [(1, "busy"), (2, "event"), (3, "listener")] {
        let id = s.instance_n(n);
        let dir = s.path(wait);
        let mut plant = Watched::spawn(Command::new(sibling("surfvib-plant")).args([
            "--instance",
            &id,
            "--duration",
            "120",
            "--out",
            dir.to_str().unwrap(),
        ]));
        plant.wait_for("surfvib-plant: ready", Duration::from_secs(30));
        let mut ctl = Watched::spawn(Command::new(sibling("surfvib-controller")).args([
            "--instance",
            &id,
            "--law",
            "fixed",
            "--wait",
            wait,
            "--out",
            dir.to_str().unwrap(),
        ]));
        ctl.wait_for("surfvib-controller: ready", Duration::from_secs(30));
        std::thread::sleep(Duration::from_millis(500));
        plant.child.kill().unwrap(); // SIGKILL: no report, no last sample
        let (st, _) = plant.finish(Duration::from_secs(10));
        assert_eq!(std::os::unix::process::ExitStatusExt::signal(&st), Some(9));
        let (st, err) = ctl.finish(Duration::from_secs(30));
        assert_eq!(st.code(), Some(3), "{wait}: {err}");
        assert!(err.contains("plant is gone"), "{wait}: {err}");
        let r: ControllerReport = report(&dir.join("controller-report.json"));
        assert_eq!(r.ending, "plant_gone");
        assert!(r.samples_seen > 0);
    }
}

#[test]
fn the_launcher_reports_a_plant_that_dies_and_reaps_the_controller() {
    let s = Scratch::new("dies");
    let out = s.path("run");
    let mut launcher = Watched::spawn(Command::new(surfvib()).args([
        "run",
        "--duration",
        "120",
        "--controller",
        "fixed",
        "--instance",
        &s.instance,
        "--out",
        out.to_str().unwrap(),
    ]));
    launcher.wait_for("surfvib-controller: ready", Duration::from_secs(30));
    let plants = pids_with(&["surfvib-plant", "--instance", &s.instance]);
    assert_eq!(plants.len(), 1, "one plant process: {plants:?}");
    // SAFETY: kill(2) on a pid we just found running with our instance id.
    unsafe { libc::kill(plants[0], libc::SIGKILL) };
    let (st, err) = launcher.finish(Duration::from_secs(60));
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(
        err.contains("the plant was killed by signal 9 (SIGKILL)"),
        "{err}"
    );
    assert_none_left(&s.instance);
}

#[test]
fn the_controller_refuses_a_plant_with_another_protocol_version() {
    let s = Scratch::new("protocol");
    let instance = Instance::new(&s.instance).unwrap();
    // A fake plant: just enough of the contract to send one bad sample.
    let node = instance.node("plant").unwrap();
    let samples = node
        .service_builder(&instance.service_name(Service::Samples))
        .publish_subscribe::<PlantSample>()
        .open_or_create()
        .unwrap();
    let _commands = node
        .service_builder(&instance.service_name(Service::Commands))
        .publish_subscribe::<WireCommand>()
        .open_or_create()
        .unwrap();
    let publisher = samples.publisher_builder().create().unwrap();
    let _settings = FakeSettings::start(&s.instance, 0.1);
    let mut ctl = Watched::spawn(Command::new(sibling("surfvib-controller")).args([
        "--instance",
        &s.instance,
        "--law",
        "fixed",
    ]));
    ctl.wait_for("surfvib-controller: ready", Duration::from_secs(30));
    let bad = PlantSample {
        protocol_version: PROTOCOL_VERSION + 1,
        ..PlantSample::default()
    };
    let until = Instant::now() + Duration::from_secs(20);
    while ctl.child.try_wait().unwrap().is_none() && Instant::now() < until {
        publisher.send_copy(bad).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    let (st, err) = ctl.finish(Duration::from_secs(10));
    assert_eq!(st.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("version {}", PROTOCOL_VERSION + 1))
            && err.contains(&format!("version {PROTOCOL_VERSION}")),
        "the message names both versions: {err}"
    );
}

#[test]
fn bad_run_flags_exit_2_naming_the_flag() {
    for (args, needle) in [
        (vec!["run", "--controller", "pid"], "--controller"),
        (vec!["run", "--amplitude", "20"], "--controller fixed"),
        (vec!["run", "--duration", "-1"], "--duration"),
        (vec!["run", "--instance", "a/b"], "--instance"),
        (vec!["run", "--tick-ms", "0.3"], "--tick-ms"),
        (vec!["run", "--wake-latency-us", "-3"], "--wake-latency-us"),
        (
            vec!["run", "--wake-latency-us", "2000000"],
            "0 to 1000000, or off",
        ),
        (vec!["run", "no-such-config.toml"], "no-such-config.toml"),
    ] {
        let out = run_surfvib(&args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

// ---- access: owner-only shared memory and run files ----

fn mode(p: &Path) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).unwrap().permissions().mode() & 0o777
}

/// Every file under `dir` is 0600 and every directory 0700 (`dir` too).
fn assert_owner_only_tree(dir: &Path) {
    assert_eq!(mode(dir), 0o700, "{}", dir.display());
    let mut files = 0;
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            assert_owner_only_tree(&p);
        } else {
            assert_eq!(mode(&p), 0o600, "{}", p.display());
            files += 1;
        }
    }
    assert!(
        files > 0 || dir.read_dir().unwrap().next().is_some(),
        "{} is empty",
        dir.display()
    );
}

#[test]
fn shared_memory_and_run_files_are_readable_by_the_owner_only() {
    let s = Scratch::new("access");
    let plant_out = s.path("plant");
    // The plant alone waits for a controller: its services exist meanwhile.
    let mut plant = Watched::spawn(Command::new(sibling("surfvib-plant")).args([
        "--instance",
        &s.instance,
        "--lockstep",
        "--duration",
        "0.2",
        "--wait-for-controller-s",
        "120",
        "--out",
        plant_out.to_str().unwrap(),
    ]));
    plant.wait_for("surfvib-plant: ready", Duration::from_secs(60));
    let prefix = format!("surfvib_{}_", s.instance);
    let shm: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect();
    // Samples, events, commands, ground truth: data and dynamic segments,
    // and the global management segment iceoryx2 makes 0666.
    assert!(shm.len() >= 5, "{shm:?}");
    assert!(
        shm.iter()
            .any(|p| p.to_string_lossy().ends_with(".global_mgmt")),
        "{shm:?}"
    );
    for p in &shm {
        assert_eq!(mode(p) & 0o077, 0, "{} is {:o}", p.display(), mode(p));
    }
    // iceoryx2's static service files (under its root path) are owner-only too.
    let services_dir = Path::new(surfvib_shared::ipc::ROOT_DIR).join("services");
    let services: Vec<PathBuf> = std::fs::read_dir(&services_dir)
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    assert!(
        !services.is_empty(),
        "no service files of {prefix} in {}",
        services_dir.display()
    );
    for p in &services {
        assert_eq!(mode(p) & 0o077, 0, "{} is {:o}", p.display(), mode(p));
    }
    // SAFETY: kill(2) on our own child, not yet reaped.
    unsafe { libc::kill(plant.pid(), libc::SIGINT) };
    let (st, err) = plant.finish(Duration::from_secs(30));
    assert!(st.success(), "{err}");
    assert_owner_only_tree(&plant_out);
    assert!(plant_out.join("recording.mcap").is_file());

    // The launcher's files (config, survey copy, reports) and an export.
    let run = s.path("run");
    let out = run_surfvib(&[
        "run",
        "--lockstep",
        "--duration",
        "0.5",
        "--controller",
        "fixed",
        "--instance",
        &s.instance_n(1),
        "--out",
        run.to_str().unwrap(),
        "--survey",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/configs/surveys/3d-build-turn.csv"
        ),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = run.join("csv");
    let out = run_surfvib(&[
        "export",
        run.join("recording.mcap").to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(run.join("survey.csv").is_file() && csv.join("samples.csv").is_file());
    assert_owner_only_tree(&run);
}

// ---- load: 10 kHz ticks, a 50k-node string ----

/// A short real-time run under load: it completes, and the report counts
/// the ticks, the overruns and the real-time factor (whatever they are on
/// this machine; docs/reliability.md has measured ones).
fn load_run(name: &str, extra: &[&str]) -> (RunReport, PlantReport) {
    let s = Scratch::new(name);
    let dir = s.path("run");
    let mut args = vec![
        "run",
        "--real-time",
        "--controller",
        "fixed",
        "--instance",
        &s.instance,
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let r = run_report_ok(&args);
    (r, report(&dir.join("plant-report.json")))
}

fn assert_load_reported(r: &RunReport, plant: &PlantReport, ticks: u64) {
    assert_eq!(plant.ticks, ticks, "{plant:?}");
    // The run report's overruns and slipped_ticks are counts by type.
    assert_eq!(
        (r.overruns, r.slipped_ticks),
        (plant.overruns, plant.slipped_ticks)
    );
    assert!(plant.realtime_factor > 0.0);
    let computed = plant.latency_us.tick_compute.count;
    assert!(computed == ticks || computed == ticks + 1, "{plant:?}");
    // Every tick (0..=ticks) is in the recording, or counted as dropped.
    let recorded = plant.recorded.samples;
    let dropped = plant.dropped_records;
    assert!(recorded + dropped > ticks, "{plant:?}");
}

#[test]
fn ten_khz_ticks_run_and_report_their_overruns() {
    let (r, plant) = load_run(
        "10khz",
        &["--tick-ms", "0.1", "--dt", "5e-5", "--duration", "0.3"],
    );
    assert!((plant.tick_s - 1e-4).abs() < 1e-12, "{plant:?}");
    assert_load_reported(&r, &plant, 3000);
}

#[test]
fn a_50k_node_string_runs_and_reports_its_realtime_factor() {
    // 4200 m / 0.084 m = 50,000 segments.
    let (r, plant) = load_run("50k", &["--dx", "0.084", "--duration", "0.05"]);
    assert_load_reported(&r, &plant, 50);
}

// ---- the controller loop allocates nothing per sample ----

// (support.rs installs the counting allocator for the whole binary.)

/// Runs the controller loop in this thread against a fake plant thread
/// sending `samples` samples (the last one FLAG_FINAL); returns the
/// allocations made by the loop itself (not by opening the ports) and the
/// number of commands it sent.
fn loop_allocations(
    instance: &str,
    wait: surfvib_controller::ipc::Wait,
    samples: u64,
) -> (u64, u64) {
    use std::sync::atomic::AtomicBool;
    use surfvib_controller::ipc::{Ending, Hooks, Ports};
    use surfvib_controller::law::{by_name, LawArgs};
    use surfvib_controller::runner::Runner;
    use surfvib_shared::wire::{FLAG_FINAL, FLAG_WOB_VALID};

    struct Quiet;
    impl Hooks for Quiet {
        fn plant_restarted(&mut self, _: u64, _: u64) {}
    }

    let inst = Instance::new(instance).unwrap();
    let (up_tx, up_rx) = mpsc::channel();
    let (go_tx, go_rx) = mpsc::channel::<()>();
    let plant_inst = inst.clone();
    let plant = std::thread::spawn(move || {
        let node = plant_inst.node("plant").unwrap();
        let samples_svc = node
            .service_builder(&plant_inst.service_name(Service::Samples))
            .publish_subscribe::<PlantSample>()
            .open_or_create()
            .unwrap();
        let commands = node
            .service_builder(&plant_inst.service_name(Service::Commands))
            .publish_subscribe::<WireCommand>()
            .open_or_create()
            .unwrap();
        let events = node
            .service_builder(&plant_inst.service_name(Service::SampleEvents))
            .event()
            .open_or_create()
            .unwrap();
        // The controller opens the settings service too (the plant's last).
        let _settings = node
            .service_builder(&plant_inst.service_name(Service::Settings))
            .publish_subscribe::<surfvib_shared::wire::PlantSettings>()
            .history_size(1)
            .open_or_create()
            .unwrap();
        let publisher = samples_svc.publisher_builder().create().unwrap();
        let notifier = events.notifier_builder().create().unwrap();
        let command_sub = commands.subscriber_builder().create().unwrap();
        up_tx.send(()).unwrap();
        go_rx.recv().unwrap();
        let mut answered = 0;
        for tick in 0..=samples {
            let mut flags = FLAG_WOB_VALID;
            if tick == samples {
                flags |= FLAG_FINAL;
            }
            let s = PlantSample {
                protocol_version: PROTOCOL_VERSION,
                flags,
                tick,
                sim_time_s: tick as f64 * 1e-3,
                send_time_ns: surfvib_controller::ipc::monotonic_ns(),
                wob_n: 150e3,
                ..PlantSample::default()
            };
            publisher.send_copy(s).unwrap();
            notifier.notify().unwrap();
            while let Ok(Some(_)) = command_sub.receive() {
                answered += 1;
            }
            // As the plant does in lockstep: wait at each control boundary
            // (every 100 ms) for its answer, so a controller thread that
            // the machine descheduled for longer than a period loses no
            // boundary sample and the command count does not depend on
            // load. The deadline only guards against a hang.
            if tick % 100 == 0 && tick < samples {
                let want = tick / 100 + 1;
                let deadline = std::time::Instant::now() + Duration::from_secs(30);
                while answered < want {
                    assert!(
                        std::time::Instant::now() < deadline,
                        "no answer to boundary tick {tick} in 30 s"
                    );
                    match command_sub.receive() {
                        Ok(Some(_)) => answered += 1,
                        _ => std::thread::sleep(Duration::from_micros(50)),
                    }
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        answered
    });
    up_rx.recv().unwrap();
    let stop = AtomicBool::new(false);
    let mut ports = Ports::open(&inst, wait, Duration::from_secs(10), &stop).unwrap();
    ports.connect().unwrap();
    let law = by_name("adaptive", &LawArgs::default()).unwrap();
    let mut runner = Runner::new(law, 0.1);
    go_tx.send(()).unwrap();
    let before = surfvib_testkit::allocations();
    let ending = ports.run(&mut runner, wait, Duration::from_secs(5), &stop, &mut Quiet);
    let made = surfvib_testkit::allocations() - before;
    assert_eq!(ending, Ending::Final);
    drop(ports);
    let answered = plant.join().unwrap();
    assert!(answered > 0, "the fake plant received no command");
    (made, runner.counts().commands_sent)
}

#[test]
fn the_controller_loop_allocates_nothing_per_sample() {
    // What remains is iceoryx2's: Publisher::send_copy (any loan) allocates
    // one small Rc per sample sent (SampleMutUninit's shared state in 0.10),
    // so the loop makes one allocation per command and none per received
    // sample, in the law or in the bookkeeping; opening the WaitSet costs a
    // few, once. The WaitSet (`event`) also allocates on every wake-up,
    // which is why `listener` exists.
    use surfvib_controller::ipc::Wait;
    let s = Scratch::new("noalloc");
    for (wait, base) in [(Wait::Busy, 1), (Wait::Listener, 3)] {
        let mut per_run = Vec::new();
        for (k, samples) in [(0, 300), (1, 3000)] {
            let id = s.instance_n(base + k);
            let (made, commands) = loop_allocations(&id, wait, samples);
            assert_eq!(
                commands,
                samples / 100,
                "one command per 100 ms of sim time"
            );
            per_run.push(made - commands);
        }
        assert_eq!(
            per_run[0], per_run[1],
            "{wait:?}: allocations besides one per command grow with the samples ({per_run:?})"
        );
        assert!(per_run[1] <= 16, "{wait:?}: {per_run:?} set-up allocations");
    }
    let (made, commands) = loop_allocations(&s.instance_n(0), Wait::Event, 300);
    println!("event (WaitSet): {made} allocations for 300 samples and {commands} commands");
}

#[test]
fn the_controller_reports_a_restarted_plant_and_follows_it() {
    let s = Scratch::new("restart");
    let dir = s.path("ctl");
    let plant = |duration: &str| {
        let mut p = Watched::spawn(Command::new(sibling("surfvib-plant")).args([
            "--instance",
            &s.instance,
            "--duration",
            duration,
        ]));
        p.wait_for("surfvib-plant: ready", Duration::from_secs(30));
        p
    };
    let first = plant("120");
    let mut ctl = Watched::spawn(Command::new(sibling("surfvib-controller")).args([
        "--instance",
        &s.instance,
        "--law",
        "fixed",
        "--plant-timeout-s",
        "30",
        "--out",
        dir.to_str().unwrap(),
    ]));
    ctl.wait_for("surfvib-controller: ready", Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(800));
    let mut first = first;
    first.child.kill().unwrap();
    let _ = first.finish(Duration::from_secs(10));
    // A new plant under the same instance starts again at tick 0.
    let second = plant("1");
    let (st, err) = second.finish(Duration::from_secs(60));
    assert!(st.success(), "second plant: {err}");
    let (st, err) = ctl.finish(Duration::from_secs(30));
    assert!(st.success(), "{err}");
    assert!(err.contains("the plant restarted"), "{err}");
    let r: ControllerReport = report(&dir.join("controller-report.json"));
    assert_eq!(r.plant_restarts, 1);
    assert_eq!(r.ending, "final");
}

#[test]
fn the_plant_on_its_own_loads_the_survey_its_config_names() {
    // 08-3d-survey.toml names its survey (`well.survey`, relative to the
    // file): the plant started without the launcher reads it as the
    // launcher does, runs, and records it, so the run replays bit for bit.
    let s = Scratch::new("plant_survey");
    let out = s.path("plant");
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenarios/08-3d-survey.toml");
    let plant = Watched::spawn(Command::new(sibling("surfvib-plant")).args([
        "--instance",
        &s.instance,
        "--config",
        scenario.to_str().unwrap(),
        "--lockstep",
        "--duration",
        "0.2",
        "--wait-for-controller-s",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]));
    let (st, err) = plant.finish(Duration::from_secs(60));
    assert!(st.success(), "{err}");
    let rec = read_recording(&out.join("recording.mcap")).unwrap();
    assert!(rec.attachment("survey.csv").is_some(), "no survey attached");
    let v = run_ok(&[
        "replay",
        out.join("recording.mcap").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["identical"], true, "{v}");
}

#[test]
fn the_controller_takes_the_period_and_the_limits_from_the_plant() {
    let s = Scratch::new("settings");
    let rec_dir = s.path("plant");
    let ctl_dir = s.path("ctl");
    // A plant with a 50 ms control period and a 20 kN drive; the controller
    // is told neither, and its fixed law asks for 30 kN.
    let mut plant = Watched::spawn(Command::new(sibling("surfvib-plant")).args([
        "--instance",
        &s.instance,
        "--lockstep",
        "--duration",
        "5",
        "--control-period-ms",
        "50",
        "--max-amplitude-kn",
        "20",
        "--out",
        rec_dir.to_str().unwrap(),
    ]));
    plant.wait_for("surfvib-plant: ready", Duration::from_secs(30));
    // One that insists on another period is refused before it sends anything.
    let wrong = Command::new(sibling("surfvib-controller"))
        .args([
            "--instance",
            &s.instance,
            "--law",
            "fixed",
            "--period-ms",
            "100",
        ])
        .output()
        .unwrap();
    let err = failed_with(&wrong, 2);
    assert!(
        err.contains("--period-ms 100 does not match the plant's control period of 50 ms"),
        "{err}"
    );
    let ctl = Watched::spawn(Command::new(sibling("surfvib-controller")).args([
        "--instance",
        &s.instance,
        "--law",
        "fixed",
        "--amplitude-kn",
        "30",
        "--out",
        ctl_dir.to_str().unwrap(),
    ]));
    let (st, err) = ctl.finish(Duration::from_secs(60));
    assert!(st.success(), "{err}");
    let (st, perr) = plant.finish(Duration::from_secs(60));
    assert!(st.success(), "{perr}");
    assert!(err.contains("period 50 ms"), "{err}");
    let plant: PlantReport = report(&rec_dir.join("plant-report.json"));
    assert_eq!(plant.commands_rejected, 0, "{plant:#?}");
    assert_eq!(plant.lockstep_timeouts, 0, "{plant:#?}");
    // Every 50 ms from tick 0; the final sample (tick 5000) is not answered.
    assert_eq!(
        plant.commands_applied, 100,
        "0..5 s every 50 ms: {plant:#?}"
    );
    let c: ControllerReport = report(&ctl_dir.join("controller-report.json"));
    assert_eq!(c.period_ms, 50.0, "{c:#?}");
    assert_eq!(c.plant_settings.max_amplitude_kn, 20.0, "{c:#?}");
    let rec = read_recording(&rec_dir.join("recording.mcap")).unwrap();
    let answered: Vec<u64> = rec.commands().map(|c| c.answers_tick).collect();
    assert_eq!(answered, (0..100).map(|k| k * 50).collect::<Vec<_>>());
    assert!(
        rec.commands().all(|c| c.amplitude_n <= 20e3),
        "within the plant's 20 kN"
    );
    assert!(
        rec.commands().any(|c| c.amplitude_n == 20e3),
        "the law (5 kN/s) reached the cap within 5 s"
    );
}

#[test]
fn a_derated_vibrator_is_a_new_revision_of_the_published_settings() {
    use surfvib_shared::wire::PlantSettings;
    let s = Scratch::new("derate");
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    let scenario = s.path("derate.toml");
    std::fs::write(
        &scenario,
        format!(
            "[scenario]\nname = \"derate\"\nbase = {:?}\nmode = \"real_time\"\n\
             duration_s = 1.0\ncontroller = \"fixed\"\n\n\
             [[scenario.events]]\nat_s = 0.5\nkind = \"actuator_limits\"\nmax_amplitude_kn = 30.0\n",
            paper.to_str().unwrap()
        ),
    )
    .unwrap();
    let mut plant = Watched::spawn(Command::new(sibling("surfvib-plant")).args([
        "--instance",
        &s.instance,
        "--config",
        scenario.to_str().unwrap(),
        "--duration",
        "1",
        "--wait-for-controller-s",
        "60",
    ]));
    plant.wait_for("surfvib-plant: ready", Duration::from_secs(30));
    // Subscribe first, then make a command publisher: the plant starts its
    // clock for it, so the derating comes after the subscription.
    let inst = Instance::new(&s.instance).unwrap();
    let node = inst.node("test").unwrap();
    let settings = node
        .service_builder(&inst.service_name(Service::Settings))
        .publish_subscribe::<PlantSettings>()
        .open()
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let commands = node
        .service_builder(&inst.service_name(Service::Commands))
        .publish_subscribe::<WireCommand>()
        .open()
        .unwrap();
    let _publisher = commands.publisher_builder().create().unwrap();
    let mut got: Vec<PlantSettings> = Vec::new();
    let until = Instant::now() + Duration::from_secs(60);
    while plant.child.try_wait().unwrap().is_none() && Instant::now() < until {
        while let Ok(Some(x)) = settings.receive() {
            got.push(*x);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    while let Ok(Some(x)) = settings.receive() {
        got.push(*x);
    }
    let (st, err) = plant.finish(Duration::from_secs(30));
    assert!(st.success(), "{err}");
    let revisions: Vec<(u64, f64)> = got
        .iter()
        .map(|x| (x.revision, x.max_amplitude_n))
        .collect();
    assert_eq!(
        revisions,
        [(1, 50e3), (2, 30e3)],
        "the start, then the derating"
    );
    assert_eq!(
        got[1],
        PlantSettings {
            revision: 2,
            max_amplitude_n: 30e3,
            ..got[0]
        },
        "nothing else changed"
    );
    assert_eq!(got[0].control_period_ticks, 100);
    assert_eq!(got[0].ticks, 1000);
}

// ---- controller events (scenario timeline, applied by the launcher) ----

#[test]
fn a_lockstep_controller_crash_trips_the_watchdog_and_the_run_succeeds() {
    let s = Scratch::new("crash");
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenarios/09-controller-crash.toml");
    let r = run_report_ok(&[
        "run",
        scenario.to_str().unwrap(),
        "--lockstep",
        "--instance",
        &s.instance,
        "--out",
        s.path("run").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.mode, "lockstep");
    assert!(r.watchdog_trips >= 1, "{r:#?}");
    assert_eq!(r.controller_kills, 1, "{r:#?}");
    assert_eq!(r.controller_restarts, 0, "{r:#?}");
    // The launcher shortened the plant's wait for the dead controller.
    assert_eq!(r.lockstep_timeout_ms, Some(50.0), "{r:#?}");
    assert!(r.lockstep_timeouts > 0, "{r:#?}");
    assert_eq!(r.sim_time_s, 60.0, "{r:#?}");
}

#[test]
fn a_real_time_controller_kill_with_restart_resumes_the_commands() {
    let s = Scratch::new("rtrestart");
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    let file = s.path("kill.toml");
    std::fs::write(
        &file,
        format!(
            "[scenario]\nname = \"rt-kill\"\nbase = {:?}\nmode = \"real_time\"\nduration_s = 8.0\n\
             controller = \"adaptive\"\n\n[[scenario.events]]\nat_s = 3.0\nkind = \"controller_kill\"\n\
             restart_after_s = 2.0\n",
            paper.to_str().unwrap()
        ),
    )
    .unwrap();
    let r = run_report_ok(&[
        "run",
        file.to_str().unwrap(),
        "--instance",
        &s.instance,
        "--out",
        s.path("run").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.mode, "real-time");
    assert!(r.watchdog_trips >= 1, "{r:#?}");
    assert_eq!(r.controller_kills, 1, "{r:#?}");
    assert_eq!(r.controller_restarts, 1, "{r:#?}");
    assert!(r.lockstep_timeout_ms.is_none(), "{r:#?}");
    // The killed controller writes no report: the one read is the restarted
    // controller's, which sent commands the plant applied, on top of those
    // applied before the kill.
    let sent_after = r.commands_sent.unwrap();
    let applied = r.commands_applied;
    assert!(sent_after >= 5, "{r:#?}");
    assert!(applied > sent_after, "{r:#?}");
    assert_eq!(r.controller_ending.as_deref(), Some("final"), "{r:#?}");
    // The watchdog let go once commands came again (about 3.5..5.x s).
    assert!(r.watchdog_time_s < 4.0, "{r:#?}");
}

/// The report of a 4 s lockstep run of the fixed law into `s/name`, with
/// the baseline cache at `cache` (`off`: none) and `extra` arguments.
fn fixed_run(s: &Scratch, name: &str, cache: &str, extra: &[&str]) -> RunReport {
    let out = s.path(name);
    let mut args = vec![
        "run",
        "--lockstep",
        "--duration",
        "4",
        "--controller",
        "fixed",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let printed = cli_env(args, &[("SURFVIB_CACHE_DIR", cache)]).success();
    serde_json::from_str(&printed.stdout).expect("a run report")
}

/// In lockstep the plant sends only what a controller's queue (2 samples)
/// holds when a boundary's notify wakes it: the controller of a 4 s run
/// sees tick 0, then ticks k - 1 and k at each of the 39 later boundaries,
/// then 3999 and the final 4000 (81 samples, every other tick missed), and
/// the recording still holds every tick in order.
#[test]
fn a_lockstep_controller_sees_each_boundary_and_the_tick_before_and_every_tick_is_recorded() {
    let s = Scratch::new("lockstep-sent");
    let r = fixed_run(&s, "run", "off", &[]);
    let out = s.path("run");
    let ctl: ControllerReport = report(&out.join("controller-report.json"));
    assert_eq!(ctl.samples_seen, 1 + 2 * 39 + 2, "{ctl:?}");
    assert_eq!(ctl.samples_missed, 4001 - ctl.samples_seen, "{ctl:?}");
    assert_eq!(r.commands_applied, 40, "{r:#?}");
    let rec = read_recording(&out.join("recording.mcap")).unwrap();
    let ticks: Vec<u64> = rec.samples().map(|x| x.tick).collect();
    assert_eq!(ticks, (0..=4000).collect::<Vec<u64>>());
}

#[test]
fn a_repeat_run_reads_its_baseline_from_the_cache_to_the_bit() {
    let s = Scratch::new("baseline-cache");
    let cache = s.path("cache");
    let cache = cache.to_str().unwrap();
    let run = |name: &str, cache: &str, extra: &[&str]| fixed_run(&s, name, cache, extra);
    let cached = |r: &RunReport| r.timing.as_ref().expect("timing").baseline_cached;
    let first = run("first", cache, &[]);
    assert!(!cached(&first), "an empty cache has no baseline");
    let entries = std::fs::read_dir(cache)
        .expect("the cache directory")
        .count();
    assert_eq!(entries, 1, "one entry stored");
    let repeat = run("repeat", cache, &[]);
    assert!(cached(&repeat), "the repeat reads the first run's baseline");
    let off = run("off", "off", &[]);
    assert!(!cached(&off));
    let bits = |r: &RunReport| {
        let b = r.baseline.as_ref().expect("a baseline");
        [b.wob_mean_kn, b.wob_std_kn, b.rop_mean_m_per_h, b.rms_max_g].map(f64::to_bits)
    };
    assert_eq!(bits(&repeat), bits(&first));
    assert_eq!(bits(&off), bits(&first), "computed again: the same bits");
    assert_eq!(repeat.wob_gain_percent, first.wob_gain_percent);
    // Another vibration is the same baseline (it has none): read from the
    // cache, and the same bits as one computed for that run from scratch.
    let louder = run("louder", cache, &["--amplitude", "35"]);
    assert!(cached(&louder), "the amplitude is not the baseline's input");
    let louder_off = run("louder-off", "off", &["--amplitude", "35"]);
    assert!(!cached(&louder_off));
    assert_eq!(bits(&louder), bits(&louder_off));
    assert_eq!(std::fs::read_dir(cache).unwrap().count(), 1);
    // Another operating point is another key: computed, and stored beside.
    let other = run("other", cache, &["--nominal-wob", "50"]);
    assert!(!cached(&other));
    assert_ne!(bits(&other), bits(&first));
    assert_eq!(std::fs::read_dir(cache).unwrap().count(), 2);
}

#[test]
fn a_run_without_vibration_has_the_rms_max_of_its_baseline() {
    // The run's RMS max and its baseline's are the same quantity (whole
    // run, start-up included): a run that does not vibrate is its own
    // baseline, to the bit.
    let s = Scratch::new("still-run");
    let r = fixed_run(&s, "run", "off", &["--amplitude", "0"]);
    let b = r.baseline.as_ref().expect("a baseline");
    assert!(r.rms_max_g > 0.0, "{r:#?}");
    assert_eq!(r.rms_max_g.to_bits(), b.rms_max_g.to_bits(), "{r:#?}");
    // (The WOB means differ in their last digits: the plant averages each
    // tick, the baseline each solver step.)
}

#[test]
fn an_external_controller_started_first_is_the_runs_controller() {
    // A user (or `bench control --external`) starts the controller before
    // `surfvib run --controller external`: its node waiting on the
    // instance is not another run. A run with a built-in law still
    // refuses the instance (two controllers would command one plant).
    let s = Scratch::new("early-controller");
    let ctl = Watched::spawn(Command::new(sibling("surfvib-controller")).args([
        "--instance",
        &s.instance,
        "--law",
        "adaptive",
        "--wait",
        "event",
    ]));
    let instance = Instance::new(&s.instance).unwrap();
    let until = Instant::now() + Duration::from_secs(30);
    while instance.live_node_names().is_empty() {
        assert!(
            Instant::now() < until,
            "the controller's node never appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = s.path("run");
    let args = |law: &'static str| {
        vec![
            "run".to_string(),
            "--lockstep".into(),
            "--duration".into(),
            "2".into(),
            "--controller".into(),
            law.into(),
            "--instance".into(),
            s.instance.clone(),
            "--json".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    cli(args("fixed")).usage_error(&[
        "is in use by a run that is still going",
        "surfvib-controller",
    ]);
    let r: RunReport = serde_json::from_str(&cli(args("external")).success().stdout).unwrap();
    assert!(r.commands_applied > 0, "{r:#?}");
    let (status, err) = ctl.finish(Duration::from_secs(30));
    assert!(status.success(), "{err}");
}
