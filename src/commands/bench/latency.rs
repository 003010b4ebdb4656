//! `surfvib bench latency`: how long the real payloads take between two
//! processes over iceoryx2 (busy-poll and event-driven), over Unix
//! socket and UDP loopback baselines and through the Modbus TCP device, and how late the plant's ticks wake
//! and how long they compute at 1 kHz and 10 kHz, with and without the spin
//! guard.
//!
//! Each transport: the bench process plays the plant and sends a
//! `PlantSample` every `--interval-us` on an absolute schedule; a peer
//! process (this executable, re-run with hidden `--peer` flags) answers each
//! with a `Command` at once. The peer measures the sample's one-way latency,
//! the bench the command's and the round trip; the first [`WARMUP`]
//! exchanges are not counted. Ticks: [`ticks`].

mod modbus;
mod ticks;
mod transport;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{ExitCode, Stdio};
use surfvib_shared::{errln, out};

use serde_json::{json, Value};
use surfvib_plant::rt::clock::{now_ns, sleep_until};
use surfvib_plant::rt::metrics::Latency;
use surfvib_plant::setup::WakeLatency;
use surfvib_shared::flags::{non_negative, positive};
use surfvib_shared::wire::FLAG_FINAL;

pub use ticks::{run_loop, TickCase, TickRun};
pub use transport::Transport;

use super::{provenance, provenance_line};
use crate::error::{CliError, CliResult};
use crate::output::{prepare_dir, print_json, write_text};

/// Exchanges before the counted ones (page faults, caches, first wake-ups).
pub const WARMUP: u64 = 100;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON (with provenance).
    #[arg(long)]
    pub json: bool,
    /// Print a markdown section (provenance line and tables).
    #[arg(long, conflicts_with = "json")]
    pub markdown: bool,
    /// Write the .hgrm percentile files here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Counted exchanges per transport.
    #[arg(long, default_value_t = 10_000)]
    pub samples: u64,
    /// Time between two samples, us.
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    pub interval_us: f64,
    /// Wall time of each tick run, s.
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Spin guard of the "with spin guard" tick runs, us.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub spin_us: f64,
    /// Give the exchanges `surfvib run`'s real-time setup: the plant side
    /// locked in memory, SCHED_FIFO 80 and pinned to the last CPU, the peer
    /// pinned to the one before. Off by default: on a 2-vCPU VM the pinned
    /// peer's wake-ups cost an idle vCPU's wake-up each (tens of us).
    #[arg(long)]
    pub rt: bool,
    /// Peer process: answer samples over this transport (internal).
    #[arg(long, hide = true)]
    pub peer: Option<String>,
    /// Peer process: where to connect (internal).
    #[arg(long, hide = true)]
    pub peer_addr: Option<String>,
    /// Peer process: the CPU to pin itself to (internal).
    #[arg(long, hide = true)]
    pub peer_cpu: Option<usize>,
}

/// Every histogram the bench measured, for reports and plots.
pub struct Measured {
    pub transports: Vec<Exchange>,
    /// The real-time setup of the exchanges' plant side and peer, in words.
    pub transport_setup: Vec<String>,
    pub ticks: Vec<TickRun>,
}

/// One transport's histograms (ns).
pub struct Exchange {
    pub transport: Transport,
    /// Plant -> controller, measured by the peer.
    pub sample: Latency,
    /// Controller -> plant.
    pub command: Latency,
    /// Sample sent -> its command received.
    pub round_trip: Latency,
}

/// What the bench runs.
#[derive(Debug, Clone)]
pub struct Plan {
    pub samples: u64,
    pub interval_ns: u64,
    pub tick_duration_s: f64,
    pub tick_cases: Vec<TickCase>,
    /// `--rt`: the exchanges get the run's real-time setup.
    pub rt: bool,
}

