//! The FMU (`surfvib fmu`) in a third-party importer, FMPy: it validates,
//! it runs the same WOB series as `surfvib simulate`, it refuses bad steps
//! and inputs with fmi3Error and a logged reason (never a crash), and the
//! closed-loop example in examples/ runs against it.
//!
//! The FMU library is built here, on its own (`cargo build --release -p
//! surfvib-fmu --target-dir target/fmu`), so the test never packs a stale
//! library and never one that cargo's feature unification with the
//! workspace linked iceoryx2 into.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use crate::support::{self, cli, python, Scratch, ROOT};

/// The FMU library, built once per test process.
fn library() -> &'static Path {
    static LIB: OnceLock<PathBuf> = OnceLock::new();
    LIB.get_or_init(|| {
        let target = Path::new(ROOT).join("target").join("fmu");
        let out = Command::new(env!("CARGO"))
            .args(["build", "--release", "-p", "surfvib-fmu", "--target-dir"])
            .arg(&target)
            .current_dir(ROOT)
            .output()
            .expect("start cargo");
        assert!(
            out.status.success(),
            "building the FMU library failed:\n{}",
            support::text(&out.stderr)
        );
        target.join("release").join("libsurfvib_fmu.so")
    })
}

/// Fails with the install hint unless `import fmpy` works.
fn require_fmpy() {
    let out = Command::new(python())
        .args(["-c", "import fmpy"])
        .output()
        .unwrap_or_else(|e| panic!("cannot start `{}`: {e}", python()));
    assert!(
        out.status.success(),
        "the FMU tests need FMPy: `python3 -m pip install fmpy`\n{}",
        support::text(&out.stderr)
    );
}

/// `surfvib fmu configs/paper.toml --out DIR/surfvib.fmu`.
fn paper_fmu(scratch: &Scratch) -> PathBuf {
    require_fmpy();
    let fmu = scratch.path("surfvib.fmu");
    let lib = library().to_str().unwrap().to_string();
    cli([
        "fmu",
        "configs/paper.toml",
        "--out",
        fmu.to_str().unwrap(),
        "--library",
        &lib,
    ])
    .success();
    fmu
}

/// Runs a Python script with FMPy; its stdout.
fn fmpy(script: &str, args: &[&str]) -> String {
    let out = Command::new(python())
        .arg("-c")
        .arg(script)
        .args(args)
        .current_dir(ROOT)
        .output()
        .unwrap_or_else(|e| panic!("cannot start `{}`: {e}", python()));
    assert!(
        out.status.success(),
        "the FMPy script failed\n--- stdout ---\n{}\n--- stderr ---\n{}",
        support::text(&out.stdout),
        support::text(&out.stderr)
    );
    support::text(&out.stdout)
}

#[test]
fn fmpy_validates_the_fmu_and_it_runs_the_wob_of_simulate_to_the_bit() {
    let scratch = Scratch::new("fmu_vs_simulate");
    let fmu = paper_fmu(&scratch);
    let fmu_arg = fmu.to_str().unwrap();

    // FMPy's own checks of modelDescription.xml (schema, units, structure).
    let problems = fmpy(
        "import sys; from fmpy.validation import validate_fmu; \
         p = validate_fmu(sys.argv[1]); print('\\n'.join(p)); sys.exit(1 if p else 0)",
        &[fmu_arg],
    );
    assert_eq!(problems.trim(), "", "fmpy validate found problems");

    // 30 s at 20 kN / 10 Hz through FMPy's co-simulation master, every
    // WOB value printed with repr (the shortest round trip of the double).
    let wob_fmu = fmpy(
        "import sys; from fmpy import simulate_fmu\n\
         r = simulate_fmu(sys.argv[1], fmi_type='CoSimulation', stop_time=30.0,\n\
             output_interval=1e-3, start_values={'enable': True, 'amplitude': 20.0, 'frequency': 10.0},\n\
             output=['wob'])\n\
         print('\\n'.join(repr(float(w)) for w in r['wob']))",
        &[fmu_arg],
    );
    let sim_dir = scratch.path("simulate");
    cli([
        "simulate",
        "configs/paper.toml",
        "--amplitude",
        "20",
        "--frequency",
        "10",
        "--duration",
        "30",
        "--out",
        sim_dir.to_str().unwrap(),
        "--full-precision",
    ])
    .success();
    let csv = std::fs::read_to_string(sim_dir.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "wob_kn")
        .expect("wob_kn column");
    let wob_sim: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let wob_fmu: Vec<f64> = wob_fmu.lines().map(|l| l.parse().unwrap()).collect();
    assert_eq!(wob_fmu.len(), 30_001, "one WOB per ms and the start");
    assert_eq!(wob_fmu.len(), wob_sim.len());
    let differ = wob_fmu
        .iter()
        .zip(&wob_sim)
        .position(|(a, b)| a.to_bits() != b.to_bits());
    assert_eq!(
        differ.map(|i| (i, wob_fmu[i], wob_sim[i])),
        None,
        "the FMU's WOB (kN) differs from simulate's at (sample, fmu, simulate)"
    );
    // Not a run that says nothing: the vibration moves the WOB.
    let last = &wob_fmu[10_000..];
    let (lo, hi) = last
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &w| (lo.min(w), hi.max(w)));
    assert!(hi - lo > 0.1, "WOB range {lo}..{hi} kN after 10 s");
}

