//! The live view (`surfvib run --live`): real runs served over the
//! Foxglove WebSocket protocol to `examples/live_probe.py`, a headless
//! viewer on the `websockets` package (CI installs it), compared with the
//! run's own recording. The tests fail, not skip, without it.

use std::collections::HashMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::Value;
use surfvib_plant::recording::read_recording;
use surfvib_plant::rt::recorder::Record;
use surfvib_shared::report::RunReport;
use surfvib_shared::wire::{Command as WireCommand, PlantSample};

use crate::support::{cli, python, report, surfvib, Scratch, Watched, ROOT};

const PROBE: &str = "examples/live_probe.py";

/// Starts `surfvib run --live 127.0.0.1:0 ...`; the run and the port its
/// plant serves on (from the log line that says so).
fn start_run(scratch: &Scratch, out: &Path, extra: &[&str]) -> (Watched, u16) {
    let mut cmd = Command::new(surfvib());
    cmd.current_dir(ROOT)
        .args(["run", "--live", "127.0.0.1:0"])
        .args(["--instance", &scratch.instance, "--out"])
        .arg(out)
        .args(extra);
    let mut run = Watched::spawn(&mut cmd);
    let port = run.wait_for_port("live: ws://127.0.0.1:", Duration::from_secs(60));
    (run, port)
}

/// A viewer on `port` (it ends when the run closes the connection).
fn viewer(port: u16, args: &[&str]) -> Child {
    Command::new(python())
        .current_dir(ROOT)
        .arg(PROBE)
        .args(["--port", &port.to_string(), "--seconds", "120"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the live probe")
}

/// The viewer's JSON lines (asserting it succeeded).
fn lines(v: Child) -> Vec<Value> {
    let out = v.wait_with_output().expect("the probe ends");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{PROBE} failed ({}): {}\n{stdout}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect()
}

fn finish(run: Watched, out: &Path) -> (RunReport, String) {
    let (status, log) = run.finish(Duration::from_secs(120));
    assert!(status.success(), "surfvib run failed ({status})\n{log}");
    (report(&out.join("run-report.json")), log)
}

/// The received messages of `topic`.
fn of<'a>(got: &'a [Value], topic: &str) -> Vec<&'a Value> {
    got.iter().filter(|v| v["topic"] == topic).collect()
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v}"))
}

fn u(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("no integer {key} in {v}"))
}

#[test]
fn a_viewer_gets_the_recordings_channels_and_values_live() {
    let scratch = Scratch::new("live-view");
    let out = scratch.path("run");
    let (run, port) = start_run(&scratch, &out, &["--real-time", "--duration", "6"]);
    let got = lines(viewer(port, &[]));
    let (r, log) = finish(run, &out);
    let all = || format!("{r:#?}\n--- log ---\n{log}");
    assert_eq!(r.dropped_records, 0, "{}", all());
    // The recording's four channels, JSON with JSON Schemas.
    let advertised: Vec<&str> = got
        .iter()
        .filter_map(|v| v["advertised"].as_str())
        .collect();
    for topic in [
        "/plant/sample",
        "/controller/command",
        "/plant/ground_truth",
        "/events",
    ] {
        assert!(
            advertised.contains(&topic),
            "{topic} not advertised: {got:?}"
        );
    }
    assert!(got
        .iter()
        .filter(|v| v["advertised"].is_string())
        .all(|v| v["encoding"] == "json" && v["schemaEncoding"] == "jsonschema"));
    // Every sample shown is the recorded one of its tick, field for field,
    // at the recording's log time (simulated time, ns).
    let rec = read_recording(&out.join("recording.mcap")).expect("the recording");
    let mut samples: HashMap<u64, PlantSample> = HashMap::new();
    let mut commands: HashMap<u64, WireCommand> = HashMap::new();
    for m in &rec.messages {
        match m.record {
            Record::Sample(s) => {
                samples.insert(s.tick, s);
            }
            Record::Command(c) => {
                commands.insert(c.seq, c);
            }
            _ => {}
        }
    }
    let live = of(&got, "/plant/sample");
    assert!(live.len() >= 50, "{} samples seen\n{}", live.len(), all());
    // Decimated: at most 50 a second of the 1000 a second recorded.
    assert!(
        live.len() * 5 < samples.len(),
        "{} of {} samples sent: not decimated",
        live.len(),
        samples.len()
    );
    for v in &live {
        let m = &v["message"];
        let s = samples
            .get(&u(m, "tick"))
            .unwrap_or_else(|| panic!("sample {m} not in the recording"));
        assert_eq!(
            u(v, "log_time_ns"),
            (s.sim_time_s * 1e9).round() as u64,
            "{v}"
        );
        for (key, want) in [
            ("sim_time_s", s.sim_time_s),
            ("hook_load_n", s.hook_load_n),
            ("surface_accel_m_s2", s.surface_accel_m_s2),
            ("surface_rms_m_s2", s.surface_rms_m_s2),
            ("wob_n", s.wob_n),
            ("applied_amplitude_n", s.applied_amplitude_n),
            ("applied_frequency_hz", s.applied_frequency_hz),
        ] {
            assert_eq!(f(m, key).to_bits(), want.to_bits(), "{key} of {m}");
        }
        assert_eq!(u(m, "flags"), u64::from(s.flags), "{m}");
        assert_eq!(u(m, "send_time_ns"), s.send_time_ns, "{m}");
    }
    // Commands are all sent (10 a second), each the recorded one.
    let live_commands = of(&got, "/controller/command");
    assert!(
        live_commands.len() >= 20,
        "{} commands",
        live_commands.len()
    );
    for v in live_commands {
        let m = &v["message"];
        let c = commands
            .get(&u(m, "seq"))
            .unwrap_or_else(|| panic!("command {m} not in the recording"));
        assert_eq!(f(m, "amplitude_n").to_bits(), c.amplitude_n.to_bits());
        assert_eq!(f(m, "frequency_hz").to_bits(), c.frequency_hz.to_bits());
    }
    assert!(!of(&got, "/plant/ground_truth").is_empty());
}

