//! `surfvib bench solver`: ns per node-step and real-time factor of the
//! solver from 1k to 50k nodes, for every friction model, at the paper's dt
//! (where the grid allows it) and at the default dt. The measurement is
//! `surfvib_plant::throughput`, shared with `cargo bench -p surfvib-plant`.
//! With `--baseline` each case also runs on the baseline copy of the node
//! loop (SSE2, two lanes) right after the detected one, so the gain of the
//! wider vectors is read off one run on one machine.

use serde_json::{json, Value};
use surfvib_plant::model::solver::Simd;
use surfvib_plant::throughput::{self, Measurement, Work, PAPER_DT};
use surfvib_shared::{errln, out};

use super::{provenance, provenance_line};
use crate::error::{CliError, CliResult};
use crate::output::print_json;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Print a markdown section (provenance line and table).
    #[arg(long, conflicts_with = "json")]
    pub markdown: bool,
    /// Short run: fewer, shorter repetitions (numbers are noisier).
    #[arg(long)]
    pub quick: bool,
    /// Grid sizes to run, comma-separated node counts (default 1000,5000,20000,50000).
    #[arg(long, value_delimiter = ',')]
    pub nodes: Vec<usize>,
    /// Friction models to run, comma-separated: elastoplastic, paper, dahl, lugre, coulomb (default all).
    #[arg(long, value_delimiter = ',')]
    pub friction: Vec<String>,
    /// Also time every case on the baseline (SSE2, 2-lane) copy of the node
    /// loop, right after the detected one, and show both and their ratio.
    #[arg(long)]
    pub baseline: bool,
}

/// Smallest and largest grid accepted (the paper's well is 4200 m long).
const NODES_RANGE: (usize, usize) = (10, 1_000_000);

pub fn run(args: Args) -> CliResult {
    let nodes = if args.nodes.is_empty() {
        throughput::NODES.to_vec()
    } else {
        args.nodes.clone()
    };
    if let Some(bad) = nodes
        .iter()
        .find(|&&n| !(NODES_RANGE.0..=NODES_RANGE.1).contains(&n))
    {
        return Err(CliError::usage(format!(
            "--nodes {bad} is not allowed: use node counts from {} to {}",
            NODES_RANGE.0, NODES_RANGE.1
        )));
    }
    let mut wanted = Vec::new();
    for name in &args.friction {
        match throughput::FRICTION.iter().find(|(_, n)| n == name) {
            Some((m, _)) => wanted.push(*m),
            None => {
                let names: Vec<&str> = throughput::FRICTION.iter().map(|(_, n)| *n).collect();
                return Err(CliError::usage(format!(
                    "--friction {name:?} is not allowed: use {}",
                    names.join(", ")
                )));
            }
        }
    }
    let work = if args.quick { Work::QUICK } else { Work::FULL };
    let simd = Simd::detect();
    let mut command = String::from("surfvib bench solver");
    if args.quick {
        command.push_str(" --quick");
    }
    if !args.nodes.is_empty() {
        command.push_str(&format!(" --nodes {}", join(&args.nodes)));
    }
    if !args.friction.is_empty() {
        command.push_str(&format!(" --friction {}", args.friction.join(",")));
    }
    if args.baseline {
        command.push_str(" --baseline");
    }
    let cases: Vec<_> = throughput::standard_cases(&nodes)
        .into_iter()
        .filter(|c| wanted.is_empty() || wanted.contains(&c.friction))
        .collect();
    let mut rows = Vec::with_capacity(cases.len());
    for (i, case) in cases.iter().enumerate() {
        errln!(
            "bench solver: case {}/{}: {} nodes, {}, {} dt",
            i + 1,
            cases.len(),
            case.nodes,
            throughput::friction_name(case.friction),
            case.step.name()
        );
        let detected = throughput::measure(case, work, simd).map_err(CliError::failed)?;
        let baseline = if args.baseline {
            Some(throughput::measure(case, work, Simd::Baseline).map_err(CliError::failed)?)
        } else {
            None
        };
        rows.push((detected, baseline));
    }
    let report = report(&command, &rows, work, simd);
    if args.json {
        print_json(&report);
    } else if args.markdown {
        out!("{}", markdown(&report));
    } else {
        out!("{}", text(&report));
    }
    Ok(std::process::ExitCode::SUCCESS)
}

fn join(v: &[usize]) -> String {
    v.iter().map(usize::to_string).collect::<Vec<_>>().join(",")
}

