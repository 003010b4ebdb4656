//! `surfvib bench report`: regenerates docs/benchmarks.md and its pictures
//! by running every benchmark as its own process (so one benchmark's threads
//! never disturb another's timings) and assembling their markdown sections.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use surfvib_shared::errln;

use serde_json::Value;

use super::{latency, machine, paper, provenance, provenance_line, solver};
use crate::error::{CliError, CliResult};
use crate::output::{prepare_dir, write_text};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The markdown file to write.
    #[arg(long, value_name = "FILE", default_value = "docs/benchmarks.md")]
    pub markdown: PathBuf,
    /// Pictures, JSON and .hgrm files go here; the markdown links them relative to its own directory.
    #[arg(long, value_name = "DIR", default_value = "docs/bench")]
    pub out: PathBuf,
    /// Shorter runs of every benchmark (about a minute instead of three), for a quick look.
    #[arg(long)]
    pub quick: bool,
}

/// One benchmark run as a child `surfvib` process, printing JSON.
pub(super) fn surfvib_json(args: &[String]) -> Result<Value, CliError> {
    surfvib_json_with(args, false)
}

/// As [`surfvib_json`]; with `keep_failed_runs`, a `bench control` that
/// exits 1 because some runs failed still gives its report (the failed
/// runs are rows of it, and the markdown says so).
/// This executable, which every benchmark runs as a child.
pub(super) fn surfvib_exe() -> Result<PathBuf, CliError> {
    std::env::current_exe()
        .map_err(|e| CliError::failed(format!("cannot find the surfvib executable: {e}")))
}

fn surfvib_json_with(args: &[String], keep_failed_runs: bool) -> Result<Value, CliError> {
    let exe = surfvib_exe()?;
    errln!("surfvib bench report: running surfvib {}", args.join(" "));
    let out = Command::new(&exe)
        .args(args)
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| CliError::failed(format!("cannot start {}: {e}", exe.display())))?;
    let failed_runs = || {
        serde_json::from_slice::<Value>(&out.stdout)
            .ok()
            .filter(|v| v["failed_runs"].as_u64().is_some_and(|n| n > 0))
    };
    if keep_failed_runs && out.status.code() == Some(1) {
        if let Some(v) = failed_runs() {
            return Ok(v);
        }
    }
    if !out.status.success() {
        return Err(CliError::failed(format!(
            "`surfvib {}` failed ({})",
            args.join(" "),
            out.status
        )));
    }
    serde_json::from_slice(&out.stdout)
        .map_err(|e| CliError::failed(format!("`surfvib {}` printed no JSON: {e}", args.join(" "))))
}

pub(super) fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn path_str(p: &Path) -> String {
    p.display().to_string()
}

/// Paths of the pictures in `dir` with this stem prefix, relative to the markdown file's directory.
fn pictures(dir: &Path, prefix: &str, md_dir: &Path) -> Vec<String> {
    let mut found: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "svg")
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with(prefix))
        })
        .map(|p| {
            p.strip_prefix(md_dir)
                .map_or_else(|_| path_str(&p), path_str)
        })
        .collect();
    found.sort();
    found
}

