//! The scored report of a benchmark, built from its settings and runs
//! (JSON records, so a merge of shards scores exactly what a whole run
//! scores), and the views of it: text table, CSV rows, markdown section.

use serde_json::{json, Value};
use surfvib_shared::units::{m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};

use super::jobs::{Case, RunRecord, Settings};
use super::score::{self, Summary};

/// What the harness is, as the report states it.
pub const HARNESS_NOTE: &str = "in-process lockstep: the plant's per-tick core and the law stepped together on surfvib run --lockstep's schedule (commands every control period, applied at the next tick, same telemetry); controller_kill/controller_hang are modelled on simulated time at the first control boundary at or after their trigger; the law `external` (--external CMD) runs as real processes instead, a surfvib run --lockstep --controller external with CMD connected over iceoryx2, scored from its plant report and recording";

/// The adaptive law's target, in words.
pub const TARGET_DEFINITION: &str = "adaptive law: WOB >= 95% of the oracle's, zero time at grade >= 3, under 1% of the time at grade 2, on every scenario";

/// "law X not run: why", for each law a scenario has no rows of.
fn not_run_lines(sc: &Value) -> Vec<String> {
    sc["laws_not_run"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|n| {
            format!(
                "law {} not run: {}",
                n["law"].as_str().unwrap_or("?"),
                n["why"].as_str().unwrap_or("")
            )
        })
        .collect()
}

