//! `surfvib bench machine`: the speed targets on this machine, kept beside
//! those of every other machine that measured them.
//!
//! The targets are ratios measured side by side in one run, so that they
//! hold on any x86-64; whether they do is a question for each CPU, and the
//! answer differs (an AVX-512 Zen 5 and an AVX2 Zen 3 of the same cloud
//! disagree on the real-time one). This runs the benchmarks the targets come
//! from (`bench tick`, `bench solver` on the default law, `bench latency`'s
//! iceoryx2 busy-poll, a real-time `surfvib run` and the peak memory of a
//! 600 s lockstep run), judges each target,
//! writes one JSON file per CPU kind (vendor, family, model, SIMD: a later
//! run on the same kind replaces it) and renders every file in that
//! directory as one table, targets down, machines across. `bench report`
//! adds its own machine the same way.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde_json::{json, Value};
use surfvib_shared::errln;

use super::f64_of as f;
use super::report::{met, run_report, strings, surfvib_exe, surfvib_json};
use super::{cpuinfo_field, provenance, provenance_line, solver, tick};
use crate::error::{CliError, CliResult};
use crate::output::{prepare_dir, write_text};

/// The format of a machine file; a file in another format is skipped.
const SCHEMA: &str = "surfvib bench machine v1";

#[derive(clap::Args, Debug)]
pub struct Args {
    /// One JSON file per CPU kind lives here (this machine's is written).
    #[arg(long, value_name = "DIR", default_value = "docs/bench/machines")]
    pub dir: PathBuf,
    /// The markdown table of every machine in DIR, rewritten.
    #[arg(long, value_name = "FILE", default_value = "docs/machines.md")]
    pub markdown: PathBuf,
    /// Much shorter runs (seconds, not minutes): noisier numbers, marked quick in the table.
    #[arg(long)]
    pub quick: bool,
}

/// The benchmarks' outputs one machine's targets are judged from.
pub struct Measured<'a> {
    /// `bench tick --json` (with its process loop and whole command).
    pub tick: &'a Value,
    /// `bench solver --json --baseline --all-simd` (any grid sizes that
    /// include 1000 nodes on the default friction law).
    pub solver: &'a Value,
    /// `bench latency --json`.
    pub latency: &'a Value,
    /// The run report of a real-time `surfvib run`.
    pub realtime: &'a Value,
    /// The command [`peak_rss`] ran and the peak resident memory of its
    /// largest process, bytes.
    pub peak_rss: (&'a str, f64),
}

/// The ceiling on a 600 s lockstep run's largest process, bytes
/// (what it took before the speed work).
pub const PEAK_RSS_LIMIT_BYTES: f64 = 34e6;

/// The lockstep run whose memory is judged (`quick`: a tenth of it).
pub fn peak_rss_command(quick: bool) -> Vec<&'static str> {
    vec![
        "run",
        "--lockstep",
        "--duration",
        if quick { "60" } else { "600" },
    ]
}

/// Runs `surfvib ARGS --out <scratch>` (the recording is not kept) and
/// returns the peak resident memory of its largest process, bytes: the
/// `ru_maxrss` that wait4 gives for that one child, the largest of it and
/// every descendant it waited for (the launcher, the plant, the controller).
pub fn peak_rss(args: &[&str]) -> Result<f64, CliError> {
    let exe = surfvib_exe()?;
    let scratch = std::env::temp_dir().join(format!("surfvib-bench-rss-{}", std::process::id()));
    let child = std::process::Command::new(&exe)
        .args(args)
        .arg("--out")
        .arg(&scratch)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .map_err(|e| CliError::failed(format!("cannot start {}: {e}", exe.display())))?;
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: a zeroed rusage is valid; wait4 fills it and `status`.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    let _ = std::fs::remove_dir_all(&scratch);
    let ok = rc == pid && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0;
    if !ok {
        return Err(CliError::failed(format!(
            "`surfvib {}` failed (wait status {status})",
            args.join(" ")
        )));
    }
    // ru_maxrss is in KiB on Linux.
    Ok(usage.ru_maxrss as f64 * 1024.0)
}

