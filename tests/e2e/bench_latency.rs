//! End-to-end tests of `surfvib bench latency` and `surfvib bench solver`:
//! the real binary, real peer processes over real iceoryx2 shared memory and
//! sockets, tiny sample counts. Nothing here checks a speed (the machine is
//! shared): only that every field is there, positive and ordered, that the
//! `.hgrm` files parse, and that bad flags are refused with exit code 2.

use std::path::PathBuf;

use serde_json::Value;

use crate::support::cli;

fn json(args: &[&str]) -> Value {
    cli(args).json()
}

fn scratch(name: &str) -> PathBuf {
    crate::support::scratch_path(&format!("test-{name}"))
}

const PCTS: [&str; 6] = ["p50", "p90", "p99", "p999", "p9999", "max"];

/// Every percentile present, > 0 and non-decreasing; the count as expected.
fn check_stats(what: &str, s: &Value, count: u64) {
    let v: Vec<f64> = PCTS
        .iter()
        .map(|k| {
            s[k].as_f64()
                .unwrap_or_else(|| panic!("{what}: no {k} in {s}"))
        })
        .collect();
    assert!(v.iter().all(|&x| x > 0.0), "{what}: {s}");
    assert!(
        v.windows(2).all(|w| w[0] <= w[1]),
        "{what}: not ordered: {s}"
    );
    let (min, avg) = (s["min"].as_f64().unwrap(), s["avg"].as_f64().unwrap());
    assert!(
        min > 0.0 && min <= v[0] && avg >= min && avg <= v[5],
        "{what}: {s}"
    );
    assert_eq!(s["count"].as_u64(), Some(count), "{what}: {s}");
}

/// Parses an `.hgrm` file: (value, percentile, count) rows and the footer's total.
fn parse_hgrm(text: &str) -> (Vec<(f64, f64, u64)>, u64) {
    let mut rows = Vec::new();
    let mut total = None;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if let Some(t) = line.split("Total count    =").nth(1) {
            total = Some(t.trim().trim_end_matches(']').trim().parse().unwrap());
        } else if f.len() == 4 {
            rows.push((
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            ));
        }
    }
    (rows, total.expect("a Total count footer"))
}

