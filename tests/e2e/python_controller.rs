//! The Python controller (`controller/python/surfvib_controller.py`) against
//! the real plant over iceoryx2, and its payload layout against the Rust one.
//!
//! These tests need `python3` with the `iceoryx2` package (CI installs it with
//! `python3 -m pip install -r controller/python/requirements.txt`). They fail,
//! not skip, when it is missing. `SURFVIB_PYTHON` names another interpreter.
//!
//! The plant binary lives in the `surfvib-plant` crate, so Cargo gives this
//! package no `CARGO_BIN_EXE_surfvib-plant`; it is looked up next to
//! `CARGO_BIN_EXE_surfvib` (same profile directory). `cargo test --workspace`
//! builds it.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;
use surfvib_shared::report::PlantReport;
use surfvib_shared::wire::{self, GroundTruth, PlantSample, PROTOCOL_VERSION};

use crate::support::{fresh_dir, python, remove_unless_panicking, require_iceoryx2};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const CONTROLLER: &str = "controller/python/surfvib_controller.py";

/// Longest a whole end-to-end run may take (it takes well under a second
/// when nothing is wrong).
const RUN_TIMEOUT: Duration = Duration::from_secs(120);

/// The plant binary, next to the `surfvib` binary of this test's profile.
fn plant_binary() -> PathBuf {
    let dir = Path::new(env!("CARGO_BIN_EXE_surfvib"))
        .parent()
        .expect("the surfvib binary has a directory");
    let plant = dir.join(format!("surfvib-plant{}", std::env::consts::EXE_SUFFIX));
    assert!(
        plant.is_file(),
        "{} does not exist: build it with `cargo build --release -p surfvib-plant` \
         (`cargo test --workspace --release` builds it too)",
        plant.display()
    );
    plant
}

/// A scratch directory for one test, removed when the test passes.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Scratch {
        Scratch(fresh_dir(&format!("test-{test}")))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        remove_unless_panicking(&self.0);
    }
}

/// A child process whose stderr is read line by line on a thread (so it can
/// never block on a full pipe), killed if the test gives up on it.
struct Proc {
    name: &'static str,
    child: Child,
    lines: mpsc::Receiver<String>,
    stderr: Vec<String>,
    stdout: Option<std::thread::JoinHandle<String>>,
}

