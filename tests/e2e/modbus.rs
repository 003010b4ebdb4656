//! The Modbus TCP device (`surfvib run --controller modbus`) with a real
//! third-party PLC stand-in: `examples/modbus_plc.py` on pymodbus, over a
//! real socket, against the real plant and controller processes in real
//! time. The tests fail, not skip, without pymodbus (CI installs it:
//! `python3 -m pip install pymodbus`).

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use surfvib_shared::report::controller::ModbusReport;
use surfvib_shared::report::RunReport;

use crate::support::{cli, python, report, surfvib, Scratch, Watched, ROOT};

const PLC: &str = "examples/modbus_plc.py";

/// Fails with the install hint unless `import pymodbus` works.
fn require_pymodbus() {
    let out = Command::new(python())
        .args(["-c", "import pymodbus"])
        .output()
        .expect("start python3");
    assert!(
        out.status.success(),
        "the Modbus tests need pymodbus: `python3 -m pip install pymodbus`\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Starts `surfvib run --controller modbus` on a port the OS chooses, in
/// real time, and returns it with the port it listens on (from its log).
fn start_run(scratch: &Scratch, out: &Path, extra: &[&str]) -> (Watched, u16) {
    require_pymodbus();
    let mut cmd = Command::new(surfvib());
    cmd.current_dir(ROOT)
        .args(["run", "--controller", "modbus"])
        .args(["--modbus-listen", "127.0.0.1:0", "--real-time"])
        .args(["--instance", &scratch.instance, "--out"])
        .arg(out)
        .args(extra);
    let mut run = Watched::spawn(&mut cmd);
    let port = run.wait_for_port("modbus: listening on 127.0.0.1:", Duration::from_secs(60));
    (run, port)
}

/// Runs the example PLC against `port`; its stdout.
fn plc(port: u16, args: &[&str]) -> String {
    let out = Command::new(python())
        .current_dir(ROOT)
        .arg(PLC)
        .args(["--port", &port.to_string()])
        .args(args)
        .output()
        .expect("start the example PLC");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{PLC} failed ({})\n--- stdout ---\n{stdout}\n--- stderr ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// Waits for the run to end and returns its report with the log.
fn finish(run: Watched, out: &Path, within: Duration) -> (RunReport, ModbusReport, String) {
    let (status, log) = run.finish(within);
    assert!(status.success(), "surfvib run failed ({status})\n{log}");
    let r: RunReport = report(&out.join("run-report.json"));
    let m = r
        .modbus
        .clone()
        .unwrap_or_else(|| panic!("the run report has no modbus section\n{log}"));
    (r, m, log)
}

#[test]
fn a_pymodbus_plc_closes_the_loop_for_20_s_in_real_time() {
    let scratch = Scratch::new("modbus-loop");
    let out = scratch.path("run");
    let (run, port) = start_run(&scratch, &out, &["--duration", "20"]);
    let printed = plc(port, &["--period", "0.05"]);
    let (r, m, log) = finish(run, &out, Duration::from_secs(90));
    let all = format!("{r:#?}\n--- PLC ---\n{printed}\n--- log ---\n{log}");
    assert_eq!(r.controller, "modbus", "{all}");
    assert_eq!(r.mode, "real-time", "{all}");
    // The PLC's setpoints reached the vibrator, and nothing was refused.
    assert!(m.setpoint_writes >= 10, "{all}");
    assert!(m.heartbeats >= 100, "{all}");
    assert_eq!(
        (
            m.rejected_values,
            m.rejected_addresses,
            m.rejected_functions,
            m.rejected_busy
        ),
        (0, 0, 0, 0),
        "{all}"
    );
    assert!(r.commands_applied >= 150, "{all}");
    assert_eq!(r.commands_rejected, 0, "{all}");
    assert_eq!(m.heartbeat_losses, 0, "{all}");
    assert_eq!(r.watchdog_trips, 0, "{all}");
    // Every accepted write was carried by a command and seen applied.
    let applied = m.write_to_applied_us.count;
    assert!(applied >= m.setpoint_writes.saturating_sub(2), "{all}");
    assert!(m.write_to_command_us.p50.is_some(), "{all}");
    // The PLC's hill climb vibrates the string: more WOB than without.
    let gain = r.wob_gain_percent.expect("a WOB gain against the baseline");
    assert!(gain > 5.0, "WOB gain {gain} %\n{all}");
    let text = std::fs::read_to_string(out.join("run-report.txt")).unwrap();
    assert!(text.contains("modbus 127.0.0.1:"), "{text}");
    assert!(text.contains("write -> applied p50"), "{text}");
}

#[test]
fn garbage_writes_get_modbus_exceptions_and_are_counted() {
    let scratch = Scratch::new("modbus-garbage");
    let out = scratch.path("run");
    let (run, port) = start_run(&scratch, &out, &["--duration", "6"]);
    let printed = plc(port, &["--garbage"]);
    let (r, m, log) = finish(run, &out, Duration::from_secs(60));
    let all = format!("{r:#?}\n--- PLC ---\n{printed}\n--- log ---\n{log}");
    // Each refusal with its standard exception code.
    for (what, code) in [
        ("nan amplitude", 3),
        ("amplitude 1000 kN", 3),
        ("frequency 0 Hz", 3),
        ("enable 7", 3),
        ("half a float", 2),
        ("unknown address", 2),
        ("read past the end", 2),
        ("a coil", 1),
        ("second client write", 6),
    ] {
        assert!(
            printed.contains(&format!("{what}: exception {code}\n")),
            "{what} should get exception {code}\n{all}"
        );
    }
    assert!(printed.contains("second client read: ok"), "{all}");
    assert_eq!(m.rejected_values, 4, "{all}");
    assert_eq!(m.rejected_addresses, 3, "{all}");
    assert_eq!(m.rejected_functions, 1, "{all}");
    assert_eq!(m.rejected_busy, 1, "{all}");
    // Nothing refused reached the plant: no setpoint was taken at all.
    assert_eq!(m.setpoint_writes, 0, "{all}");
    assert_eq!(r.commands_rejected, 0, "{all}");
    // No vibration: the run is its own no-vibration baseline.
    let gain = r.wob_gain_percent.expect("a WOB gain");
    assert!(gain.abs() < 1e-3, "no vibration expected\n{all}");
    assert_eq!(r.max_grade, Some(0), "{all}");
}

#[test]
fn a_plc_that_stops_its_heartbeat_trips_the_watchdog() {
    let scratch = Scratch::new("modbus-heartbeat");
    let out = scratch.path("run");
    let (run, port) = start_run(
        &scratch,
        &out,
        &["--duration", "8", "--modbus-heartbeat-timeout-s", "0.5"],
    );
    let printed = plc(port, &["--stop-heartbeat-after", "3"]);
    let (r, m, log) = finish(run, &out, Duration::from_secs(60));
    let all = format!("{r:#?}\n--- PLC ---\n{printed}\n--- log ---\n{log}");
    assert_eq!(m.heartbeat_losses, 1, "{all}");
    assert!(m.steps_heartbeat_stale >= 10, "{all}");
    assert!(r.watchdog_trips >= 1, "{all}");
    assert!(r.controller_outages >= 1, "{all}");
}

#[test]
fn modbus_flags_are_checked_before_anything_starts() {
    let scratch = Scratch::new("modbus-flags");
    let out = scratch.path("x");
    let out = out.to_str().unwrap();
    cli(["run", "--controller", "modbus", "--out", out])
        .usage_error(&["--controller modbus needs --modbus-listen"]);
    cli(["run", "--modbus-listen", "127.0.0.1:0", "--out", out])
        .usage_error(&["--modbus-listen is for --controller modbus"]);
    // A modbus run listening on `listen`, with `extra` flags.
    let modbus = |listen: &str, extra: &[&str]| {
        let mut a = vec!["run", "--controller", "modbus", "--modbus-listen", listen];
        a.extend_from_slice(extra);
        a.extend(["--out", out]);
        cli(a)
    };
    modbus("127.0.0.1:0", &["--lockstep"]).usage_error(&["real time only"]);
    modbus("127.0.0.1:0", &["--modbus-heartbeat-timeout-s", "nan"])
        .usage_error(&["--modbus-heartbeat-timeout-s"]);
    // A port another program holds.
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = held.local_addr().unwrap().to_string();
    modbus(&addr, &[]).usage_error(&[&format!("--modbus-listen {addr}"), "cannot listen"]);
    assert!(!Path::new(out).exists(), "a refused run wrote {out}");
    // The map the docs show.
    let map = cli(["modbus-map"]).success().stdout;
    assert!(map.contains("| 0-1 | `sim_time` | float32 | s |"), "{map}");
    let little = cli(["modbus-map", "--word-order", "little"])
        .success()
        .stdout;
    assert!(little.contains("low word first"), "{little}");
}
