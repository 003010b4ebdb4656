//! `surfvib bench solver`: ns per node-step and real-time factor of the
//! solver from 1k to 50k nodes, for every friction model, at the paper's dt
//! (where the grid allows it) and at the default dt. The measurement is
//! `surfvib_plant::throughput`, shared with `cargo bench -p surfvib-plant`.
//! With `--baseline` each case also runs on the baseline copy of the node
//! loop (SSE2, two lanes) side by side with the detected one, so the gain
//! of the wider vectors is read off one run on one machine; `--all-simd`
//! runs every copy the CPU has, so on an AVX-512 machine the AVX2 copy's
//! time against the AVX-512 one's is measured on the same core at the same
//! clock (issue 13's "AVX2 no more than 2.5x AVX-512" is that ratio).

use serde_json::{json, Value};
use surfvib_plant::model::solver::Simd;
use surfvib_plant::throughput::{self, Measurement, Work, PAPER_DT};
use surfvib_shared::{errln, out};

use super::f64_of as f;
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
    /// loop, side by side with the detected one, and show both and their ratio.
    #[arg(long)]
    pub baseline: bool,
    /// Time every case on every compiled copy of the node loop the CPU
    /// runs (AVX-512, AVX2, baseline SSE2), side by side, and show each
    /// copy's time and AVX2's over AVX-512's.
    #[arg(long)]
    pub all_simd: bool,
}

/// Most AVX2 time per node-step over AVX-512's, same core and clock, for
/// the default friction law (issue 13).
pub const AVX2_OVER_AVX512_TARGET: f64 = 2.5;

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
    if args.all_simd {
        command.push_str(" --all-simd");
    }
    let copies = if args.all_simd {
        Simd::available()
    } else if args.baseline && simd != Simd::Baseline {
        vec![simd, Simd::Baseline]
    } else {
        vec![simd]
    };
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
        rows.push(throughput::measure_side_by_side(case, work, &copies).map_err(CliError::failed)?);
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

