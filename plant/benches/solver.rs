//! Solver throughput: ns per node-step and real-time factor.
//!
//! `cargo bench -p surfvib-plant` (add `-- --quick` for a short run). Each
//! case is timed in several repetitions and the median is reported, because
//! this machine is shared and noisy. Output is a table on stdout; the numbers
//! in docs/benchmarks.md come from it.

use std::time::Instant;

use surfvib_plant::model::solver::Simd;
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_shared::config::{Config, FrictionModel};

struct Case {
    label: String,
    model: FrictionModel,
    dx: f64,
    dt: Option<f64>,
}

fn spec(case: &Case) -> ModelSpec {
    let mut cfg = Config::paper_default();
    cfg.friction.model = case.model;
    cfg.numerics.dx_m = case.dx;
    cfg.numerics.dt_s = case.dt;
    cfg.operation.amplitude_kn = 20.0;
    cfg.operation.frequency_hz = 10.0;
    ModelSpec::from_config(&cfg, None).expect("paper config is valid")
}

/// `--simd baseline|avx2|avx512` forces one compiled copy of the node loop.
fn simd() -> Simd {
    let args: Vec<String> = std::env::args().collect();
    let pick = args
        .iter()
        .position(|a| a == "--simd")
        .and_then(|i| args.get(i + 1));
    match pick.map(String::as_str) {
        Some("baseline") => Simd::Baseline,
        Some("avx2") => Simd::Avx2,
        Some("avx512") => Simd::Avx512,
        Some(other) => panic!("--simd {other}: expected baseline, avx2 or avx512"),
        _ => Simd::detect(),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn bench(case: &Case, node_steps_per_rep: f64, reps: usize) -> (usize, f64, f64, f64) {
    let mut model = Model::new(&spec(case)).expect("stable");
    model.set_simd(simd());
    let n = model.nodes();
    let steps = (node_steps_per_rep / n as f64).ceil().max(10.0) as u64;
    model.run_steps(steps / 4 + 1); // warm caches and branch predictors
    let times: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            model.run_steps(steps);
            t.elapsed().as_secs_f64()
        })
        .collect();
    let wall = median(times);
    let ns = wall * 1e9 / (steps as f64 * n as f64);
    let rtf = steps as f64 * model.dt() / wall;
    (n, model.dt(), ns, rtf)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (work, reps) = if quick { (2e7, 3) } else { (1e8, 7) };
    let mut cases = vec![];
    if !std::env::args().any(|a| a == "--markdown") {
        println!("surfvib-plant solver benchmark (median of {reps} repetitions, one core)");
        println!(
            "{:<40} {:>7} {:>11} {:>14} {:>14}",
            "case", "nodes", "dt (s)", "ns/node-step", "x real time"
        );
    }
    for (name, m) in [
        ("dahl", FrictionModel::Dahl),
        ("lugre", FrictionModel::Lugre),
        ("coulomb", FrictionModel::Coulomb),
    ] {
        cases.push(Case {
            label: format!("paper case, {name}, tau = 5e-5 s"),
            model: m,
            dx: 5.0,
            dt: Some(5e-5),
        });
        cases.push(Case {
            label: format!("paper case, {name}, default tau"),
            model: m,
            dx: 5.0,
            dt: None,
        });
    }
    for nodes in [1_000.0, 5_000.0, 20_000.0, 50_000.0] {
        cases.push(Case {
            label: format!("{nodes:.0} nodes, dahl, default tau"),
            model: FrictionModel::Dahl,
            dx: 4200.0 / (nodes - 1.0),
            dt: None,
        });
    }
    let markdown = std::env::args().any(|a| a == "--markdown");
    let rows: Vec<(String, usize, f64, f64, f64)> = cases
        .iter()
        .map(|c| {
            let (n, dt, ns, rtf) = bench(c, work, reps);
            if !markdown {
                println!(
                    "{:<40} {:>7} {:>11.3e} {:>14.3} {:>14.1}",
                    c.label, n, dt, ns, rtf
                );
            }
            (c.label.clone(), n, dt, ns, rtf)
        })
        .collect();
    if markdown {
        println!("| case | nodes | dt (s) | ns per node-step | x real time |");
        println!("|---|---:|---:|---:|---:|");
        for (label, n, dt, ns, rtf) in rows {
            println!("| {label} | {n} | {dt:.3e} | {ns:.2} | {rtf:.1} |");
        }
    }
}