pub fn run(args: Args) -> CliResult {
    let dir = prepare_dir(&args.dir)?;
    let quick = args.quick;
    let mut tick_args = strings(&["bench", "tick", "--json"]);
    let mut solver_args = strings(&[
        "bench",
        "solver",
        "--json",
        "--nodes",
        "1000",
        "--friction",
        &default_friction(),
        "--baseline",
        "--all-simd",
    ]);
    let mut latency_args = strings(&["bench", "latency", "--json"]);
    let mut realtime_run = vec!["run", "--duration", "10"];
    if quick {
        tick_args.extend(strings(&[
            "--reps",
            "2",
            "--duration",
            "2",
            "--loop-duration",
            "1",
            "--loop-reps",
            "1",
            "--command-duration",
            "10",
            "--command-reps",
            "1",
        ]));
        solver_args.push("--quick".into());
        latency_args.extend(strings(&["--samples", "300", "--duration", "1"]));
        realtime_run = vec!["run", "--duration", "2"];
    }
    errln!("surfvib bench machine: bench tick");
    let tick = surfvib_json(&tick_args)?;
    errln!("surfvib bench machine: bench solver");
    let solver = surfvib_json(&solver_args)?;
    errln!("surfvib bench machine: bench latency");
    let latency = surfvib_json(&latency_args)?;
    errln!("surfvib bench machine: a real-time run");
    // The run's own files are not kept: its report is what counts here.
    let scratch =
        std::env::temp_dir().join(format!("surfvib-bench-machine-{}", std::process::id()));
    let realtime = run_report(&realtime_run, &scratch);
    let _ = std::fs::remove_dir_all(&scratch);
    let realtime = realtime?;
    let rss_args = peak_rss_command(quick);
    errln!("surfvib bench machine: surfvib {}", rss_args.join(" "));
    let rss = peak_rss(&rss_args)?;
    let rss_command = format!("surfvib {}", rss_args.join(" "));
    let mut command = String::from("surfvib bench machine");
    if quick {
        command.push_str(" --quick");
    }
    let m = Measured {
        tick: &tick,
        solver: &solver,
        latency: &latency,
        realtime: &realtime,
        peak_rss: (&rss_command, rss),
    };
    let file = record(&dir, &summary(&m, &command, quick))?;
    errln!("surfvib bench machine: wrote {}", file.display());
    render(&dir, &args.markdown)?;
    errln!("surfvib bench machine: wrote {}", args.markdown.display());
    Ok(ExitCode::SUCCESS)
}

/// The default config's friction law, as `bench solver --friction` names it.
fn default_friction() -> String {
    surfvib_plant::throughput::friction_name(
        surfvib_shared::config::Config::paper_default()
            .friction
            .model,
    )
    .to_string()
}

/// What identifies a CPU kind: vendor, family, model (from /proc/cpuinfo)
/// and the widest node loop the solver runs on it.
fn cpu_kind(cpuinfo: &str, simd: &str) -> (String, String) {
    let field = |name: &str| cpuinfo_field(cpuinfo, name).unwrap_or_else(|| "unknown".into());
    let vendor = match field("vendor_id").as_str() {
        "AuthenticAMD" => "amd".to_string(),
        "GenuineIntel" => "intel".to_string(),
        other => other.to_lowercase(),
    };
    let (family, model) = (field("cpu family"), field("model"));
    let id = format!("{vendor} family {family} model {model}, {simd}");
    let slug: String = format!("{vendor}-f{family}-m{model}-{simd}")
        .to_lowercase()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    (id, slug)
}

/// One judged target: what, the measured figure in words, the verdict
/// (`met`, `missed`, or what made it unmeasurable).
fn target(what: &str, measured: String, verdict: &str) -> Value {
    json!({ "what": what, "measured": measured, "verdict": verdict })
}

/// This machine's identity and every target judged from `m`.
pub fn summary(m: &Measured, command: &str, quick: bool) -> Value {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let simd = m.tick["simd"].as_str().unwrap_or("unknown").to_string();
    let (cpu_id, slug) = cpu_kind(&cpuinfo, &simd);
    let mut p = provenance(command);
    p["cpu_kind"] = json!(cpu_id);
    json!({
        "schema": SCHEMA,
        "slug": slug,
        "provenance": p,
        "quick": quick,
        "targets": targets(m),
    })
}