pub fn run(args: Args) -> CliResult {
    if let Some(t) = &args.peer {
        return peer(t, args.peer_addr.as_deref().unwrap_or(""), args.peer_cpu);
    }
    if args.samples == 0 {
        return Err(CliError::usage(
            "--samples 0 is not allowed: it must be a whole number of exchanges >= 1",
        ));
    }
    if args.samples > MAX_SAMPLES {
        return Err(CliError::usage(format!(
            "--samples {} is not allowed: use 1 to {MAX_SAMPLES} exchanges",
            args.samples
        )));
    }
    let interval = positive("interval-us", args.interval_us, "us").map_err(CliError::usage)?;
    if interval > 1e6 {
        return Err(CliError::usage(format!(
            "--interval-us {} is not allowed: use at most 1000000 us (one exchange a second)",
            surfvib_shared::flags::shown(interval)
        )));
    }
    let duration = positive("duration", args.duration, "s").map_err(CliError::usage)?;
    if duration > 3600.0 {
        return Err(CliError::usage(format!(
            "--duration {} is not allowed: use at most 3600 s per tick run",
            surfvib_shared::flags::shown(duration)
        )));
    }
    let spin = non_negative("spin-us", args.spin_us, "us").map_err(CliError::usage)?;
    let out = args.out.as_deref().map(prepare_dir).transpose()?;
    let plan = Plan {
        samples: args.samples,
        interval_ns: (interval * 1e3).round().max(1.0) as u64,
        tick_duration_s: duration,
        rt: args.rt,
        tick_cases: [1_000.0, 10_000.0]
            .into_iter()
            .flat_map(|rate_hz| {
                [0.0, spin * 1e-6].map(|spin_guard_s| TickCase {
                    rate_hz,
                    spin_guard_s,
                    // What the plant holds in real time.
                    wake_latency_us: WakeLatency::bound_us(None, false),
                })
            })
            .collect(),
    };
    let command = format!(
        "surfvib bench latency --samples {} --interval-us {} --duration {} --spin-us {}{}",
        args.samples,
        args.interval_us,
        args.duration,
        args.spin_us,
        if args.rt { " --rt" } else { "" }
    );
    let measured = measure(&plan).map_err(CliError::failed)?;
    let mut report = report(&command, &plan, &measured);
    if let Some(dir) = &out {
        report["files"] = json!(write_hgrm(dir, &measured)?);
        report["plots"] = json!(write_plots(dir, &measured));
    }
    if args.json {
        print_json(&report);
    } else if args.markdown {
        out!("{}", markdown(&report));
    } else {
        out!("{}", text(&report));
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs every transport, then every tick case.
pub fn measure(plan: &Plan) -> Result<Measured, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    quiet_iceoryx2();
    // With `--rt` the plant side and the peer get what `surfvib run` gives
    // the plant's tick thread and the controller in real time; in a thread
    // of its own either way, so the rest of this process keeps the normal
    // scheduler.
    let cpus = surfvib_plant::rt::os::cpus();
    let peer_cpu = (plan.rt && cpus >= 2).then(|| cpus - 2);
    let (transports, transport_setup) = std::thread::scope(|s| {
        s.spawn(|| -> Result<(Vec<Exchange>, Vec<String>), String> {
            let setup = if plan.rt {
                surfvib_plant::rt::os::request(
                    true,
                    Some(PLANT_FIFO_PRIORITY),
                    Some(cpus - 1),
                    WakeLatency::bound_us(None, false),
                )
            } else {
                surfvib_plant::rt::os::RtSetup::none(
                    "normal scheduler, not pinned, memory not locked (--rt not given)",
                )
            };
            let mut lines: Vec<String> = setup
                .lines
                .iter()
                .map(|l| format!("plant side: {l}"))
                .collect();
            let mut transports = Vec::new();
            for t in transport::ALL {
                errln!(
                    "bench latency: {} ({} exchanges)",
                    t.name(),
                    plan.samples + WARMUP
                );
                let (e, peer_setup) =
                    exchange(&exe, t, plan, peer_cpu).map_err(|e| format!("{}: {e}", t.name()))?;
                transports.push(e);
                if lines.len() == setup.lines.len() {
                    lines.extend(peer_setup.into_iter().map(|l| format!("peer: {l}")));
                }
            }
            Ok((transports, lines))
        })
        .join()
        .map_err(|_| "the exchange thread panicked".to_string())?
    })?;
    let mut runs = Vec::new();
    for &case in &plan.tick_cases {
        errln!(
            "bench latency: ticks at {} Hz, spin guard {:.0} us, {} s",
            case.rate_hz,
            case.spin_guard_s * 1e6,
            plan.tick_duration_s
        );
        runs.push(ticks::run(case, plan.tick_duration_s)?);
    }
    Ok(Measured {
        transports,
        transport_setup,
        ticks: runs,
    })
}

/// Most exchanges per transport (`--samples`): the peer keeps one record
/// per sample until the end.
const MAX_SAMPLES: u64 = 10_000_000;

/// The plant's SCHED_FIFO priority in real time (`surfvib-plant`'s default).
const PLANT_FIFO_PRIORITY: i32 = 80;

/// One transport: starts the peer (pinned to `peer_cpu`), exchanges,
/// collects both sides; also returns the peer's real-time setup in words.
fn exchange(
    exe: &Path,
    t: Transport,
    plan: &Plan,
    peer_cpu: Option<usize>,
) -> Result<(Exchange, Vec<String>), String> {
    let listening = transport::Listening::open(t)?;
    // Once both ends are gone, the instance's files in /dev/shm go too
    // (iceoryx2 leaves a management file per instance behind).
    let release = |address: &str| {
        if matches!(t, Transport::IoxBusy | Transport::IoxEvent) {
            if let Ok(i) = surfvib_shared::ipc::Instance::new(address) {
                crate::run::release_shared_memory(&i);
            }
        }
    };
    let address = listening.address.clone();
    let mut child = std::process::Command::new(exe)
        .args(["bench", "latency", "--peer", t.name(), "--peer-addr"])
        .arg(&listening.address)
        .args(peer_cpu.map(|c| format!("--peer-cpu={c}")))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the peer {}: {e}", exe.display()))?;
    let total = WARMUP + plan.samples;
    let mut command = Latency::default();
    let mut round_trip = Latency::default();
    // Where messages carry no clock: each sample's send and its command's
    // arrival, for the peer's times to be joined with.
    let local = !t.carries_clocks();
    let mut own_times: Vec<(u64, u64)> = Vec::with_capacity(if local { total as usize } else { 0 });
    let result = listening.run(|end| -> Result<(), String> {
        let start = now_ns() + plan.interval_ns;
        for k in 0..total {
            sleep_until(start + k * plan.interval_ns, 0);
            let mut s = transport::sample(k, k + 1 == total);
            s.send_time_ns = now_ns();
            end.send(&s)?;
            let c = end.receive()?;
            let now = now_ns();
            if c.answers_tick != k {
                return Err(format!(
                    "the peer answered sample {} to sample {k}",
                    c.answers_tick
                ));
            }
            if local {
                own_times.push((s.send_time_ns, now));
            }
            if k >= WARMUP {
                if !local {
                    command.record(now.saturating_sub(c.send_time_ns));
                }
                round_trip.record(now.saturating_sub(c.sample_send_time_ns));
            }
        }
        Ok(())
    });
    if let Err(e) = result.and_then(|r| r) {
        let _ = child.kill();
        let out = child.wait_with_output();
        release(&address);
        let stderr = out
            .map(|o| String::from_utf8_lossy(&o.stderr).trim().to_string())
            .unwrap_or_default();
        return Err(if stderr.is_empty() {
            e
        } else {
            format!("{e} (peer: {stderr})")
        });
    }
    let out = child
        .wait_with_output()
        .map_err(|e| format!("waiting for the peer: {e}"))?;
    release(&address);
    if !out.status.success() {
        return Err(format!(
            "the peer failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let mut sample = Latency::default();
    let mut peer_setup = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        if let Some(l) = line.strip_prefix("setup ") {
            peer_setup.push(l.to_string());
            continue;
        }
        let fields: Option<Vec<u64>> = line.split(' ').map(|f| f.parse().ok()).collect();
        match (fields.as_deref(), local) {
            (Some(&[k, ns]), false) if k >= WARMUP => sample.record(ns),
            (Some(&[k, seen, sent]), true) if k >= WARMUP => {
                let &(sample_sent, command_seen) = own_times
                    .get(k as usize)
                    .ok_or_else(|| format!("the peer reported exchange {k}, never sent"))?;
                sample.record(seen.saturating_sub(sample_sent));
                command.record(command_seen.saturating_sub(sent));
            }
            (Some(&[_, _]), false) | (Some(&[_, _, _]), true) => {}
            _ => {
                return Err(format!(
                    "the peer printed {line:?}, not `tick ns`{}",
                    if local { " seen sent" } else { "" }
                ))
            }
        }
    }
    if sample.count() != plan.samples {
        return Err(format!(
            "the peer reported {} samples, {} were sent",
            sample.count(),
            plan.samples
        ));
    }
    Ok((
        Exchange {
            transport: t,
            sample,
            command,
            round_trip,
        },
        peer_setup,
    ))
}

/// The peer process: answers every sample at once until the final one,
/// then prints `tick one-way-ns` per sample on stdout.
fn peer(name: &str, address: &str, cpu: Option<usize>) -> CliResult {
    let t = Transport::from_name(name).ok_or_else(|| {
        CliError::usage(format!(
            "--peer {name:?} is not allowed: use one of {}",
            transport::ALL.map(Transport::name).join(", ")
        ))
    })?;
    quiet_iceoryx2();
    // The bench's own side holds the wake-up latency bound (it is the
    // whole machine's), as the plant does for a controller in a run.
    let setup = surfvib_plant::rt::os::request(false, None, cpu, None);
    // (tick, one-way ns), or where messages carry no clock (tick, seen at,
    // command sent at) for the bench to join with its own times.
    let mut seen: Vec<(u64, u64, u64)> = Vec::with_capacity(16_384);
    transport::connect(t, address, |end| -> Result<(), String> {
        loop {
            let s = end.receive()?;
            let now = now_ns();
            let mut c = transport::answer(&s);
            c.send_time_ns = now_ns();
            seen.push((s.tick, now.saturating_sub(s.send_time_ns), c.send_time_ns));
            end.send(&c)?;
            if s.flags & FLAG_FINAL != 0 {
                return Ok(());
            }
        }
    })
    .and_then(|r| r)
    .map_err(CliError::failed)?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for l in &setup.lines {
        writeln!(out, "setup {l}").map_err(|e| CliError::failed(format!("stdout: {e}")))?;
    }
    for (k, ns, sent) in seen {
        let line = if t.carries_clocks() {
            writeln!(out, "{k} {ns}")
        } else {
            writeln!(out, "{k} {ns} {sent}")
        };
        line.map_err(|e| CliError::failed(format!("stdout: {e}")))?;
    }
    out.flush()
        .map_err(|e| CliError::failed(format!("stdout: {e}")))?;
    Ok(ExitCode::SUCCESS)
}

/// Keeps iceoryx2's own log to errors (a peer's stderr is shown on failure).
fn quiet_iceoryx2() {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
}

/// min, avg, p50 .. p99.99, max (us) and the count of a histogram.
pub fn stats_us(l: &Latency) -> Value {
    let mut v = l.summary_us();
    v["min"] = json!(l.min_ns() as f64 / 1e3);
    v["avg"] = json!(l.mean_ns() / 1e3);
    v
}

fn tick_name(c: &TickCase) -> String {
    format!(
        "{}khz_{}",
        c.rate_hz / 1e3,
        if c.spin_guard_s > 0.0 {
            "spin"
        } else {
            "nospin"
        }
    )
}

/// Draws the percentile curves (one line per transport, one per tick case);
/// returns the files written. A picture that fails is reported and skipped:
/// the numbers are already in the report and the `.hgrm` files.
fn write_plots(dir: &Path, m: &Measured) -> Vec<String> {
    let transports =
        |pick: fn(&Exchange) -> &Latency| -> Vec<(&str, &hdrhistogram::Histogram<u64>)> {
            m.transports
                .iter()
                .filter(|e| !pick(e).histogram().is_empty())
                .map(|e| (e.transport.name(), pick(e).histogram()))
                .collect()
        };
    let tick_labels: Vec<String> = m
        .ticks
        .iter()
        .map(|r| {
            format!(
                "{:.0} kHz, spin guard {:.0} us",
                r.case.rate_hz / 1e3,
                r.case.spin_guard_s * 1e6
            )
        })
        .collect();
    let ticks: Vec<(&str, &hdrhistogram::Histogram<u64>)> = m
        .ticks
        .iter()
        .zip(&tick_labels)
        .filter(|(r, _)| !r.lateness.histogram().is_empty())
        .map(|(r, l)| (l.as_str(), r.lateness.histogram()))
        .collect();
    let pictures = [
        (
            "latency_round_trip",
            "Round trip: sample sent -> its command received",
            transports(|e| &e.round_trip),
        ),
        (
            "latency_sample_one_way",
            "One way: plant sample -> controller",
            transports(|e| &e.sample),
        ),
        (
            "ticks_lateness",
            "Plant tick lateness after the deadline",
            ticks,
        ),
    ];
    let mut files = Vec::new();
    for (stem, title, series) in pictures {
        match crate::plot::latency_percentiles(dir, stem, title, &series) {
            Ok(paths) => files.extend(
                paths
                    .iter()
                    .filter_map(|p| p.file_name())
                    .map(|n| n.to_string_lossy().into_owned()),
            ),
            Err(e) => errln!("surfvib bench latency: warning: plot {stem} not written: {e}"),
        }
    }
    files
}

/// Writes one `.hgrm` per histogram; returns the file names.
fn write_hgrm(dir: &Path, m: &Measured) -> Result<Vec<String>, CliError> {
    let mut files = Vec::new();
    let mut put = |name: String, l: &Latency| -> Result<(), CliError> {
        write_text(&dir.join(&name), &l.hgrm())?;
        files.push(name);
        Ok(())
    };
    for e in &m.transports {
        let n = e.transport.name();
        put(format!("latency_{n}_sample.hgrm"), &e.sample)?;
        put(format!("latency_{n}_command.hgrm"), &e.command)?;
        put(format!("latency_{n}_round_trip.hgrm"), &e.round_trip)?;
    }
    for r in &m.ticks {
        let n = tick_name(&r.case);
        put(format!("ticks_{n}_lateness.hgrm"), &r.lateness)?;
        put(format!("ticks_{n}_compute.hgrm"), &r.compute)?;
    }
    Ok(files)
}

/// The JSON report: provenance, what ran, and every statistic in us.
pub fn report(command: &str, plan: &Plan, m: &Measured) -> Value {
    let transports: Vec<Value> = m
        .transports
        .iter()
        .map(|e| {
            json!({
                "transport": e.transport.name(),
                "how": e.transport.describe(),
                "one_way_sample_us": stats_us(&e.sample),
                "one_way_command_us": stats_us(&e.command),
                "round_trip_us": stats_us(&e.round_trip),
            })
        })
        .collect();
    let ticks: Vec<Value> = m
        .ticks
        .iter()
        .map(|r| {
            json!({
                "name": tick_name(&r.case),
                "rate_hz": r.case.rate_hz,
                "tick_us": 1e6 / r.case.rate_hz,
                "spin_guard_us": (r.case.spin_guard_s * 1e9).round() / 1e3,
                "nodes": r.nodes,
                "dt_s": r.dt_s,
                "steps_per_tick": r.steps_per_tick,
                "ticks": r.ticks,
                "overruns": r.overruns,
                "overrun_fraction": r.overruns as f64 / r.ticks.max(1) as f64,
                "slipped_ticks": r.slipped_ticks,
                "lateness_us": stats_us(&r.lateness),
                "compute_us": stats_us(&r.compute),
                "rt_setup": r.rt_setup,
            })
        })
        .collect();
    json!({
        "provenance": provenance(command),
        "payloads": {
            "sample": "surfvib_shared::wire::PlantSample (plant -> controller)",
            "sample_bytes": std::mem::size_of::<surfvib_shared::wire::PlantSample>(),
            "command": "surfvib_shared::wire::Command (controller -> plant)",
            "command_bytes": std::mem::size_of::<surfvib_shared::wire::Command>(),
        },
        "samples_per_transport": plan.samples,
        "warmup_exchanges": WARMUP,
        "interval_us": plan.interval_ns as f64 / 1e3,
        "tick_run_s": plan.tick_duration_s,
        "transports": transports,
        "transport_setup": m.transport_setup,
        "ticks": ticks,
        "overrun_rule": "a tick whose work ends after the next tick's deadline",
    })
}

fn us(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x >= 100.0 => format!("{x:.0}"),
        Some(x) if x >= 10.0 => format!("{x:.1}"),
        Some(x) => format!("{x:.2}"),
        None => "?".into(),
    }
}

const PCTS: [(&str, &str); 6] = [
    ("p50", "p50"),
    ("p90", "p90"),
    ("p99", "p99"),
    ("p999", "p99.9"),
    ("p9999", "p99.99"),
    ("max", "max"),
];

/// Rows of the transport table: transport, direction, percentiles.
fn transport_rows(report: &Value) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for t in report["transports"].as_array().into_iter().flatten() {
        for (key, what) in [
            ("one_way_sample_us", "sample, one way"),
            ("one_way_command_us", "command, one way"),
            ("round_trip_us", "round trip"),
        ] {
            let mut row = vec![
                t["transport"].as_str().unwrap_or("?").to_string(),
                what.into(),
            ];
            row.extend(PCTS.iter().map(|(k, _)| us(&t[key][*k])));
            rows.push(row);
        }
    }
    rows
}

/// Rows of the tick table, cyclictest style.
fn tick_rows(report: &Value) -> Vec<Vec<String>> {
    report["ticks"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|r| {
            let l = &r["lateness_us"];
            let c = &r["compute_us"];
            vec![
                format!("{}", r["rate_hz"].as_f64().unwrap_or(0.0)),
                us(&r["spin_guard_us"]),
                r["steps_per_tick"].to_string(),
                r["ticks"].to_string(),
                us(&l["min"]),
                us(&l["avg"]),
                us(&l["p99"]),
                us(&l["p999"]),
                us(&l["max"]),
                us(&c["avg"]),
                us(&c["p99"]),
                us(&c["max"]),
                format!(
                    "{} ({:.2}%)",
                    r["overruns"],
                    r["overrun_fraction"].as_f64().unwrap_or(0.0) * 100.0
                ),
            ]
        })
        .collect()
}

const TICK_HEAD: [&str; 13] = [
    "rate (Hz)",
    "spin (us)",
    "steps/tick",
    "ticks",
    "late min",
    "late avg",
    "late p99",
    "late p99.9",
    "late max",
    "compute avg",
    "compute p99",
    "compute max",
    "overruns",
];

fn transport_head() -> Vec<String> {
    let mut h = vec!["transport".to_string(), "what".to_string()];
    h.extend(PCTS.iter().map(|(_, n)| n.to_string()));
    h
}

fn plain_table(head: &[String], rows: &[Vec<String>]) -> String {
    let widths: Vec<usize> = (0..head.len())
        .map(|i| {
            rows.iter()
                .map(|r| r[i].len())
                .chain([head[i].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[String]| {
        let mut s = String::new();
        for (i, c) in cells.iter().enumerate() {
            if i < 2 {
                s.push_str(&format!("{c:<w$}  ", w = widths[i]));
            } else {
                s.push_str(&format!("{c:>w$}  ", w = widths[i]));
            }
        }
        s.trim_end().to_string() + "\n"
    };
    let mut out = line(head);
    for r in rows {
        out.push_str(&line(r));
    }
    out
}

fn md_table(head: &[String], rows: &[Vec<String>], left: usize) -> String {
    let mut out = format!("| {} |\n|", head.join(" | "));
    for i in 0..head.len() {
        out.push_str(if i < left { "---|" } else { "---:|" });
    }
    out.push('\n');
    for r in rows {
        out.push_str(&format!("| {} |\n", r.join(" | ")));
    }
    out
}

fn rt_note(report: &Value) -> String {
    report["ticks"][0]["rt_setup"]
        .as_array()
        .map(|l| {
            l.iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join("; ")
        })
        .unwrap_or_default()
}

/// The text tables printed by default.
fn text(report: &Value) -> String {
    let mut out = format!(
        "transport latency, us ({} exchanges per transport after {} warm-up, one every {} us; payloads {} and {} bytes)\n",
        report["samples_per_transport"],
        report["warmup_exchanges"],
        us(&report["interval_us"]),
        report["payloads"]["sample_bytes"],
        report["payloads"]["command_bytes"]
    );
    out.push_str(&plain_table(&transport_head(), &transport_rows(report)));
    out.push_str(&format!(
        "\nplant tick lateness and compute, us ({} s per run; {})\n",
        report["tick_run_s"],
        rt_note(report)
    ));
    let head: Vec<String> = TICK_HEAD.iter().map(|s| s.to_string()).collect();
    out.push_str(&plain_table(&head, &tick_rows(report)));
    if let Some(files) = report["files"].as_array() {
        out.push_str(&format!("\n{} .hgrm files written\n", files.len()));
    }
    out.push_str(&format!("{}\n", provenance_line(&report["provenance"])));
    out
}

/// A markdown section of a `bench latency --json` report: the provenance
/// line and both tables.
pub fn markdown(report: &Value) -> String {
    let mut out = format!(
        "{}\n\nTransport latency between two processes, in us: {} exchanges per transport \
         (after {} warm-up), one every {} us; the real payloads (`PlantSample`, {} bytes; \
         `Command`, {} bytes) over every transport but modbus-tcp, which moves the device's \
         registers (a read of all 23 input registers, a write of the 6 holding registers). \
         Real-time setup: {}.\n\n",
        provenance_line(&report["provenance"]),
        report["samples_per_transport"],
        report["warmup_exchanges"],
        us(&report["interval_us"]),
        report["payloads"]["sample_bytes"],
        report["payloads"]["command_bytes"],
        report["transport_setup"]
            .as_array()
            .map(|l| l
                .iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join("; "))
            .unwrap_or_default()
    );
    out.push_str(&md_table(&transport_head(), &transport_rows(report), 2));
    out.push_str(&format!(
        "\nPlant tick lateness (wake-up after the absolute deadline, as cyclictest reports it) and \
         compute time, in us; {} s per run; an overrun is a tick whose work ends after the next \
         deadline. Real-time setup: {}.\n\n",
        report["tick_run_s"],
        rt_note(report)
    ));
    let head: Vec<String> = TICK_HEAD.iter().map(|s| s.to_string()).collect();
    out.push_str(&md_table(&head, &tick_rows(report), 0));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(scale: u64) -> Latency {
        let mut l = Latency::default();
        for i in 1..=1000 {
            l.record(i * scale);
        }
        l
    }

    #[test]
    fn markdown_has_provenance_and_every_row() {
        let plan = Plan {
            samples: 1000,
            interval_ns: 1_000_000,
            tick_duration_s: 1.0,
            tick_cases: vec![],
            rt: false,
        };
        let m = Measured {
            transport_setup: vec!["plant side: test".into()],
            transports: transport::ALL
                .map(|transport| Exchange {
                    transport,
                    sample: filled(1000),
                    command: filled(2000),
                    round_trip: filled(3000),
                })
                .into(),
            ticks: vec![],
        };
        let r = report("surfvib bench latency --samples 1000", &plan, &m);
        let t = &r["transports"][0];
        assert_eq!(t["round_trip_us"]["count"], 1000);
        assert!((t["round_trip_us"]["max"].as_f64().unwrap() - 3000.0).abs() < 5.0);
        let md = markdown(&r);
        assert!(
            md.starts_with("Command: `surfvib bench latency --samples 1000`"),
            "{md}"
        );
        for name in transport::ALL.map(Transport::name) {
            assert_eq!(md.matches(&format!("| {name} |")).count(), 3, "{md}");
        }
        assert!(
            md.contains("| p50 | p90 | p99 | p99.9 | p99.99 | max |"),
            "{md}"
        );
        assert!(md.contains("| rate (Hz) |"), "{md}");
    }
}