/// The JSON report: provenance, settings and one row per case: the
/// detected copy's numbers, plus the other copies' times and ratios when
/// they were measured (`rows[i][0]` is the detected copy).
pub fn report(command: &str, rows: &[Vec<Measurement>], work: Work, simd: Simd) -> Value {
    let rows: Vec<Value> = rows
        .iter()
        .filter_map(|copies| {
            let m = copies.first()?;
            let of = |s: Simd| copies.iter().find(|c| c.simd == s);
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
            if let Some(b) = of(Simd::Baseline).filter(|_| m.simd != Simd::Baseline) {
                row["baseline_ns_per_node_step"] = json!(b.ns_per_node_step);
                row["speedup_over_baseline"] = json!(b.ns_per_node_step / m.ns_per_node_step);
            }
            if let (Some(a2), Some(a5)) = (of(Simd::Avx2), of(Simd::Avx512)) {
                if m.simd == Simd::Avx512 {
                    row["avx2_ns_per_node_step"] = json!(a2.ns_per_node_step);
                    row["avx2_over_avx512"] = json!(a2.ns_per_node_step / a5.ns_per_node_step);
                }
            }
            Some(row)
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

/// A real-time factor to three significant digits (0.1x needs them as much as 262x).
fn rtf(x: f64) -> String {
    match x {
        x if x >= 100.0 => format!("{x:.0}"),
        x if x >= 10.0 => format!("{x:.1}"),
        x if x >= 1.0 => format!("{x:.2}"),
        x => format!("{x:.3}"),
    }
}

/// Optional column pairs: (JSON key, its ratio's key, text heads,
/// markdown heads). A pair is shown when any case has it.
const EXTRA: [(&str, &str, [&str; 2], [&str; 2]); 2] = [
    (
        "baseline_ns_per_node_step",
        "speedup_over_baseline",
        ["baseline ns", "x faster"],
        ["baseline ns per node-step", "x faster than baseline"],
    ),
    (
        "avx2_ns_per_node_step",
        "avx2_over_avx512",
        ["AVX2 ns", "AVX2/512"],
        ["AVX2 ns per node-step", "AVX2 / AVX-512 time"],
    ),
];

/// The optional column pairs this report carries.
fn extras(report: &Value) -> Vec<usize> {
    (0..EXTRA.len())
        .filter(|&i| {
            report["cases"]
                .as_array()
                .is_some_and(|c| c.iter().any(|r| r.get(EXTRA[i].0).is_some()))
        })
        .collect()
}

/// The cells of one table row: friction, nodes, dt asked, dt, ns, x real
/// time, note, then each optional pair shown.
fn cells(r: &Value, extras: &[usize]) -> Vec<String> {
    let mut c = vec![
        r["friction"].as_str().unwrap_or("?").to_string(),
        r["nodes"].to_string(),
        r["dt_requested"].as_str().unwrap_or("?").to_string(),
        format!("{:.3e}", f(&r["dt_s"])),
        format!("{:.2}", f(&r["ns_per_node_step"])),
        rtf(f(&r["realtime_factor"])),
        r["note"].as_str().unwrap_or("").to_string(),
    ];
    for &i in extras {
        let (ns, ratio, ..) = EXTRA[i];
        for key in [ns, ratio] {
            c.push(r.get(key).map_or("-".into(), |v| format!("{:.2}", f(v))));
        }
    }
    c
}

fn cases<'a>(report: &'a Value, extras: &'a [usize]) -> impl Iterator<Item = Vec<String>> + 'a {
    report["cases"]
        .as_array()
        .into_iter()
        .flatten()
        .map(move |r| cells(r, extras))
}

/// What the copies side by side say for the default friction law: the
/// AVX2-over-AVX-512 target where both ran, else, on a CPU without
/// AVX-512, that it is not measurable there and how AVX2 scales over the
/// 2-lane baseline instead. `None` without the other copies.
fn avx2_target(report: &Value) -> Option<String> {
    let default = throughput::friction_name(
        surfvib_shared::config::Config::paper_default()
            .friction
            .model,
    );
    let cases = report["cases"].as_array()?;
    let ratios = |key: &str| -> Vec<(String, f64)> {
        cases
            .iter()
            .filter(|r| r["friction"] == default)
            .filter_map(|r| {
                let x = r.get(key)?.as_f64()?;
                let at = format!(
                    "{} nodes {} dt",
                    r["nodes"],
                    r["dt_requested"].as_str().unwrap_or("?")
                );
                Some((at, x))
            })
            .collect()
    };
    let list = |v: &[(String, f64)]| {
        v.iter()
            .map(|(at, x)| format!("{at} {x:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let avx2 = ratios("avx2_over_avx512");
    if !avx2.is_empty() {
        let worst = avx2.iter().map(|(_, x)| *x).fold(f64::NAN, f64::max);
        return Some(format!(
            "AVX2 against AVX-512 on the same core and clock, the default friction law ({default}): time per node-step {} (target <= {AVX2_OVER_AVX512_TARGET}; 8 lanes against 4, so 2 where the arithmetic is the limit, less where memory is): {}",
            list(&avx2),
            if worst <= AVX2_OVER_AVX512_TARGET { "met" } else { "missed" }
        ));
    }
    // Without AVX-512 the copies `--all-simd` runs are AVX2 and the
    // baseline, as with `--baseline`: the same measurement, the same words.
    let over_baseline = ratios("speedup_over_baseline");
    if report["simd"] == "Avx2" && !over_baseline.is_empty() {
        return Some(format!(
            "This CPU has no AVX-512, so AVX2 against AVX-512 at the same clock (target <= {AVX2_OVER_AVX512_TARGET}) is not measurable here; run `surfvib bench solver --all-simd` on one that has it. How the kernel scales with lanes here, the default friction law ({default}): AVX2 (4 lanes) is faster than the baseline SSE2 copy (2 lanes) by {}",
            list(&over_baseline)
        ));
    }
    None
}

/// The text table printed by default.
fn text(report: &Value) -> String {
    let mut out = format!(
        "solver throughput, {} (median of {} repetitions, one core, {})\n",
        report["well"].as_str().unwrap_or("?"),
        report["repetitions"],
        report["simd"].as_str().unwrap_or("?")
    );
    let extras = extras(report);
    let line = |c: &[String]| {
        let extra: String = c[7..].iter().map(|x| format!("{x:>12} ")).collect();
        format!(
            "{:<13} {:>7} {:>8} {:>11} {:>14} {:>12}  {extra} {}\n",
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
    for &i in &extras {
        head.extend(EXTRA[i].2);
    }
    out.push_str(&line(
        &head.iter().map(|h| h.to_string()).collect::<Vec<_>>(),
    ));
    for c in cases(report, &extras) {
        out.push_str(&line(&c));
    }
    if let Some(t) = avx2_target(report) {
        out.push_str(&format!("{t}\n"));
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
    let extras = extras(report);
    let mut head = vec![
        "friction",
        "nodes",
        "dt asked",
        "dt (s)",
        "ns per node-step",
        "x real time",
        "note",
    ];
    let mut rule = String::from("|---|---:|---|---:|---:|---:|---|");
    for &i in &extras {
        head.extend(EXTRA[i].3);
        rule.push_str("---:|---:|");
    }
    out.push_str(&format!("| {} |\n{rule}\n", head.join(" | ")));
    for c in cases(report, &extras) {
        out.push_str(&format!("| {} |\n", c.join(" | ")));
    }
    if let Some(t) = avx2_target(report) {
        out.push_str(&format!("\n{t}.\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_plant::throughput::{Case, Step};
    use surfvib_shared::config::FrictionModel;

    fn m(simd: Simd, ns: f64) -> Measurement {
        Measurement {
            case: Case {
                friction: FrictionModel::Elastoplastic,
                nodes: 1000,
                step: Step::Default,
            },
            nodes: 1000,
            dx_m: 4.2,
            dt_s: 5e-4,
            stability_limit_s: 8e-4,
            paper_dt_unstable: false,
            ns_per_node_step: ns,
            realtime_factor: 1.0,
            repetitions: 1,
            steps: 10,
            simd,
        }
    }

    fn all_simd(rows: &[Vec<Measurement>], simd: Simd) -> Value {
        report("surfvib bench solver --all-simd", rows, Work::QUICK, simd)
    }

    #[test]
    fn the_avx2_ratio_is_judged_against_its_target() {
        let rows = [vec![
            m(Simd::Avx512, 1.0),
            m(Simd::Avx2, 1.6),
            m(Simd::Baseline, 3.0),
        ]];
        let r = all_simd(&rows, Simd::Avx512);
        let case = &r["cases"][0];
        assert_eq!(f(&case["avx2_over_avx512"]), 1.6);
        assert_eq!(f(&case["speedup_over_baseline"]), 3.0);
        let md = markdown(&r);
        assert!(
            md.contains("| AVX2 ns per node-step | AVX2 / AVX-512 time |"),
            "{md}"
        );
        assert!(
            md.contains("1000 nodes default dt 1.60 (target <= 2.5"),
            "{md}"
        );
        assert!(md.contains("): met."), "{md}");
        let slow = [vec![m(Simd::Avx512, 1.0), m(Simd::Avx2, 2.6)]];
        let r = all_simd(&slow, Simd::Avx512);
        assert!(text(&r).contains("): missed"), "{}", text(&r));
    }

    #[test]
    fn without_avx512_the_ratio_is_said_to_be_unmeasurable() {
        let rows = [vec![m(Simd::Avx2, 2.0), m(Simd::Baseline, 3.0)]];
        let r = all_simd(&rows, Simd::Avx2);
        assert!(r["cases"][0].get("avx2_over_avx512").is_none());
        let t = text(&r);
        assert!(t.contains("not measurable here"), "{t}");
        assert!(t.contains("1000 nodes default dt 1.50"), "{t}");
        // Only the detected copy: no ratio, no sentence.
        let one = [vec![m(Simd::Avx2, 2.0)]];
        let r = report("surfvib bench solver", &one, Work::QUICK, Simd::Avx2);
        assert!(avx2_target(&r).is_none());
        assert!(!markdown(&r).contains("baseline ns"));
    }
}