/// Every target of the speed issue, in the order the table shows them.
fn targets(m: &Measured) -> Vec<Value> {
    let t = m.tick;
    let mut out = vec![target(
        "kernel, ns per node-step (`bench tick`: 841 nodes, default dt, default law; information)",
        format!("{:.2}", f(&t["kernel_ns_per_node_step"])),
        "-",
    )];
    out.push(simd_target(m.solver));
    let plant = f(&t["plant_over_kernel_speed"]);
    out.push(target(
        &format!(
            "plant in lockstep, built-in law: at least {} of the kernel's speed",
            tick::TARGET_PLANT_OVER_KERNEL
        ),
        format!("{plant:.3}"),
        met(plant >= tick::TARGET_PLANT_OVER_KERNEL),
    ));
    let offline = f(&t["offline_over_kernel_speed"]);
    out.push(target(
        &format!(
            "`simulate`'s loop: at least {} of the kernel's speed",
            tick::TARGET_OFFLINE_OVER_KERNEL
        ),
        format!("{offline:.3}"),
        met(offline >= tick::TARGET_OFFLINE_OVER_KERNEL),
    ));
    let command = t["whole_command"]["command"].as_str().unwrap_or("?");
    for (key, label) in [
        ("first_run", "a config's first run"),
        ("repeat", "a repeat (baseline cached)"),
    ] {
        let w = &t["whole_command"][key];
        let speed = f(&w["command_over_kernel_speed"]);
        out.push(target(
            &format!(
                "the whole `surfvib run --lockstep` command, {label}: at least {} of the kernel's speed",
                tick::TARGET_COMMAND_OVER_KERNEL
            ),
            format!(
                "{speed:.3} (`{command}`; its CPU time allows {:.3})",
                f(&w["cpu_bound_over_kernel_speed"])
            ),
            met(speed >= tick::TARGET_COMMAND_OVER_KERNEL),
        ));
        let share = f(&w["post_run_share"]);
        out.push(target(
            &format!(
                "the same, {label}: post-run work under {:.0}% of its wall time",
                100.0 * tick::TARGET_POST_RUN_SHARE
            ),
            format!("{:.1}%", 100.0 * share),
            met(share < tick::TARGET_POST_RUN_SHARE),
        ));
    }
    let l = &t["process_loop"];
    let ratio = f(&l["real_time_over_lockstep_compute_p50"]);
    let driver = match l.get("cpu_idle_driver") {
        Some(Value::String(d)) => format!("cpuidle driver {d}"),
        Some(Value::Null) => "no cpuidle driver: the wake-up latency bound changes nothing".into(),
        _ => "cpuidle driver not recorded".into(),
    };
    out.push(target(
        &format!(
            "real time: tick compute median at most {}x the lockstep one",
            tick::TARGET_REALTIME_OVER_LOCKSTEP
        ),
        format!(
            "{ratio:.2} ({:.2} against {:.2} us; {driver})",
            f(&l["real_time"]["tick_compute_us"]["p50_us"]),
            f(&l["lockstep"]["tick_compute_us"]["p50_us"])
        ),
        met(ratio <= tick::TARGET_REALTIME_OVER_LOCKSTEP),
    ));
    let sample = m
        .realtime
        .pointer("/latency_us/sample/p50")
        .map_or(f64::NAN, f);
    let bench = super::report::transport_stat(m.latency, "iceoryx2-busy", "/one_way_sample_us/p50");
    out.push(target(
        "real time: the sample's one-way latency median in `surfvib run` within 2x of `bench latency`'s iceoryx2 busy-poll",
        format!("{sample:.1} against {bench:.1} us: {:.2}x", sample / bench),
        met(sample <= 2.0 * bench),
    ));
    let (command, bytes) = m.peak_rss;
    out.push(target(
        &format!(
            "memory: peak RSS of a 600 s lockstep run's largest process at most {:.0} MB",
            PEAK_RSS_LIMIT_BYTES / 1e6
        ),
        format!("{:.1} MB (`{command}`)", bytes / 1e6),
        met(bytes <= PEAK_RSS_LIMIT_BYTES),
    ));
    out
}