impl Proc {
    fn spawn(name: &'static str, mut cmd: Command) -> Proc {
        let mut child = cmd
            .current_dir(ROOT)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name} ({cmd:?}): {e}"));
        let (tx, lines) = mpsc::channel();
        let err = child.stderr.take().expect("piped stderr");
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut out = child.stdout.take().expect("piped stdout");
        let stdout = Some(std::thread::spawn(move || {
            let mut s = String::new();
            let _ = out.read_to_string(&mut s);
            s
        }));
        Proc {
            name,
            child,
            lines,
            stderr: Vec::new(),
            stdout,
        }
    }

    /// Waits for a stderr line containing `needle`; false on time-out or EOF.
    fn wait_for_line(&mut self, needle: &str, timeout: Duration) -> bool {
        let until = Instant::now() + timeout;
        while let Some(left) = until.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    let hit = line.contains(needle);
                    self.stderr.push(line);
                    if hit {
                        return true;
                    }
                }
                Err(_) => return false,
            }
        }
        false
    }

    /// Waits for the exit until `until`; kills the process past it (None).
    fn wait_until(&mut self, until: Instant) -> Option<ExitStatus> {
        loop {
            if let Some(status) = self.child.try_wait().expect("wait for a child") {
                return Some(status);
            }
            if Instant::now() >= until {
                let _ = self.child.kill();
                let _ = self.child.wait();
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Everything it printed, for assertion messages (after it exited).
    fn output(&mut self) -> String {
        // The reader thread ends at EOF, once the process has exited.
        while let Ok(line) = self.lines.recv_timeout(Duration::from_secs(2)) {
            self.stderr.push(line);
        }
        let stdout = self
            .stdout
            .take()
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        format!(
            "--- {} stdout ---\n{stdout}\n--- {} stderr ---\n{}",
            self.name,
            self.name,
            self.stderr.join("\n")
        )
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        // A panicking test must not leave a plant or a controller behind.
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// An instance id no other run on this machine uses.
fn unique_instance(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("{tag}{}x{nanos:x}", std::process::id())
}

/// iceoryx2 keeps one tiny `*global_mgmt` file per prefix in /dev/shm after
/// the last node of that prefix is gone; removes this test instance's.
fn remove_prefix_leftovers(instance: &str) {
    let prefix = format!("surfvib_{instance}_");
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for entry in dir.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with(&prefix) && name.ends_with("global_mgmt") {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

#[test]
fn python_controller_drives_the_plant_in_lockstep() {
    require_iceoryx2();
    let plant_bin = plant_binary();
    let scratch = Scratch::new("python-controller");
    let out_dir = scratch.0.join("out");
    let instance = unique_instance("py");

    let mut plant_cmd = Command::new(&plant_bin);
    plant_cmd
        .args(["--instance", &instance, "--lockstep", "--duration", "5"])
        // Not the default (100 ms): the controller is given no period and
        // must take the plant's from its published settings.
        .args(["--control-period-ms", "50"])
        // A loaded CI machine must not turn a slow Python answer into a
        // missed boundary: the default is 1000 ms.
        .args(["--lockstep-timeout-ms", "5000"])
        .arg("--out")
        .arg(&out_dir);
    let mut plant = Proc::spawn("surfvib-plant", plant_cmd);
    let until = Instant::now() + RUN_TIMEOUT;
    if !plant.wait_for_line("surfvib-plant: ready", Duration::from_secs(60)) {
        let status = plant.wait_until(Instant::now());
        panic!(
            "the plant never printed `surfvib-plant: ready` (exit: {status:?})\n{}",
            plant.output()
        );
    }

    let mut ctl_cmd = Command::new(python());
    ctl_cmd.args([CONTROLLER, "--instance", &instance]);
    let mut controller = Proc::spawn("controller", ctl_cmd);
    let ctl_status = controller.wait_until(until);
    // A failed controller leaves the plant waiting at every boundary: do not
    // sit through all its lockstep time-outs.
    let plant_until = match ctl_status.and_then(|s| s.code()) {
        Some(0) => until,
        _ => Instant::now() + Duration::from_secs(2),
    };
    let plant_status = plant.wait_until(plant_until);
    let outputs = format!("{}\n{}", plant.output(), controller.output());
    if ctl_status.is_some() && plant_status.is_some() {
        remove_prefix_leftovers(&instance);
    }

    assert!(
        ctl_status.is_some() && plant_status.is_some(),
        "timed out after {RUN_TIMEOUT:?} (controller {ctl_status:?}, plant {plant_status:?})\n{outputs}"
    );
    assert_eq!(
        ctl_status.and_then(|s| s.code()),
        Some(0),
        "the Python controller failed\n{outputs}"
    );
    assert_eq!(
        plant_status.and_then(|s| s.code()),
        Some(0),
        "the plant failed\n{outputs}"
    );
    assert!(
        outputs.contains("the plant's control period is 50 ms (50 ticks of 1 ms)"),
        "the controller took the plant's period\n{outputs}"
    );
    assert!(
        outputs.contains("final sample at tick 5000"),
        "the controller saw the final sample\n{outputs}"
    );

    let report_path = out_dir.join("plant-report.json");
    let text = std::fs::read_to_string(&report_path)
        .unwrap_or_else(|e| panic!("read {}: {e}\n{outputs}", report_path.display()));
    let report: PlantReport = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("plant-report.json is not a plant report ({e})\n{text}"));
    assert_eq!(report.mode, "lockstep", "{text}");
    assert!(
        report.commands_applied >= 99,
        "5 s at the plant's 50 ms control period: the controller answers (nearly) every boundary\n{text}\n{outputs}"
    );
    assert_eq!(report.commands_rejected, 0, "{text}\n{outputs}");
    assert_eq!(
        report.lockstep_timeouts, 0,
        "the periods agree\n{text}\n{outputs}"
    );
    assert_eq!(report.commands_wrong_version, 0, "{text}");
    assert_eq!(report.commands_stale, 0, "every seq is new\n{text}");
}

/// Rust side of one payload: type name, size, alignment, and per field
/// (name, offset, size) from the compiler.
struct RustLayout {
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<(&'static str, usize, usize)>,
}

macro_rules! rust_layout {
    ($t:ty, $type_name:literal; $($f:ident),+ $(,)?) => {{
        let v = <$t>::default();
        RustLayout {
            type_name: $type_name,
            size: std::mem::size_of::<$t>(),
            align: std::mem::align_of::<$t>(),
            fields: vec![$((
                stringify!($f),
                std::mem::offset_of!($t, $f),
                std::mem::size_of_val(&v.$f),
            )),+],
        }
    }};
}

#[test]
fn python_payload_layout_is_the_rust_layout() {
    // `--print-layout` needs no iceoryx2: this is plain ctypes.
    let out = Command::new(python())
        .args([CONTROLLER, "--print-layout"])
        .current_dir(ROOT)
        .output()
        .unwrap_or_else(|e| panic!("start `{}` ({e})", python()));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "--print-layout failed\n{stderr}");
    let py: Value = serde_json::from_slice(&out.stdout).expect("--print-layout prints JSON");

    assert_eq!(py["protocol_version"], u64::from(PROTOCOL_VERSION));
    let flags = &py["flags"];
    for (name, bit) in [
        ("FLAG_WATCHDOG", wire::FLAG_WATCHDOG),
        ("FLAG_WOB_VALID", wire::FLAG_WOB_VALID),
        ("FLAG_DOWNHOLE_RMS_VALID", wire::FLAG_DOWNHOLE_RMS_VALID),
        ("FLAG_LOCKSTEP", wire::FLAG_LOCKSTEP),
        ("FLAG_FINAL", wire::FLAG_FINAL),
        ("FLAG_SATURATING", wire::FLAG_SATURATING),
        ("FLAG_ENVELOPE", wire::FLAG_ENVELOPE),
    ] {
        assert_eq!(flags[name], u64::from(bit), "{name}");
    }
    let limits = &py["limits"];
    for (name, bit) in [
        ("LIMIT_STROKE", wire::LIMIT_STROKE),
        ("LIMIT_SPEED", wire::LIMIT_SPEED),
        ("LIMIT_FORCE", wire::LIMIT_FORCE),
        ("LIMIT_POWER", wire::LIMIT_POWER),
        ("LIMIT_OVERRUN", wire::LIMIT_OVERRUN),
    ] {
        assert_eq!(limits[name], u64::from(bit), "{name}");
    }
    let modes = &py["telemetry_modes"];
    for (name, mode) in [
        ("TELEMETRY_IDEAL", wire::TELEMETRY_IDEAL),
        ("TELEMETRY_WIRED", wire::TELEMETRY_WIRED),
        ("TELEMETRY_MUD_PULSE", wire::TELEMETRY_MUD_PULSE),
    ] {
        assert_eq!(modes[name], u64::from(mode), "{name}");
    }

    // Every field of each payload, in declaration order. A field added on
    // the Rust side without being listed here changes the size and fails.
    let rust = [
        rust_layout!(PlantSample, "surfvib_PlantSample_v2";
            protocol_version, flags, tick, sim_time_s, send_time_ns, hook_load_n,
            surface_accel_m_s2, surface_rms_m_s2, wob_n, wob_age_s, downhole_rms_m_s2,
            downhole_rms_age_s, applied_amplitude_n, applied_frequency_hz,
            applied_phase_rad, last_command_seq, rejected_commands, stroke_used_m,
            stroke_peak_m, vibrator_limits, reserved, envelope_stroke_m,
            envelope_max_speed_m_s, envelope_max_force_n, envelope_max_power_w,
            top_impedance_n_s_m),
        rust_layout!(wire::Command, "surfvib_Command_v1";
            protocol_version, enable, seq, answers_tick, amplitude_n, frequency_hz,
            send_time_ns, sample_send_time_ns),
        rust_layout!(GroundTruth, "surfvib_GroundTruth_v1";
            protocol_version, grade, tick, sim_time_s, wob_n, rop_m_s, bit_depth_m,
            rms_max_m_s2, rms_max_md_m, section_rms_max_m_s2),
        rust_layout!(wire::PlantSettings, "surfvib_PlantSettings_v1";
            protocol_version, flags, revision, tick_s, control_period_s,
            control_period_ticks, ticks, duration_s, watchdog_s, lockstep_timeout_s,
            lockstep_give_up, max_amplitude_n, min_frequency_hz, max_frequency_hz,
            amplitude_rate_n_per_s, frequency_rate_hz_per_s, idle_frequency_hz,
            telemetry_mode, reserved, telemetry_refresh_s, telemetry_latency_s,
            telemetry_stale_after_s, wob_average_s, rms_window_s, gravity_m_s2,
            envelope_stroke_m, envelope_max_speed_m_s, envelope_max_force_n,
            envelope_max_power_w, top_impedance_n_s_m),
    ];
    let payloads = py["payloads"].as_array().expect("payloads");
    assert_eq!(payloads.len(), rust.len());
    for (r, p) in rust.iter().zip(payloads) {
        let name = r.type_name;
        assert_eq!(p["type_name"], name);
        assert_eq!(p["size"], r.size as u64, "{name}: size");
        assert_eq!(p["align"], r.align as u64, "{name}: alignment");
        let listed: usize = r.fields.iter().map(|f| f.2).sum();
        assert_eq!(listed, r.size, "{name}: the field list here misses a field");
        let py_fields: Vec<(String, u64, u64)> = p["fields"]
            .as_array()
            .expect("fields")
            .iter()
            .map(|f| {
                (
                    f["name"].as_str().expect("name").to_string(),
                    f["offset"].as_u64().expect("offset"),
                    f["size"].as_u64().expect("size"),
                )
            })
            .collect();
        let rust_fields: Vec<(String, u64, u64)> = r
            .fields
            .iter()
            .map(|&(n, o, s)| (n.to_string(), o as u64, s as u64))
            .collect();
        assert_eq!(
            py_fields, rust_fields,
            "{name}: fields (name, offset, size)"
        );
    }
}

#[test]
fn python_contract_tests_pass() {
    require_iceoryx2();
    let out = Command::new(python())
        .arg("controller/python/test_contract.py")
        .current_dir(ROOT)
        .output()
        .unwrap_or_else(|e| panic!("start `{}` ({e})", python()));
    assert!(
        out.status.success(),
        "controller/python/test_contract.py failed\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