#[test]
fn bad_steps_and_inputs_get_fmi3error_and_a_logged_reason_then_the_fmu_goes_on() {
    let scratch = Scratch::new("fmu_refusals");
    let fmu = paper_fmu(&scratch);
    let script = r#"
import sys
from fmpy import read_model_description, extract
from fmpy.fmi3 import FMU3Slave
from fmpy.fmi1 import FMICallException

md = read_model_description(sys.argv[1])
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]),
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="garbage")
logged = []
fmu.instantiate(logMessage=lambda env, status, cat, msg: logged.append((status, msg.decode())))
fmu.enterInitializationMode()
fmu.exitInitializationMode()

def refused(what, call):
    try:
        call()
    except FMICallException as e:
        print(f"{what}: {e} | {logged[-1][1]}")
        return
    print(f"{what}: ACCEPTED")

dt = float(md.coSimulation.fixedInternalStepSize)
refused("half step", lambda: fmu.doStep(0.0, dt / 2))
refused("nan step", lambda: fmu.doStep(0.0, float("nan")))
refused("wrong time", lambda: fmu.doStep(1.0, dt))
refused("nan amplitude", lambda: fmu.setFloat64([vr["amplitude"]], [float("nan")]))
refused("huge amplitude", lambda: fmu.setFloat64([vr["amplitude"]], [1e9]))
refused("low frequency", lambda: fmu.setFloat64([vr["frequency"]], [0.0]))
refused("set an output", lambda: fmu.setFloat64([vr["wob"]], [1.0]))
refused("unknown reference", lambda: fmu.getFloat64([12345]))
refused("solver step now", lambda: fmu.setFloat64([vr["solver_step"]], [dt / 2]))
refused("fmu state", lambda: fmu.getFMUState())
# After all that, the FMU still steps and gives finite outputs.
fmu.doStep(0.0, 100 * dt)
t, wob = fmu.getFloat64([vr["time"], vr["wob"]])
print("after", t == 100 * dt, 30.0 < wob < 200.0)
fmu.terminate()
fmu.freeInstance()
"#;
    let out = fmpy(script, &[fmu.to_str().unwrap()]);
    for (what, reason) in [
        ("half step", "communicationStepSize"),
        ("nan step", "communicationStepSize NaN s is not allowed"),
        (
            "wrong time",
            "currentCommunicationPoint 1 s is not the FMU's time 0 s",
        ),
        (
            "nan amplitude",
            "amplitude = NaN kN is not allowed: use 0 to 50 kN",
        ),
        ("huge amplitude", "amplitude = 1000000000 kN"),
        (
            "low frequency",
            "frequency = 0 Hz is not allowed: use 0.5 to 40 Hz",
        ),
        ("set an output", "wob is output and cannot be set"),
        ("unknown reference", "value reference 12345"),
        ("solver step now", "after initialization"),
        ("fmu state", "not supported"),
    ] {
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("{what}:")))
            .unwrap_or_else(|| panic!("no line for {what}:\n{out}"));
        assert!(
            line.contains("error") && line.contains(reason),
            "{what}: wanted an fmi3Error and {reason:?}, got {line:?}"
        );
    }
    // 100 solver steps on from 0 s, and a WOB near the nominal 60 kN.
    assert!(out.lines().any(|l| l == "after True True"), "{out}");
}

#[test]
fn the_closed_loop_example_drives_the_fmu() {
    let scratch = Scratch::new("fmu_example");
    let fmu = paper_fmu(&scratch);
    let csv = scratch.path("loop.csv");
    let out = Command::new(python())
        .arg("examples/fmu_closed_loop.py")
        .arg(&fmu)
        .args(["--duration", "12", "--csv"])
        .arg(&csv)
        .current_dir(ROOT)
        .output()
        .unwrap();
    let stdout = support::text(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        support::text(&out.stderr)
    );
    assert!(stdout.contains("best amplitude held"), "{stdout}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 1 + 1200, "a row per 10 ms step");
    // The law moved the amplitude (5 kN, then 2.5 kN a second).
    let amplitudes: std::collections::BTreeSet<&str> = rows
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert!(amplitudes.len() > 5, "{amplitudes:?}");
}

#[test]
fn surfvib_fmu_refuses_bad_arguments_and_a_library_with_iceoryx2() {
    let scratch = Scratch::new("fmu_cli");
    let out = scratch.path("x.zip");
    cli(["fmu", "configs/paper.toml", "--out", out.to_str().unwrap()])
        .usage_error(&["--out", "x.zip", ".fmu"]);
    let bad = scratch.write("bad.toml", "[well]\nlength_m = -5\n");
    let fmu = scratch.path("bad.fmu");
    cli(["fmu", bad.to_str().unwrap(), "--out", fmu.to_str().unwrap()]).usage_error(&["bad.toml"]);
    assert!(!fmu.exists());
    // The CLI binary links iceoryx2: refused as the FMU's library.
    let exe = support::surfvib();
    let r = cli([
        "fmu",
        "configs/paper.toml",
        "--out",
        fmu.to_str().unwrap(),
        "--library",
        exe.to_str().unwrap(),
    ]);
    assert_ne!(r.code, Some(0), "{}", r.describe());
    assert!(r.stderr.contains("links iceoryx2"), "{}", r.describe());
    assert!(!fmu.exists());
}