#[test]
fn latency_json_has_every_transport_and_percentile_and_hgrm_files_parse() {
    let out = scratch("bench-latency");
    let args = [
        "bench",
        "latency",
        "--json",
        "--samples",
        "200",
        "--interval-us",
        "200",
        "--duration",
        "0.2",
        "--out",
        out.to_str().unwrap(),
    ];
    let r = json(&args);
    assert_eq!(
        r["provenance"]["command"]
            .as_str()
            .unwrap()
            .split(' ')
            .nth(2),
        Some("latency")
    );
    let names: Vec<&str> = r["transports"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["transport"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "iceoryx2-busy",
            "iceoryx2-event",
            "unix-socket",
            "udp-loopback",
            "modbus-tcp"
        ]
    );
    for t in r["transports"].as_array().unwrap() {
        for key in ["one_way_sample_us", "one_way_command_us", "round_trip_us"] {
            check_stats(&format!("{} {key}", t["transport"]), &t[key], 200);
        }
    }
    let ticks = r["ticks"].as_array().unwrap();
    let cases: Vec<(f64, bool)> = ticks
        .iter()
        .map(|t| {
            (
                t["rate_hz"].as_f64().unwrap(),
                t["spin_guard_us"].as_f64().unwrap() > 0.0,
            )
        })
        .collect();
    assert_eq!(
        cases,
        [
            (1000.0, false),
            (1000.0, true),
            (10000.0, false),
            (10000.0, true)
        ]
    );
    for t in ticks {
        let n = t["ticks"].as_u64().unwrap();
        assert!(n > 0, "{t}");
        // The loop records one lateness and one compute time per tick.
        check_stats(&format!("{} lateness", t["name"]), &t["lateness_us"], n + 1);
        check_stats(&format!("{} compute", t["name"]), &t["compute_us"], n + 1);
        assert!(t["overruns"].as_u64().unwrap() <= n + 1, "{t}");
    }
    let files: Vec<&str> = r["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(files.len(), 5 * 3 + 4 * 2, "{files:?}");
    for f in files {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        let (rows, total) = parse_hgrm(&text);
        assert!(!rows.is_empty(), "{f}");
        assert!(
            rows.windows(2)
                .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1),
            "{f}"
        );
        assert_eq!(rows.iter().map(|r| r.2).sum::<u64>(), total, "{f}");
        if f.starts_with("latency_") {
            assert_eq!(total, 200, "{f}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// With `--rt` the bench end runs under SCHED_FIFO on its own CPU (where
/// granted) beside threads of its own, e.g. the Modbus device's server:
/// every transport still completes every exchange.
#[test]
fn latency_with_the_real_time_setup_completes_every_transport() {
    let r = json(&[
        "bench",
        "latency",
        "--rt",
        "--json",
        "--samples",
        "200",
        "--interval-us",
        "200",
        "--duration",
        "0.05",
    ]);
    let setup = r["transport_setup"].to_string();
    assert!(setup.contains("plant side: SCHED_FIFO"), "{setup}");
    let transports = r["transports"].as_array().unwrap();
    assert_eq!(transports.len(), 5);
    for t in transports {
        check_stats(
            &format!("{} round trip", t["transport"]),
            &t["round_trip_us"],
            200,
        );
    }
}

#[test]
fn solver_quick_on_one_small_case_gives_positive_numbers() {
    let r = json(&[
        "bench",
        "solver",
        "--quick",
        "--json",
        "--nodes",
        "1000",
        "--friction",
        "dahl",
    ]);
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2, "{r}");
    assert_eq!(cases[0]["dt_requested"], "paper");
    assert_eq!(cases[0]["dt_s"].as_f64(), Some(5e-5));
    assert_eq!(cases[1]["dt_requested"], "default");
    for c in cases {
        assert_eq!(c["friction"], "dahl");
        assert!(c["nodes"].as_u64().unwrap().abs_diff(1000) <= 1, "{c}");
        assert!(c["ns_per_node_step"].as_f64().unwrap() > 0.0, "{c}");
        assert!(c["realtime_factor"].as_f64().unwrap() > 0.0, "{c}");
    }
    assert!(r["provenance"]["date_utc"].is_string());
}

#[test]
fn solver_markdown_names_the_command() {
    let args = [
        "bench",
        "solver",
        "--quick",
        "--markdown",
        "--nodes",
        "500",
        "--friction",
        "coulomb",
    ];
    let md = cli(args).success().stdout;
    assert!(
        md.starts_with("Command: `surfvib bench solver --quick --nodes 500 --friction coulomb`"),
        "{md}"
    );
    assert_eq!(md.matches("| coulomb |").count(), 2, "{md}");
}

#[test]
fn bad_bench_flags_are_usage_errors() {
    for (args, needle) in [
        (&["bench", "latency", "--samples", "0"][..], "--samples 0"),
        (
            &["bench", "latency", "--samples", "18446744073709551615"][..],
            "use 1 to 10000000 exchanges",
        ),
        (
            &["bench", "latency", "--interval-us", "1e300"][..],
            "--interval-us 1e300 is not allowed",
        ),
        (
            &["bench", "latency", "--duration", "1e9"][..],
            "at most 3600 s",
        ),
        (
            &["bench", "latency", "--interval-us", "-5"][..],
            "--interval-us -5",
        ),
        (&["bench", "latency", "--duration", "0"][..], "--duration 0"),
        (
            &["bench", "latency", "--spin-us", "nan"][..],
            "--spin-us nan",
        ),
        (
            &["bench", "latency", "--peer", "carrier-pigeon"][..],
            "carrier-pigeon",
        ),
        (&["bench", "latency", "--samples", "many"][..], "many"),
        (
            &["bench", "solver", "--friction", "stick"][..],
            "--friction \"stick\"",
        ),
        (&["bench", "solver", "--nodes", "5"][..], "--nodes 5"),
        (&["bench", "solver", "--bogus"][..], "--bogus"),
    ] {
        cli(args).usage_error(&[needle]);
    }
}

/// `bench tick`: every part in a tiny run (the whole command as a real
/// `surfvib run --lockstep` child), its ratios finite and positive; no
/// speed is checked. Bad flags exit 2 naming them.
#[test]
fn bench_tick_reports_the_plant_the_process_loop_and_the_whole_command_against_the_kernel() {
    let r = json(&[
        "bench",
        "tick",
        "--json",
        "--reps",
        "1",
        "--duration",
        "0.2",
        "--loop-duration",
        "0.2",
        "--loop-reps",
        "2",
        "--command-duration",
        "1",
        "--command-reps",
        "1",
    ]);
    let positive = |v: &Value, what: &str| {
        let x = v.as_f64().unwrap_or_else(|| panic!("{what}: {v}"));
        assert!(x.is_finite() && x > 0.0, "{what}: {x}");
        x
    };
    positive(&r["plant_over_kernel_speed"], "plant/kernel");
    positive(&r["offline_over_kernel_speed"], "offline/kernel");
    positive(
        &r["process_loop"]["real_time_over_lockstep_compute_p50"],
        "real time/lockstep",
    );
    positive(
        &r["process_loop"]["real_time_no_wake_bound_over_lockstep_compute_p50"],
        "real time without the wake-up bound/lockstep",
    );
    assert_eq!(
        r["process_loop"]["real_time_no_wake_bound"]["ticks"],
        r["process_loop"]["real_time"]["ticks"]
    );
    // Only the real-time kind asks for the wake-up latency bound (granted
    // or refused, its rt_setup says which).
    for (kind, asked) in [
        ("lockstep", false),
        ("real_time", true),
        ("real_time_no_wake_bound", false),
    ] {
        let lines = r["process_loop"][kind]["rt_setup"].to_string();
        assert_eq!(
            lines.contains("CPU wake-up latency"),
            asked,
            "{kind}: {lines}"
        );
    }
    // Two alternating repetitions of each kind, the median one reported.
    let each = &r["process_loop"]["tick_compute_p50_us_each"];
    for kind in ["lockstep", "real_time", "real_time_no_wake_bound"] {
        let p50s: Vec<f64> = each[kind]
            .as_array()
            .unwrap_or_else(|| panic!("{kind}: {each}"))
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(p50s.len(), 2, "{kind}: {p50s:?}");
        let reported = r["process_loop"][kind]["tick_compute_us"]["p50_us"]
            .as_f64()
            .unwrap();
        assert!(
            p50s.iter().any(|&p| (p - reported).abs() < 1e-9),
            "{kind}: {reported} not among {p50s:?}"
        );
    }
    let w = &r["whole_command"];
    assert_eq!(
        w["command"].as_str(),
        Some("surfvib run --lockstep --duration 1")
    );
    // 1 s of 1 ms ticks, 2 solver steps each, 841 nodes.
    assert_eq!(w["node_steps"].as_f64(), Some(1000.0 * 2.0 * 841.0));
    let kernel = positive(&w["kernel_s"], "kernel_s");
    // A first run computes its baseline; a repeat reads it from the cache
    // the bench's first repetition filled.
    for (v, cached) in [(&w["first_run"], false), (&w["repeat"], true)] {
        let speed = positive(&v["command_over_kernel_speed"], "command/kernel");
        let command = positive(&v["command_s"], "command_s");
        assert!((kernel / command - speed).abs() < 1e-12);
        let share = positive(&v["post_run_share"], "post-run share");
        assert!(share < 1.0, "{share}");
        let t = &v["median_run_timing"];
        assert!(positive(&t["total_s"], "total_s") <= command, "{t}");
        // The launcher's start, the report's attachment and the exit take
        // time, and less than the whole command.
        let outside = positive(&v["outside_timing_s"], "outside the run's timing");
        assert!(outside < command, "{outside} of {command}");
        // The three processes' CPU time fits in the cores over the
        // command's wall time (one repetition: the same run's figures).
        let cpu = positive(&v["cpu_s"], "the processes' CPU time");
        let cores = v["cores"].as_f64().expect("cores");
        assert!(
            cpu <= cores * command + 0.01,
            "{cpu} s of CPU in {command} s on {cores} cores"
        );
        assert_eq!(t["baseline_cached"].as_bool(), Some(cached), "{v}");
    }
    assert!(r["provenance"]["command"]
        .as_str()
        .is_some_and(|c| c.contains("--command-reps 1") && c.contains("--loop-reps 2")));
    for (args, needle) in [
        (
            &["bench", "tick", "--command-reps", "0"][..],
            "--command-reps 0",
        ),
        (
            &["bench", "tick", "--command-duration", "-1"][..],
            "--command-duration",
        ),
        (&["bench", "tick", "--loop-reps", "0"][..], "--loop-reps 0"),
    ] {
        cli(args).usage_error(&[needle]);
    }
}

/// `bench machine --quick`: this machine's file (every target judged) in
/// the directory, replaced (not added to) by a second run, and the table
/// with a column for it beside another machine's file; a directory that
/// cannot be made is a usage error naming it. No speed is checked.
#[test]
fn bench_machine_records_this_machines_targets_beside_the_others() {
    let dir = scratch("machines");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Another machine's file, as an earlier run elsewhere left it.
    let other = serde_json::json!({
        "schema": "surfvib bench machine v1",
        "slug": "other-kind",
        "quick": false,
        "provenance": { "cpu_kind": "another CPU kind", "command": "surfvib bench machine" },
        "targets": [{ "what": "plant in lockstep, built-in law: at least 0.8 of the kernel's speed", "measured": "0.900", "verdict": "met" }],
    });
    std::fs::write(dir.join("other-kind.json"), other.to_string()).unwrap();
    let md = dir.join("machines.md");
    let args = [
        "bench",
        "machine",
        "--quick",
        "--dir",
        dir.to_str().unwrap(),
        "--markdown",
        md.to_str().unwrap(),
    ];
    for _ in 0..2 {
        cli(args).success();
    }
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    assert_eq!(files.len(), 2, "{files:?}");
    let mine = files.iter().find(|n| *n != "other-kind.json").unwrap();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(dir.join(mine)).unwrap()).unwrap();
    assert_eq!(format!("{}.json", v["slug"].as_str().unwrap()), *mine);
    assert_eq!(v["quick"], true);
    let targets = v["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 11, "{targets:?}");
    for t in targets {
        let verdict = t["verdict"].as_str().unwrap();
        assert!(
            ["met", "missed", "-", "no AVX-512 here: not measurable"].contains(&verdict),
            "{t}"
        );
        assert!(!t["measured"].as_str().unwrap().contains("NaN"), "{t}");
    }
    let table = std::fs::read_to_string(&md).unwrap();
    let kind = v["provenance"]["cpu_kind"].as_str().unwrap();
    // Columns in file-name order.
    let header = if mine.as_str() < "other-kind.json" {
        format!("| target | {kind} (quick) | another CPU kind |")
    } else {
        format!("| target | another CPU kind | {kind} (quick) |")
    };
    assert!(table.contains(&header), "{table}");
    let plant = table
        .lines()
        .find(|l| l.starts_with("| plant in lockstep"))
        .unwrap();
    assert!(plant.contains(" 0.900: met |"), "{plant}");
    // A target only this machine measured: the other's cell is '-'.
    let rt = table
        .lines()
        .find(|l| l.starts_with("| real time: tick compute"))
        .unwrap();
    assert!(rt.contains(" - |"), "{rt}");
    std::fs::remove_dir_all(&dir).unwrap();
    cli([
        "bench",
        "machine",
        "--quick",
        "--dir",
        "/proc/surfvib-no-such-dir",
    ])
    .usage_error(&["/proc/surfvib-no-such-dir"]);
}