/// The JSON report: provenance, settings and one row per case (with the
/// baseline copy's time and the ratio when it was measured).
pub fn report(
    command: &str,
    rows: &[(Measurement, Option<Measurement>)],
    work: Work,
    simd: Simd,
) -> Value {
    let rows: Vec<Value> = rows
        .iter()
        .map(|(m, baseline)| {
            let mut row = json!({
                "friction": throughput::friction_name(m.case.friction),
                "dt_requested": m.case.step.name(),
                "nodes": m.nodes,
                "dx_m": m.dx_m,
                "dt_s": m.dt_s,
                "stability_limit_s": m.stability_limit_s,
                "paper_dt_unstable": m.paper_dt_unstable,
                "ns_per_node_step": m.ns_per_node_step,
                "realtime_factor": m.realtime_factor,
                "steps_per_repetition": m.steps,
                "note": m.dt_note(),
            });
            if let Some(b) = baseline {
                row["baseline_ns_per_node_step"] = json!(b.ns_per_node_step);
                row["speedup_over_baseline"] = json!(b.ns_per_node_step / m.ns_per_node_step);
            }
            row
        })
        .collect();
    json!({
        "provenance": provenance(command),
        "well": "the paper's 4200 m well (embedded default config), 20 kN at 10 Hz",
        "paper_dt_s": PAPER_DT,
        "repetitions": work.reps,
        "node_steps_per_repetition": work.node_steps_per_rep,
        "statistic": "median of the repetitions, one core",
        "simd": format!("{simd:?}"),
        "cases": rows,
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// A real-time factor to three significant digits (0.1x needs them as much as 262x).
fn rtf(x: f64) -> String {
    match x {
        x if x >= 100.0 => format!("{x:.0}"),
        x if x >= 10.0 => format!("{x:.1}"),
        x if x >= 1.0 => format!("{x:.2}"),
        x => format!("{x:.3}"),
    }
}

/// The cells of one table row: friction, nodes, dt asked, dt, ns, x real
/// time, note, then the baseline's ns and the ratio if measured.
fn cells(r: &Value) -> Vec<String> {
    let mut c = vec![
        r["friction"].as_str().unwrap_or("?").to_string(),
        r["nodes"].to_string(),
        r["dt_requested"].as_str().unwrap_or("?").to_string(),
        format!("{:.3e}", f(&r["dt_s"])),
        format!("{:.2}", f(&r["ns_per_node_step"])),
        rtf(f(&r["realtime_factor"])),
        r["note"].as_str().unwrap_or("").to_string(),
    ];
    if r.get("baseline_ns_per_node_step").is_some() {
        c.push(format!("{:.2}", f(&r["baseline_ns_per_node_step"])));
        c.push(format!("{:.2}", f(&r["speedup_over_baseline"])));
    }
    c
}

fn cases(report: &Value) -> impl Iterator<Item = Vec<String>> + '_ {
    report["cases"].as_array().into_iter().flatten().map(cells)
}

/// Whether the report carries the baseline columns.
fn has_baseline(report: &Value) -> bool {
    report["cases"].as_array().is_some_and(|c| {
        c.iter()
            .any(|r| r.get("baseline_ns_per_node_step").is_some())
    })
}

/// The text table printed by default.
fn text(report: &Value) -> String {
    let mut out = format!(
        "solver throughput, {} (median of {} repetitions, one core, {})\n",
        report["well"].as_str().unwrap_or("?"),
        report["repetitions"],
        report["simd"].as_str().unwrap_or("?")
    );
    let baseline = has_baseline(report);
    let line = |c: &[String]| {
        let extra = if baseline {
            format!("{:>12} {:>9}  ", c[7], c[8])
        } else {
            String::new()
        };
        format!(
            "{:<13} {:>7} {:>8} {:>11} {:>14} {:>12}  {extra}{}\n",
            c[0], c[1], c[2], c[3], c[4], c[5], c[6]
        )
    };
    let mut head = vec![
        "friction",
        "nodes",
        "dt asked",
        "dt (s)",
        "ns/node-step",
        "x real time",
        "note",
    ];
    if baseline {
        head.extend(["baseline ns", "x faster"]);
    }
    out.push_str(&line(
        &head.iter().map(|h| h.to_string()).collect::<Vec<_>>(),
    ));
    for c in cases(report) {
        out.push_str(&line(&c));
    }
    out.push_str(&format!("{}\n", provenance_line(&report["provenance"])));
    out
}

/// A markdown section of a `bench solver --json` report: the provenance
/// line and the table.
pub fn markdown(report: &Value) -> String {
    let mut out = format!(
        "{}\n\nSolver throughput on {}; median of {} repetitions on one core ({}). \
         The paper's dt ({PAPER_DT:e} s) is used where the grid is stable with it; \
         finer grids run at the default dt and say so.\n\n",
        provenance_line(&report["provenance"]),
        report["well"].as_str().unwrap_or("?"),
        report["repetitions"],
        report["simd"].as_str().unwrap_or("?")
    );
    if has_baseline(report) {
        out.push_str(
            "| friction | nodes | dt asked | dt (s) | ns per node-step | x real time | note \
             | baseline ns per node-step | x faster than baseline |\n",
        );
        out.push_str("|---|---:|---|---:|---:|---:|---|---:|---:|\n");
    } else {
        out.push_str(
            "| friction | nodes | dt asked | dt (s) | ns per node-step | x real time | note |\n",
        );
        out.push_str("|---|---:|---|---:|---:|---:|---|\n");
    }
    for c in cases(report) {
        out.push_str(&format!("| {} |\n", c.join(" | ")));
    }
    out
}