/// The scored report. `runs` must be complete (see [`super::jobs::complete`]).
pub fn build(provenance: Value, settings: &Settings, runs: &[RunRecord]) -> Value {
    let mut scenarios = Vec::new();
    let mut target_met = true;
    let mut target_scored = false;
    for (i, sc) in settings.scenarios.iter().enumerate() {
        let of = |want: &dyn Fn(&Case) -> bool| -> Summary {
            let ms: Vec<_> = runs
                .iter()
                .filter(|r| r.job.scenario == i && want(&r.job.case))
                .map(RunRecord::metrics)
                .collect();
            let block_s = runs.first().map_or(1.0, |r| r.block_s);
            score::summarize(&ms.iter().collect::<Vec<_>>(), block_s)
        };
        let baseline = of(&|c| *c == Case::Baseline);
        let mut grid = Vec::new();
        for &a in &settings.amplitudes_kn {
            for &f in &settings.frequencies_hz {
                let want = Case::Grid {
                    amplitude_kn: a,
                    frequency_hz: f,
                };
                grid.push((a, f, of(&|c| *c == want)));
            }
        }
        let oracle = score::oracle(&grid.iter().map(|g| &g.2).collect::<Vec<_>>());
        let oracle_wob = oracle.map(|o| grid[o].2.wob_mean_n);
        let has_runs = |l: &String| {
            runs.iter()
                .any(|r| r.job.scenario == i && r.job.case == Case::Law { law: l.clone() })
        };
        let not_run: Vec<Value> = settings
            .laws
            .iter()
            .filter(|l| !has_runs(l))
            .map(|l| {
                json!({"law": l, "why": "the scenario has controller events (kill, hang), which the launcher cannot apply to an external controller"})
            })
            .collect();
        let laws: Vec<(String, Summary)> = settings
            .laws
            .iter()
            .filter(|l| has_runs(l))
            .map(|l| {
                let want = Case::Law { law: l.clone() };
                (l.clone(), of(&|c| *c == want))
            })
            .collect();
        let order = score::ranking(&laws.iter().map(|l| &l.1).collect::<Vec<_>>());
        let rows: Vec<Value> = order
            .iter()
            .enumerate()
            .map(|(rank, &li)| {
                let mut row = metrics_json(&laws[li].1, oracle_wob, baseline.wob_mean_n);
                row["law"] = json!(laws[li].0);
                row["rank"] = json!(rank + 1);
                row
            })
            .collect();
        let target = laws.iter().find(|l| l.0 == "adaptive").map(|(_, s)| {
            let misses = score::target_misses(s, oracle_wob);
            target_scored = true;
            target_met &= misses.is_empty();
            json!({"met": misses.is_empty(), "misses": misses})
        });
        let sweep: Vec<Value> = grid
            .iter()
            .map(|(a, f, s)| {
                json!({
                    "amplitude_kn": a, "frequency_hz": f,
                    "wob_mean_kn": n_to_kn(s.wob_mean_n),
                    "grade2_percent": s.grade2_percent,
                    "grade3plus_s": s.grade3plus_s,
                    "rms_peak_g": m_per_s2_to_g(s.rms_peak_m_s2),
                    "safe": s.safe(),
                    "envelope_bound_percent": s.envelope_bound_percent,
                    "within_envelope": s.within_envelope(),
                })
            })
            .collect();
        let oracle_json = oracle.map_or(Value::Null, |o| {
            let (a, f, s) = &grid[o];
            let mut v = metrics_json(s, oracle_wob, baseline.wob_mean_n);
            v["amplitude_kn"] = json!(a);
            v["frequency_hz"] = json!(f);
            v
        });
        scenarios.push(json!({
            "file": sc.file,
            "name": sc.name,
            "duration_s": sc.duration_s,
            "seeds": if sc.noisy { settings.seeds.max(1) } else { 1 },
            "oracle": oracle_json,
            "oracle_note": if oracle.is_some() { Value::Null } else {
                json!("no setting of the grid is safe and within the vibrator's envelope: no oracle, so no WOB fraction of it")
            },
            "no_vibration": metrics_json(&baseline, oracle_wob, baseline.wob_mean_n),
            "laws": rows,
            "laws_not_run": not_run,
            "adaptive_target": target,
            "sweep": {
                "amplitudes_kn": settings.amplitudes_kn,
                "frequencies_hz": settings.frequencies_hz,
                "safe_settings": grid.iter().filter(|g| g.2.safe()).count(),
                "within_envelope_settings": grid.iter().filter(|g| g.2.within_envelope()).count(),
                "settings": sweep,
            },
        }));
    }
    json!({
        "benchmark": "control",
        "provenance": provenance,
        "harness": HARNESS_NOTE,
        "safe_definition": score::SAFE_DEFINITION,
        "within_envelope_definition": score::WITHIN_ENVELOPE_DEFINITION,
        "settle_definition": format!(
            "settle_s = start of the first {} s block after which every block's mean WOB (ground truth) stays within {}% of the final WOB (mean of the last {} s); null if never",
            runs.first().map_or(1.0, |r| r.block_s), 100.0 * score::SETTLE_BAND, score::FINAL_WINDOW_S
        ),
        "statistics": "WOB and ROP means after the settle time of the run report, min(duration / 3, 10 s); times at grade over the whole run; with seeds: means of WOB, ROP and command variation, worst seed for the safety figures",
        "ranking": "laws with any time at grade >= 3 rank below every law without; then by mean WOB",
        "target": {
            "definition": TARGET_DEFINITION,
            "met_on_every_scenario": if target_scored { json!(target_met) } else { Value::Null },
        },
        "settings": settings,
        "scenarios": scenarios,
        "runs": runs,
    })
}

/// A case's figures in labelled units.
fn metrics_json(s: &Summary, oracle_wob_n: Option<f64>, baseline_wob_n: f64) -> Value {
    json!({
        "safe": s.safe(),
        "wob_mean_kn": n_to_kn(s.wob_mean_n),
        "rop_mean_m_per_h": m_per_s_to_m_per_h(s.rop_mean_m_s),
        "wob_of_oracle_percent": oracle_wob_n.map(|o| score::percent(s.wob_mean_n, o)),
        "wob_gain_percent": score::percent(s.wob_mean_n - baseline_wob_n, baseline_wob_n),
        "grade2_s": s.grade2_s,
        "grade2_percent": s.grade2_percent,
        "grade3plus_s": s.grade3plus_s,
        "grade3plus_percent": s.grade3plus_percent,
        "rms_peak_g": m_per_s2_to_g(s.rms_peak_m_s2),
        "settle_s": s.settle_s,
        "tv_amplitude_kn": n_to_kn(s.tv_amplitude_n),
        "tv_frequency_hz": s.tv_frequency_hz,
        "watchdog_trips": s.watchdog_trips,
        "envelope_bound_percent": s.envelope_bound_percent,
        "seeds": s.seeds,
        "sim_time_s": s.sim_time_s,
    })
}