/// The AVX2-over-AVX-512 target at 1000 nodes, default dt, default law;
/// without AVX-512 not measurable, with how AVX2 scales over SSE2 instead.
fn simd_target(solver: &Value) -> Value {
    let what = format!(
        "kernel on AVX2 at most {}x its AVX-512 time per node-step, same core and clock (1000 nodes, default dt, default law)",
        solver::AVX2_OVER_AVX512_TARGET
    );
    let default = default_friction();
    let case = solver["cases"].as_array().into_iter().flatten().find(|c| {
        c["friction"] == default.as_str() && c["nodes"] == 1000 && c["dt_requested"] == "default"
    });
    let Some(case) = case else {
        return target(&what, "not run".into(), "not measured");
    };
    let ns = f(&case["ns_per_node_step"]);
    if let Some(r) = case.get("avx2_over_avx512").and_then(Value::as_f64) {
        return target(
            &what,
            format!(
                "{r:.2} ({:.2} against {ns:.2} ns)",
                f(&case["avx2_ns_per_node_step"])
            ),
            met(r <= solver::AVX2_OVER_AVX512_TARGET),
        );
    }
    target(
        &what,
        format!(
            "{ns:.2} ns on {}, {:.2}x the SSE2 copy's speed",
            solver["simd"].as_str().unwrap_or("?"),
            f(&case["speedup_over_baseline"])
        ),
        "no AVX-512 here: not measurable",
    )
}

/// Writes this machine's file, `DIR/<slug>.json`; returns its path.
pub fn record(dir: &Path, summary: &Value) -> Result<PathBuf, CliError> {
    let slug = summary["slug"].as_str().unwrap_or("unknown");
    let path = dir.join(format!("{slug}.json"));
    let text = serde_json::to_string_pretty(summary).expect("JSON values serialize");
    write_text(&path, &format!("{text}\n"))?;
    Ok(path)
}

/// Every machine file in `dir` (sorted by name; other files and other
/// formats skipped).
fn machines(dir: &Path) -> Vec<Value> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    files
        .iter()
        .filter_map(|p| serde_json::from_str::<Value>(&std::fs::read_to_string(p).ok()?).ok())
        .filter(|v| v["schema"] == SCHEMA)
        .collect()
}

/// Rewrites `markdown` from every machine file in `dir`.
pub fn render(dir: &Path, markdown: &Path) -> Result<(), CliError> {
    write_text(markdown, &table(&machines(dir), dir))
}