/// The latency and speed targets of the plant and controller processes (tick
/// compute, sample latency, lockstep speed-up), from two run reports and the
/// latency benchmark's (`lat`) iceoryx2 busy-poll figure.
fn processes_section(lockstep: &Value, realtime: &Value, lat: &Value) -> String {
    let l = |r: &Value, path: &str| -> f64 {
        r.pointer(&format!("/latency_us/{path}"))
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    };
    let mut md = String::from("## Plant and controller processes\n\n");
    md.push_str(&format!(
        "{}\n\n{}\n\n",
        provenance_line(&lockstep["provenance"]),
        provenance_line(&realtime["provenance"])
    ));
    md.push_str("| target | measured | verdict |\n|---|---|---|\n");
    let compute = l(realtime, "tick_compute/p999");
    md.push_str(&format!(
        "| tick compute p99.9 under 25% of the 1 ms period (250 us), real time | {compute:.0} us (p50 {:.0} us) | {} |\n",
        l(realtime, "tick_compute/p50"),
        met(compute < 250.0)
    ));
    let sample = l(realtime, "sample/p50");
    md.push_str(&format!(
        "| sample latency plant -> controller, busy-poll, p50 under 5 us, real time | {sample:.1} us (lockstep {:.1} us) | {} |\n",
        l(lockstep, "sample/p50"),
        met(sample < 5.0)
    ));
    let bench = transport_stat(lat, "iceoryx2-busy", "/one_way_sample_us/p50");
    md.push_str(&format!(
        "| the same within 2x of `bench latency`'s iceoryx2 busy-poll sample, one way, p50 | {sample:.1} us against {bench:.1} us: {:.2}x | {} |\n",
        sample / bench,
        met(sample <= 2.0 * bench)
    ));
    if let Some(t) = lockstep.get("timing").filter(|t| !t.is_null()) {
        let num = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
        let post_share = num("post_run_s") / num("total_s");
        md.push_str(&format!(
            "| one lockstep command's post-run work (plots, report; the baseline runs beside the run) under 25% of its wall time: this one run (the target's verdict is the tick section's, a median of alternating runs) | {:.2} s of {:.2} s: {:.0}% (plant run {:.2} s, {:.1} ns per node-step; whole command {:.1} ns per node-step; baseline {} s beside the run, waited {:.2} s after it; plots {} s) | {} in this run |\n",
            num("post_run_s"),
            num("total_s"),
            100.0 * post_share,
            num("run_s"),
            num("run_ns_per_node_step"),
            num("total_ns_per_node_step"),
            t["baseline_s"].as_f64().map_or("-".to_string(), |b| format!("{b:.2}")),
            num("baseline_wait_s"),
            t["plots_s"].as_f64().map_or("-".to_string(), |p| format!("{p:.2}")),
            met(post_share < 0.25)
        ));
    }
    let factor = lockstep["realtime_factor"].as_f64().unwrap_or(f64::NAN);
    md.push_str(&format!(
        "| lockstep at least 20x faster than real time | {:.0} s simulated in {:.2} s wall: {factor:.0}x | {} |\n\n",
        lockstep["sim_time_s"].as_f64().unwrap_or(f64::NAN),
        lockstep["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        met(factor >= 20.0)
    ));
    md.push_str(&format!(
        "Real time, {:.0} s: tick lateness p50 {:.0} us, p99 {:.0} us, p99.9 {:.0} us, max {:.0} us; \
         {} overruns in {} ticks, {} slipped; command latency p50 {:.0} us (commands take effect at \
         the next tick boundary); round trip p50 {:.0} us; {} dropped records.\n\n",
        realtime["sim_time_s"].as_f64().unwrap_or(f64::NAN),
        l(realtime, "tick_lateness/p50"),
        l(realtime, "tick_lateness/p99"),
        l(realtime, "tick_lateness/p999"),
        l(realtime, "tick_lateness/max"),
        realtime["overruns"],
        realtime["ticks"],
        realtime["slipped_ticks"],
        l(realtime, "command/p50"),
        l(realtime, "round_trip/p50"),
        realtime["dropped_records"],
    ));
    md
}

/// The number at `path` of the latency benchmark's transport `name` (NaN if
/// it has none).
pub(super) fn transport_stat(lat: &Value, name: &str, path: &str) -> f64 {
    lat["transports"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|t| t["transport"] == name)
        .and_then(|t| t.pointer(path))
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

/// A few sentences comparing the transports, from the numbers.
fn latency_reading(lat: &Value) -> String {
    let rt = |name: &str, p: &str| transport_stat(lat, name, &format!("/round_trip_us/{p}"));
    let names = [
        "iceoryx2-busy",
        "iceoryx2-event",
        "unix-socket",
        "udp-loopback",
        "modbus-tcp",
    ];
    let medians: Vec<String> = names
        .iter()
        .map(|n| format!("{n} {:.1} us", rt(n, "p50")))
        .collect();
    let p999: Vec<String> = names
        .iter()
        .map(|n| format!("{n} {:.0} us", rt(n, "p999")))
        .collect();
    format!(
        "\nReading it: round-trip medians {}; the Unix socket's median is {:.1}x iceoryx2 \
         busy-poll's. At p99.9: {}. Busy-polling keeps both processes spinning on this \
         machine's 2 cores, so whenever anything else runs one of them is descheduled for a \
         scheduler slice, most likely where its tail comes from; the event-driven (WaitSet) and \
         socket variants sleep between messages and pay a wake-up on every one instead. \
         modbus-tcp is the Modbus device of `surfvib run --controller modbus` with a PLC that \
         polls its input registers back to back: a sample is seen one poll (a TCP round trip \
         through the server thread) after it is in the registers, and its command is the \
         function-16 write reaching the device's registers; a real PLC's scan cycle adds to \
         both.\n",
        medians.join(", "),
        rt("unix-socket", "p50") / rt("iceoryx2-busy", "p50"),
        p999.join(", ")
    )
}

pub(super) fn met(ok: bool) -> &'static str {
    if ok {
        "met"
    } else {
        "missed"
    }
}

/// Runs `surfvib run ...` and stamps the run report with its provenance.
pub(super) fn run_report(args: &[&str], out: &Path) -> Result<Value, CliError> {
    let mut a = strings(args);
    // The report owns its output directory: the previous report's run is
    // replaced, as every other benchmark's files are.
    a.extend([
        "--json".into(),
        "--overwrite".into(),
        "--out".into(),
        path_str(out),
    ]);
    let mut r = surfvib_json(&a)?;
    r["provenance"] = provenance(&format!("surfvib {}", args.join(" ")));
    Ok(r)
}

pub fn run(args: Args) -> CliResult {
    let md_dir = args
        .markdown
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    prepare_dir(if md_dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        &md_dir
    })?;
    let out = prepare_dir(&args.out)?;
    let quick = args.quick;
    let mut sections: Vec<String> = Vec::new();

    // Control laws over the scenario library.
    let control_dir = out.join("control");
    let mut control_args = strings(&["bench", "control", "--json", "--out"]);
    control_args.push(path_str(&control_dir));
    if quick {
        control_args.extend(strings(&["--seeds", "1"]));
    }
    let control = surfvib_json_with(&control_args, true)?;
    sections.push(crate::bench_control::report::markdown(&control));

    // Transport latency and tick lateness.
    let latency_dir = out.join("latency");
    let mut latency_args = strings(&["bench", "latency", "--json", "--out"]);
    latency_args.push(path_str(&latency_dir));
    if quick {
        latency_args.extend(strings(&["--samples", "2000", "--duration", "2"]));
    }
    let lat = surfvib_json(&latency_args)?;
    let mut lat_md = String::from(
        "## Latency

",
    );
    for pic in pictures(&latency_dir, "", &md_dir) {
        lat_md.push_str(&format!("![]({pic})\n\n"));
    }
    lat_md.push_str(&latency::markdown(&lat));
    lat_md.push_str(&latency_reading(&lat));
    sections.push(lat_md);

    // Plant and controller processes.
    let lockstep = run_report(
        &["run", "--lockstep", "--duration", "60"],
        &out.join("run-lockstep"),
    )?;
    let realtime = run_report(&["run", "--duration", "10"], &out.join("run-realtime"))?;
    sections.push(processes_section(&lockstep, &realtime, &lat));

    // The paper's sweep.
    let sweep_dir = out.join("sweep");
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let sweep_args = vec![
        "sweep".to_string(),
        "--amplitudes".into(),
        list(&paper::AMPLITUDES),
        "--frequencies".into(),
        list(&paper::FREQUENCIES),
        "--duration".into(),
        if quick { "8" } else { "30" }.into(),
        "--out".into(),
        path_str(&sweep_dir),
    ];
    let sweep = {
        let mut a = sweep_args.clone();
        a.push("--json".into());
        surfvib_json(&a)?
    };
    let sweep_prov = provenance(&format!("surfvib {}", sweep_args.join(" ")));
    sections.push(paper::markdown(
        &sweep,
        &provenance_line(&sweep_prov),
        &pictures(&sweep_dir, "", &md_dir),
    ));

    // Where a plant tick's time goes, against its kernel.
    let mut tick_args = strings(&["bench", "tick", "--json"]);
    if quick {
        tick_args.extend(strings(&["--reps", "3", "--loop-duration", "2"]));
    }
    let tick = surfvib_json(&tick_args)?;
    sections.push(super::tick::markdown(&tick));

    // Solver throughput.
    let mut solver_args = strings(&["bench", "solver", "--json", "--baseline", "--all-simd"]);
    if quick {
        solver_args.push("--quick".into());
    }
    let sol = surfvib_json(&solver_args)?;
    sections.push(format!("## Solver\n\n{}", solver::markdown(&sol)));

    // This machine's speed targets, beside every other machine's.
    let machines_dir = prepare_dir(&out.join("machines"))?;
    let rss_args = machine::peak_rss_command(quick);
    errln!(
        "surfvib bench report: running surfvib {}",
        rss_args.join(" ")
    );
    let rss = machine::peak_rss(&rss_args)?;
    let rss_command = format!("surfvib {}", rss_args.join(" "));
    let measured = machine::Measured {
        tick: &tick,
        solver: &sol,
        latency: &lat,
        realtime: &realtime,
        peak_rss: (&rss_command, rss),
    };
    let command = if quick {
        "surfvib bench report --quick"
    } else {
        "surfvib bench report"
    };
    machine::record(&machines_dir, &machine::summary(&measured, command, quick))?;
    let machines_md = md_dir.join("machines.md");
    machine::render(&machines_dir, &machines_md)?;
    sections.push(
        "## Across machines\n\nThe speed targets on each CPU kind, side by side: [machines.md](machines.md) \
         (a column per kind, from its latest `surfvib bench report` or `surfvib bench machine`)."
            .to_string(),
    );

    let mut md = String::from(
        "# Benchmarks\n\nEvery number and picture here is written by one command, \
         `surfvib bench report` (about 5 minutes on 2 cores, half of it the 912 lockstep runs of the control-law benchmark; `--quick` for a shorter look), which runs \
         each benchmark below as its own process and says which command, machine and date \
         produced it. Rerun it to reproduce. The machine is a shared 2-core VM and noisy: \
         benchmarks report medians and percentiles, and runs differ by 10-20% between invocations.\n\n",
    );
    for s in sections {
        md.push_str(s.trim_end());
        md.push_str("\n\n");
    }
    write_text(&args.markdown, &md)?;
    errln!("surfvib bench report: wrote {}", args.markdown.display());
    errln!("surfvib bench report: wrote {}", machines_md.display());
    if let Some(f) = control["failures"].as_str() {
        return Err(CliError::failed(format!(
            "{} is written, but in the control-law benchmark {f} (the markdown lists them)",
            args.markdown.display()
        )));
    }
    Ok(ExitCode::SUCCESS)
}