/// The columns of the per-scenario table: header, unit, JSON key, decimals.
const COLUMNS: &[(&str, &str, &str, usize)] = &[
    ("WOB", "kN", "wob_mean_kn", 1),
    ("ROP", "m/h", "rop_mean_m_per_h", 2),
    ("of oracle", "%", "wob_of_oracle_percent", 1),
    ("gain", "%", "wob_gain_percent", 1),
    ("grade 2", "s", "grade2_s", 2),
    ("grade 2", "%", "grade2_percent", 2),
    ("grade>=3", "s", "grade3plus_s", 2),
    ("grade>=3", "%", "grade3plus_percent", 2),
    ("peak RMS", "g", "rms_peak_g", 3),
    ("settle", "s", "settle_s", 0),
    ("TV amp", "kN", "tv_amplitude_kn", 1),
    ("TV freq", "Hz", "tv_frequency_hz", 1),
];

fn cell(row: &Value, key: &str, decimals: usize) -> String {
    row[key]
        .as_f64()
        .map_or_else(|| "-".to_string(), |x| format!("{x:.decimals$}"))
}

/// The rows of a scenario's table: ranked laws, then the oracle and no vibration.
fn table_rows(sc: &Value) -> Vec<(String, String, &Value)> {
    let mut rows: Vec<(String, String, &Value)> = sc["laws"]
        .as_array()
        .map(|a| a.iter().collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .map(|r| {
            (
                r["rank"].to_string(),
                r["law"].as_str().unwrap_or("?").to_string(),
                r,
            )
        })
        .collect();
    let o = &sc["oracle"];
    if !o.is_null() {
        rows.push((
            "ref".into(),
            format!(
                "oracle (fixed {} kN {} Hz)",
                o["amplitude_kn"], o["frequency_hz"]
            ),
            o,
        ));
    }
    rows.push(("ref".into(), "no vibration".into(), &sc["no_vibration"]));
    rows
}

fn target_line(sc: &Value) -> Option<String> {
    let t = &sc["adaptive_target"];
    if t.is_null() {
        return None;
    }
    Some(if t["met"].as_bool() == Some(true) {
        "adaptive target: met".to_string()
    } else {
        let misses: Vec<&str> = t["misses"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_str).collect())
            .unwrap_or_default();
        format!("adaptive target: MISSED ({})", misses.join("; "))
    })
}

/// The report as text: one ranked table per scenario.
pub fn text(report: &Value) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "{}\n{}\n",
        report["safe_definition"].as_str().unwrap_or(""),
        report["within_envelope_definition"].as_str().unwrap_or("")
    ));
    out.push_str(&format!(
        "ranking: {}\n",
        report["ranking"].as_str().unwrap_or("")
    ));
    for sc in report["scenarios"].as_array().into_iter().flatten() {
        out.push_str(&format!(
            "\nscenario {} ({}, {} s, {} seed(s))\n",
            sc["name"].as_str().unwrap_or("?"),
            sc["file"].as_str().unwrap_or("?"),
            sc["duration_s"],
            sc["seeds"]
        ));
        let sweep = &sc["sweep"];
        out.push_str(&format!(
            "  oracle sweep: {} amplitudes x {} frequencies, {} safe, {} within the vibrator's envelope\n",
            sweep["amplitudes_kn"].as_array().map_or(0, Vec::len),
            sweep["frequencies_hz"].as_array().map_or(0, Vec::len),
            sweep["safe_settings"],
            sweep["within_envelope_settings"]
        ));
        if let Some(n) = sc["oracle_note"].as_str() {
            out.push_str(&format!("  {n}\n"));
        }
        let rows = table_rows(sc);
        let name_w = rows.iter().map(|r| r.1.len()).max().unwrap_or(3).max(3);
        let mut head = format!("  {:>4}  {:<name_w$}", "rank", "law");
        let mut units = format!("  {:>4}  {:<name_w$}", "", "");
        for (h, u, _, _) in COLUMNS {
            let w = h.len().max(8);
            head.push_str(&format!("  {h:>w$}"));
            units.push_str(&format!("  {:>w$}", format!("[{u}]")));
        }
        out.push_str(&format!("{head}\n{units}\n"));
        for (rank, name, row) in rows {
            let mut line = format!("  {rank:>4}  {name:<name_w$}");
            for (h, _, key, d) in COLUMNS {
                let w = h.len().max(8);
                line.push_str(&format!("  {:>w$}", cell(row, key, *d)));
            }
            out.push_str(&format!("{line}\n"));
        }
        for n in not_run_lines(sc) {
            out.push_str(&format!("  {n}\n"));
        }
        if let Some(t) = target_line(sc) {
            out.push_str(&format!("  {t}\n"));
        }
    }
    let met = &report["target"]["met_on_every_scenario"];
    if !met.is_null() {
        out.push_str(&format!(
            "\n{}: {}\n",
            report["target"]["definition"].as_str().unwrap_or(""),
            if met.as_bool() == Some(true) {
                "met"
            } else {
                "NOT met"
            }
        ));
    }
    out
}