#[test]
fn a_viewer_that_stops_reading_costs_the_run_nothing() {
    let scratch = Scratch::new("live-stall");
    let out = scratch.path("run");
    // Lockstep, every sample offered: the fastest stream there is. A
    // stalled viewer's queue overflows at once; if the server waited for
    // it, the recorder and then the tick (which waits for the recorder in
    // lockstep) would stall with it and the run would time out.
    let (run, port) = start_run(
        &scratch,
        &out,
        &["--lockstep", "--duration", "600", "--live-rate-hz", "0"],
    );
    let stalled = viewer(port, &["--stall", "10", "--topics", "/plant/sample"]);
    let reading = viewer(port, &["--topics", "/plant/sample"]);
    let (r, log) = finish(run, &out);
    let all = || format!("{r:#?}\n--- log ---\n{log}");
    assert_eq!(r.dropped_records, 0, "{}", all());
    assert_eq!(r.lockstep_timeouts, 0, "{}", all());
    assert_eq!(r.ticks, 600_000, "{}", all());
    // The viewer that read saw the run go on after the other one stalled.
    let got = lines(reading);
    let ticks: Vec<u64> = of(&got, "/plant/sample")
        .iter()
        .map(|v| u(&v["message"], "tick"))
        .collect();
    assert!(
        !ticks.is_empty(),
        "the reading viewer got nothing\n{}",
        all()
    );
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "in order");
    let stalled = lines(stalled);
    assert!(
        stalled.iter().any(|v| v["advertised"] == "/plant/sample"),
        "{stalled:?}"
    );
}

#[test]
fn live_flags_are_checked_before_anything_starts() {
    let scratch = Scratch::new("live-flags");
    let out = scratch.path("x");
    let out = out.to_str().unwrap();
    cli(["run", "--live-rate-hz", "5", "--out", out])
        .usage_error(&["--live-rate-hz is for --live"]);
    cli([
        "run",
        "--live",
        "127.0.0.1:0",
        "--live-rate-hz",
        "-1",
        "--out",
        out,
    ])
    .usage_error(&["--live-rate-hz -1"]);
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = held.local_addr().unwrap().to_string();
    cli(["run", "--live", &addr, "--out", out])
        .usage_error(&[&format!("--live {addr}"), "cannot listen"]);
    assert!(!Path::new(out).exists(), "a refused run wrote {out}");
}

#[test]
fn the_dashboard_page_plots_the_run_in_headless_chromium() {
    let scratch = Scratch::new("live-dashboard");
    let out = scratch.path("run");
    let (run, port) = start_run(&scratch, &out, &["--real-time", "--duration", "10"]);
    let shot = scratch.path("dashboard.png");
    let page = Command::new(python())
        .current_dir(ROOT)
        .arg("scripts/dashboard_check.py")
        .args(["--url", &format!("http://127.0.0.1:{port}/"), "--out"])
        .arg(&shot)
        .output()
        .expect("start the dashboard check");
    let printed = String::from_utf8_lossy(&page.stdout).into_owned();
    let (r, log) = finish(run, &out);
    assert!(
        page.status.success(),
        "the dashboard check failed (it needs chromium: apt-get install chromium): {}\n{printed}\n{log}",
        String::from_utf8_lossy(&page.stderr)
    );
    assert_eq!(r.dropped_records, 0);
    let v: Value = serde_json::from_str(&printed).expect("the check's JSON");
    let (a, b) = (&v["first"]["state"], &v["second"]["state"]);
    assert_eq!(a["connected"], true, "{v}");
    assert_eq!(a["channels"].as_array().map(Vec::len), Some(4), "{v}");
    // The plots move with the run: more samples, later simulated time.
    assert!(u(a, "samples") > 0, "{v}");
    assert!(u(b, "samples") > u(a, "samples"), "{v}");
    assert!(f(b, "last_sim_time_s") > f(a, "last_sim_time_s"), "{v}");
    // The page's last hook-load point is the recorded sample's, in kN. The
    // page's time is the message's log time (ns) / 1e9, which need not be
    // the sample's own `sim_time_s` to the bit (4.879 against
    // 4.8790000000000004), so the sample is the one within a nanosecond.
    let last = &v["second"]["last"]["hook"]["last"];
    let (t, kn) = (last[0].as_f64().unwrap(), last[1].as_f64().unwrap());
    let rec = read_recording(&out.join("recording.mcap")).expect("the recording");
    let s = rec
        .messages
        .iter()
        .find_map(|m| match m.record {
            Record::Sample(s) if (s.sim_time_s - t).abs() <= 1e-9 => Some(s),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no recorded sample at {t} s"));
    assert!(
        (kn * 1e3 - s.hook_load_n).abs() <= 1e-9 * s.hook_load_n.abs(),
        "page {kn} kN, recorded {} N",
        s.hook_load_n
    );
    let png = std::fs::read(&shot).expect("the screenshot");
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 10_000,
        "{} bytes",
        png.len()
    );
}