/// The machines, targets down and machines across.
fn table(machines: &[Value], dir: &Path) -> String {
    let mut md = format!(
        "# The speed targets on each machine\n\n\
         Written by `surfvib bench machine` (and by `surfvib bench report`) from the files in \
         {}/, one per CPU kind, each replaced by the next run on that kind. \
         Every target is a ratio measured side by side in one run, so each machine judges it \
         on its own numbers; a column is as old as its date says.\n\n",
        dir.display()
    );
    if machines.is_empty() {
        md.push_str("No machine has measured them yet.\n");
        return md;
    }
    let mut whats: Vec<String> = Vec::new();
    for m in machines {
        for t in m["targets"].as_array().into_iter().flatten() {
            let w = t["what"].as_str().unwrap_or("?").to_string();
            if !whats.contains(&w) {
                whats.push(w);
            }
        }
    }
    md.push_str("| target |");
    for m in machines {
        md.push_str(&format!(
            " {}{} |",
            m["provenance"]["cpu_kind"].as_str().unwrap_or("?"),
            if m["quick"].as_bool() == Some(true) {
                " (quick)"
            } else {
                ""
            }
        ));
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(machines.len()));
    md.push('\n');
    for w in &whats {
        md.push_str(&format!("| {w} |"));
        for m in machines {
            let cell = m["targets"]
                .as_array()
                .into_iter()
                .flatten()
                .find(|t| t["what"] == w.as_str())
                .map_or("-".to_string(), |t| {
                    let v = t["verdict"].as_str().unwrap_or("?");
                    let measured = t["measured"].as_str().unwrap_or("?");
                    if v == "-" {
                        measured.to_string()
                    } else {
                        format!("{measured}: {v}")
                    }
                });
            md.push_str(&format!(" {cell} |"));
        }
        md.push('\n');
    }
    md.push('\n');
    for m in machines {
        md.push_str(&format!(
            "- {}: {}\n",
            m["provenance"]["cpu_kind"].as_str().unwrap_or("?"),
            provenance_line(&m["provenance"])
        ));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZEN3: &str =
        "vendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 1\nmodel name\t: AMD EPYC\n";

    #[test]
    fn a_cpu_kind_is_its_vendor_family_model_and_simd() {
        let (id, slug) = cpu_kind(ZEN3, "Avx2");
        assert_eq!(id, "amd family 25 model 1, Avx2");
        assert_eq!(slug, "amd-f25-m1-avx2");
        let (_, unknown) = cpu_kind("", "Avx512");
        assert_eq!(unknown, "unknown-funknown-munknown-avx512");
    }

    fn measured(avx512: bool, rt_ratio: f64, driver: Value) -> (Value, Value, Value, Value) {
        let whole = |speed: f64, share: f64| json!({ "command_over_kernel_speed": speed, "cpu_bound_over_kernel_speed": 0.61, "post_run_share": share });
        let tick = json!({
            "simd": if avx512 { "Avx512" } else { "Avx2" },
            "kernel_ns_per_node_step": 2.2,
            "plant_over_kernel_speed": 0.85,
            "offline_over_kernel_speed": 0.89,
            "whole_command": {
                "command": "surfvib run --lockstep --duration 60",
                "first_run": whole(0.5, 0.17),
                "repeat": whole(0.62, 0.07),
            },
            "process_loop": {
                "real_time_over_lockstep_compute_p50": rt_ratio,
                "cpu_idle_driver": driver,
                "real_time": { "tick_compute_us": { "p50_us": 8.0 } },
                "lockstep": { "tick_compute_us": { "p50_us": 4.0 } },
            },
        });
        let mut case = json!({
            "friction": default_friction(), "nodes": 1000, "dt_requested": "default",
            "ns_per_node_step": 1.2, "speedup_over_baseline": 2.3,
        });
        if avx512 {
            case["avx2_ns_per_node_step"] = json!(3.6);
            case["avx2_over_avx512"] = json!(3.0);
        }
        let solver = json!({ "simd": "Avx2", "cases": [case] });
        let latency = json!({ "transports": [
            { "transport": "iceoryx2-busy", "one_way_sample_us": { "p50": 1.5 } }
        ]});
        let realtime = json!({ "latency_us": { "sample": { "p50": 2.9 } } });
        (tick, solver, latency, realtime)
    }

    /// The summary of [`measured`]'s outputs.
    fn summary_of(
        (avx512, rt_ratio, driver): (bool, f64, Value),
        command: &str,
        quick: bool,
    ) -> Value {
        let (tick, solver, latency, realtime) = measured(avx512, rt_ratio, driver);
        let m = Measured {
            tick: &tick,
            solver: &solver,
            latency: &latency,
            realtime: &realtime,
            peak_rss: ("surfvib run --lockstep --duration 600", 35e6),
        };
        summary(&m, command, quick)
    }

    fn verdicts(s: &Value) -> Vec<(String, String)> {
        s["targets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                (
                    t["what"].as_str().unwrap().to_string(),
                    t["verdict"].as_str().unwrap().to_string(),
                )
            })
            .collect()
    }

    fn judged<'a>(v: &'a [(String, String)], starts: &str) -> &'a str {
        &v.iter()
            .find(|(w, _)| w.starts_with(starts))
            .unwrap_or_else(|| panic!("{starts}: {v:?}"))
            .1
    }

    #[test]
    fn each_target_is_judged_on_this_machines_numbers() {
        let s = summary_of((true, 2.0, Value::Null), "surfvib bench machine", false);
        let v = verdicts(&s);
        assert_eq!(judged(&v, "kernel, ns"), "-");
        assert_eq!(judged(&v, "kernel on AVX2"), "missed"); // 3.0 > 2.5
        assert_eq!(judged(&v, "plant in lockstep"), "met");
        assert_eq!(judged(&v, "`simulate`"), "missed"); // 0.89 < 0.9
        let first = "the whole `surfvib run --lockstep` command, a config's";
        assert_eq!(judged(&v, first), "missed");
        let repeat = "the whole `surfvib run --lockstep` command, a repeat";
        assert_eq!(judged(&v, repeat), "met");
        assert_eq!(
            judged(&v, "the same, a config's first run: post-run"),
            "met"
        );
        assert_eq!(judged(&v, "the same, a repeat"), "met");
        // Every row names a different target (the table keys rows by it).
        let mut whats: Vec<_> = v.iter().map(|(w, _)| w.clone()).collect();
        whats.sort();
        whats.dedup();
        assert_eq!(whats.len(), v.len(), "{v:?}");
        assert_eq!(judged(&v, "real time: tick compute"), "missed");
        assert_eq!(judged(&v, "real time: the sample"), "met"); // 2.9 <= 3.0
        assert_eq!(judged(&v, "memory: peak RSS"), "missed"); // 35 MB > 34 MB
        let rt = s["targets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["what"].as_str().unwrap().starts_with("real time: tick"))
            .unwrap();
        assert!(
            rt["measured"]
                .as_str()
                .unwrap()
                .contains("no cpuidle driver"),
            "{rt}"
        );
        assert_eq!(s["schema"], SCHEMA);
    }

    #[test]
    fn without_avx512_the_simd_target_is_not_measurable_and_says_how_avx2_scales() {
        let s = summary_of(
            (false, 1.2, json!("haltpoll")),
            "surfvib bench machine",
            true,
        );
        let v = verdicts(&s);
        assert_eq!(
            judged(&v, "kernel on AVX2"),
            "no AVX-512 here: not measurable"
        );
        assert_eq!(judged(&v, "real time: tick compute"), "met");
        assert_eq!(s["quick"], true);
    }

    #[test]
    fn the_table_has_a_column_per_machine_file_and_skips_other_files() {
        let dir =
            std::env::temp_dir().join(format!("surfvib-machines-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut a = summary_of(
            (true, 1.2, json!("acpi_idle")),
            "surfvib bench machine",
            false,
        );
        a["slug"] = json!("a-machine");
        a["provenance"]["cpu_kind"] = json!("cpu A");
        let mut b = summary_of(
            (false, 2.0, Value::Null),
            "surfvib bench machine --quick",
            true,
        );
        b["slug"] = json!("b-machine");
        b["provenance"]["cpu_kind"] = json!("cpu B");
        record(dir.as_path(), &a).unwrap();
        record(dir.as_path(), &b).unwrap();
        // Rewriting a kind replaces its file, not adds a column.
        record(dir.as_path(), &b).unwrap();
        std::fs::write(dir.as_path().join("notes.json"), "{\"schema\": \"other\"}").unwrap();
        std::fs::write(dir.as_path().join("README"), "not a machine").unwrap();
        let md_path = dir.as_path().join("machines.md");
        render(dir.as_path(), &md_path).unwrap();
        let md = std::fs::read_to_string(&md_path).unwrap();
        assert!(md.contains("| target | cpu A | cpu B (quick) |"), "{md}");
        let rt = md
            .lines()
            .find(|l| l.starts_with("| real time: tick compute"))
            .unwrap();
        assert!(
            rt.contains("acpi_idle") && rt.contains(": met |") && rt.ends_with(": missed |"),
            "{rt}"
        );
        let simd = md
            .lines()
            .find(|l| l.starts_with("| kernel on AVX2"))
            .unwrap();
        assert!(
            simd.contains("3.00 (3.60 against 1.20 ns): missed") && simd.contains("not measurable"),
            "{simd}"
        );
        assert_eq!(md.matches("- cpu ").count(), 2, "{md}");
        assert!(table(&[], Path::new("d")).contains("No machine has measured them yet."));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