/// CSV header and rows: every scenario's laws, oracle and no-vibration rows.
pub fn csv(report: &Value) -> (String, Vec<String>) {
    let mut header = "scenario,rank,case".to_string();
    for (_, u, key, _) in COLUMNS {
        let _ = u;
        header.push_str(&format!(",{key}"));
    }
    header.push_str(",safe");
    let mut lines = Vec::new();
    for sc in report["scenarios"].as_array().into_iter().flatten() {
        for (rank, name, row) in table_rows(sc) {
            let mut line = format!("{},{rank},\"{name}\"", sc["name"].as_str().unwrap_or("?"));
            for (_, _, key, _) in COLUMNS {
                line.push_str(&format!(
                    ",{}",
                    row[*key].as_f64().map_or(String::new(), |x| x.to_string())
                ));
            }
            line.push_str(&format!(",{}", row["safe"]));
            lines.push(line);
        }
    }
    (header, lines)
}

/// A docs section (for docs/benchmarks.md): provenance, definitions, one
/// table per scenario, and the adaptive law's target verdict.
pub fn markdown(report: &Value) -> String {
    let mut md = String::from("## Control laws\n\n");
    md.push_str(&format!(
        "{}\n\n",
        crate::commands::bench::provenance_line(&report["provenance"])
    ));
    md.push_str(&format!(
        "Harness: {}. Definitions: {}; {}; {}. Ranking: {}.\n",
        report["harness"].as_str().unwrap_or(""),
        report["safe_definition"].as_str().unwrap_or(""),
        report["within_envelope_definition"].as_str().unwrap_or(""),
        report["settle_definition"].as_str().unwrap_or(""),
        report["ranking"].as_str().unwrap_or("")
    ));
    for sc in report["scenarios"].as_array().into_iter().flatten() {
        md.push_str(&format!(
            "\n### {} (`{}`, {} s, {} seed(s))\n\n",
            sc["name"].as_str().unwrap_or("?"),
            sc["file"].as_str().unwrap_or("?"),
            sc["duration_s"],
            sc["seeds"]
        ));
        if let Some(n) = sc["oracle_note"].as_str() {
            md.push_str(&format!("{n}.\n\n"));
        }
        md.push_str("| rank | law |");
        for (h, u, _, _) in COLUMNS {
            md.push_str(&format!(" {h} ({u}) |"));
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---:|".repeat(COLUMNS.len()));
        md.push('\n');
        for (rank, name, row) in table_rows(sc) {
            md.push_str(&format!("| {rank} | {name} |"));
            for (_, _, key, d) in COLUMNS {
                md.push_str(&format!(" {} |", cell(row, key, *d)));
            }
            md.push('\n');
        }
        for n in not_run_lines(sc) {
            md.push_str(&format!("\n{n}.\n"));
        }
        if let Some(t) = target_line(sc) {
            md.push_str(&format!("\n{t}.\n"));
        }
    }
    let met = &report["target"]["met_on_every_scenario"];
    if !met.is_null() {
        md.push_str(&format!(
            "\n**Target** ({}): **{}**.\n",
            report["target"]["definition"].as_str().unwrap_or(""),
            if met.as_bool() == Some(true) {
                "met"
            } else {
                "not met"
            }
        ));
    }
    md
}
