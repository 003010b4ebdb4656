//! Solver throughput: ns per node-step and real-time factor.
//!
//! `cargo bench -p surfvib-plant` (add `-- --quick` for a short run,
//! `-- --markdown` for a table). The measurement is
//! `surfvib_plant::throughput`, the same one `surfvib bench solver` runs;
//! this harness only adds `--simd` to force one compiled copy of the node
//! loop.

use surfvib_plant::model::solver::Simd;
use surfvib_plant::throughput::{self, Work};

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

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let markdown = std::env::args().any(|a| a == "--markdown");
    let work = if quick { Work::QUICK } else { Work::FULL };
    let simd = simd();
    if markdown {
        println!("| friction | nodes | dt (s) | ns per node-step | x real time | note |");
        println!("|---|---:|---:|---:|---:|---|");
    } else {
        println!(
            "surfvib-plant solver benchmark (median of {} repetitions, one core, {simd:?})",
            work.reps
        );
        println!(
            "{:<8} {:>7} {:>11} {:>14} {:>12}  note",
            "friction", "nodes", "dt (s)", "ns/node-step", "x real time"
        );
    }
    for case in throughput::standard_cases(&throughput::NODES) {
        let m = throughput::measure(&case, work, simd).expect("the paper well builds");
        let name = throughput::friction_name(case.friction);
        if markdown {
            println!(
                "| {name} | {} | {:.3e} | {:.2} | {:.1} | {} |",
                m.nodes,
                m.dt_s,
                m.ns_per_node_step,
                m.realtime_factor,
                m.dt_note()
            );
        } else {
            println!(
                "{name:<8} {:>7} {:>11.3e} {:>14.3} {:>12.1}  {}",
                m.nodes,
                m.dt_s,
                m.ns_per_node_step,
                m.realtime_factor,
                m.dt_note()
            );
        }
    }
}
