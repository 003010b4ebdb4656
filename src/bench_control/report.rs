//! The scored report of a benchmark, built from its settings and runs
//! (JSON records, so a merge of shards scores exactly what a whole run
//! scores), and the views of it: text table, CSV rows, markdown section.

use serde_json::{json, Value};
use surfvib_shared::units::{m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};

use super::jobs::{case_words, failure_summary, Case, RunRecord, RunStatus, Settings};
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

/// What the report says of failed runs.
pub const FAILED_DEFINITION: &str = "a run that failed (the plant diverged, an external controller or its run failed) is a row with status \"failed\" and its error: not scored, and in no aggregate, ranking, oracle or target; a law's row is the mean over its runs that did not fail (failed_runs says how many did), a grid setting with a failed run is no candidate for the oracle, and the adaptive target is missed on a scenario where one of its runs failed";

/// The runs of one case on one scenario: the summary of those that ran
/// to their end (None if none did) and how many failed.
struct CaseRuns {
    summary: Option<Summary>,
    failed: usize,
}

/// The scored report. `runs` must be complete (see [`super::jobs::complete`]).
pub fn build(provenance: Value, settings: &Settings, runs: &[RunRecord]) -> Value {
    let block_s = runs
        .iter()
        .find_map(RunRecord::block_s)
        .unwrap_or(super::harness::BLOCK_S);
    let mut scenarios = Vec::new();
    let mut target_met = true;
    let mut target_scored = false;
    for (i, sc) in settings.scenarios.iter().enumerate() {
        let of = |want: &dyn Fn(&Case) -> bool| -> CaseRuns {
            let matching: Vec<&RunRecord> = runs
                .iter()
                .filter(|r| r.job.scenario == i && want(&r.job.case))
                .collect();
            let ms: Vec<_> = matching.iter().filter_map(|r| r.metrics()).collect();
            CaseRuns {
                failed: matching.len() - ms.len(),
                summary: (!ms.is_empty())
                    .then(|| score::summarize(&ms.iter().collect::<Vec<_>>(), block_s)),
            }
        };
        let baseline = of(&|c| *c == Case::Baseline);
        let baseline_wob = baseline.summary.as_ref().map(|s| s.wob_mean_n);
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
        // Only settings whose every run finished can be the oracle: a
        // failed seed could have been the unsafe one.
        let candidates: Vec<usize> = (0..grid.len())
            .filter(|&g| grid[g].2.failed == 0 && grid[g].2.summary.is_some())
            .collect();
        let oracle = score::oracle(
            &candidates
                .iter()
                .filter_map(|&g| grid[g].2.summary.as_ref())
                .collect::<Vec<_>>(),
        )
        .map(|o| candidates[o]);
        let oracle_summary = |o: usize| grid[o].2.summary.as_ref().expect("a candidate ran");
        let oracle_wob = oracle.map(|o| oracle_summary(o).wob_mean_n);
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
        let law_runs: Vec<(String, CaseRuns)> = settings
            .laws
            .iter()
            .filter(|l| has_runs(l))
            .map(|l| {
                let want = Case::Law { law: l.clone() };
                (l.clone(), of(&|c| *c == want))
            })
            .collect();
        let laws: Vec<(&str, &Summary, usize)> = law_runs
            .iter()
            .filter_map(|(l, c)| c.summary.as_ref().map(|s| (l.as_str(), s, c.failed)))
            .collect();
        let order = score::ranking(&laws.iter().map(|l| l.1).collect::<Vec<_>>());
        let rows: Vec<Value> = order
            .iter()
            .enumerate()
            .map(|(rank, &li)| {
                let (law, s, failed) = laws[li];
                let mut row = metrics_json(s, oracle_wob, baseline_wob);
                row["law"] = json!(law);
                row["rank"] = json!(rank + 1);
                row["failed_runs"] = json!(failed);
                row
            })
            .collect();
        let target = law_runs.iter().find(|l| l.0 == "adaptive").map(|(_, c)| {
            let mut misses = c
                .summary
                .as_ref()
                .map_or_else(Vec::new, |s| score::target_misses(s, oracle_wob));
            if c.failed > 0 {
                misses.push(format!("{} of its runs failed", c.failed));
            }
            target_scored = true;
            target_met &= misses.is_empty();
            json!({"met": misses.is_empty(), "misses": misses})
        });
        let sweep: Vec<Value> = grid
            .iter()
            .map(|(a, f, c)| match &c.summary {
                Some(s) => json!({
                    "amplitude_kn": a, "frequency_hz": f,
                    "wob_mean_kn": n_to_kn(s.wob_mean_n),
                    "grade2_percent": s.grade2_percent,
                    "grade3plus_s": s.grade3plus_s,
                    "rms_peak_g": m_per_s2_to_g(s.rms_peak_m_s2),
                    "safe": s.safe(),
                    "envelope_bound_percent": s.envelope_bound_percent,
                    "within_envelope": s.within_envelope(),
                    "failed_runs": c.failed,
                }),
                None => json!({
                    "amplitude_kn": a, "frequency_hz": f,
                    "status": "failed", "failed_runs": c.failed,
                }),
            })
            .collect();
        let oracle_json = oracle.map_or(Value::Null, |o| {
            let (a, f, _) = &grid[o];
            let mut v = metrics_json(oracle_summary(o), oracle_wob, baseline_wob);
            v["amplitude_kn"] = json!(a);
            v["frequency_hz"] = json!(f);
            v
        });
        let no_vibration = baseline.summary.as_ref().map_or(Value::Null, |s| {
            let mut v = metrics_json(s, oracle_wob, baseline_wob);
            v["failed_runs"] = json!(baseline.failed);
            v
        });
        let failed_runs: Vec<Value> = runs
            .iter()
            .filter(|r| r.job.scenario == i && r.status == RunStatus::Failed)
            .map(|r| {
                json!({
                    "case": case_words(&r.job.case),
                    "seed": r.job.seed,
                    "status": "failed",
                    "error": r.error,
                })
            })
            .collect();
        scenarios.push(json!({
            "file": sc.file,
            "name": sc.name,
            "duration_s": sc.duration_s,
            "seeds": if sc.noisy { settings.seeds.max(1) } else { 1 },
            "oracle": oracle_json,
            "oracle_note": if oracle.is_some() { Value::Null } else {
                json!("no setting of the grid is safe and within the vibrator's envelope (with every run finished): no oracle, so no WOB fraction of it")
            },
            "no_vibration": no_vibration,
            "laws": rows,
            "laws_not_run": not_run,
            "failed_runs": failed_runs,
            "adaptive_target": target,
            "sweep": {
                "amplitudes_kn": settings.amplitudes_kn,
                "frequencies_hz": settings.frequencies_hz,
                "safe_settings": grid.iter().filter(|g| g.2.summary.as_ref().is_some_and(Summary::safe)).count(),
                "within_envelope_settings": grid.iter().filter(|g| g.2.summary.as_ref().is_some_and(Summary::within_envelope)).count(),
                "settings": sweep,
            },
        }));
    }
    let failed = runs
        .iter()
        .filter(|r| r.status == RunStatus::Failed)
        .count();
    json!({
        "benchmark": "control",
        "provenance": provenance,
        "harness": HARNESS_NOTE,
        "safe_definition": score::SAFE_DEFINITION,
        "within_envelope_definition": score::WITHIN_ENVELOPE_DEFINITION,
        "failed_definition": FAILED_DEFINITION,
        "settle_definition": format!(
            "settle_s = start of the first {} s block after which every block's mean WOB (ground truth) stays within {}% of the final WOB (mean of the last {} s); null if never",
            block_s, 100.0 * score::SETTLE_BAND, score::FINAL_WINDOW_S
        ),
        "statistics": "WOB and ROP means after the settle time of the run report, min(duration / 3, 10 s); times at grade over the whole run; with seeds: means of WOB, ROP and command variation, worst seed for the safety figures",
        "ranking": "laws with any time at grade >= 3 rank below every law without; then by mean WOB",
        "target": {
            "definition": TARGET_DEFINITION,
            "met_on_every_scenario": if target_scored { json!(target_met) } else { Value::Null },
        },
        "failed_runs": failed,
        "failures": failure_summary(settings, runs, 3),
        "settings": settings,
        "scenarios": scenarios,
        "runs": runs,
    })
}

/// A case's figures in labelled units.
fn metrics_json(s: &Summary, oracle_wob_n: Option<f64>, baseline_wob_n: Option<f64>) -> Value {
    json!({
        "safe": s.safe(),
        "wob_mean_kn": n_to_kn(s.wob_mean_n),
        "rop_mean_m_per_h": m_per_s_to_m_per_h(s.rop_mean_m_s),
        "wob_of_oracle_percent": oracle_wob_n.map(|o| score::percent(s.wob_mean_n, o)),
        "wob_gain_percent": baseline_wob_n.map(|b| score::percent(s.wob_mean_n - b, b)),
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
    if !sc["no_vibration"].is_null() {
        rows.push(("ref".into(), "no vibration".into(), &sc["no_vibration"]));
    }
    // Failed runs last, unranked, without figures.
    for f in sc["failed_runs"].as_array().into_iter().flatten() {
        rows.push(("failed".into(), failed_name(f), f));
    }
    rows
}

/// A failed run's row name: "law external", "fixed 20 kN at 10 Hz, seed 1".
fn failed_name(f: &Value) -> String {
    format!(
        "{}{}",
        f["case"].as_str().unwrap_or("?"),
        f["seed"]
            .as_u64()
            .map_or(String::new(), |s| format!(", seed {s}"))
    )
}

/// "FAILED <case>: <error>", one line per failed run of a scenario.
fn failed_lines(sc: &Value) -> Vec<String> {
    sc["failed_runs"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|f| {
            format!(
                "FAILED {}: {}",
                failed_name(f),
                f["error"].as_str().unwrap_or("no error recorded")
            )
        })
        .collect()
}

/// The report's closing line on failed runs, if any failed.
fn failures_line(report: &Value) -> Option<String> {
    report["failures"].as_str().map(|f| format!("FAILED: {f}"))
}

/// One CSV field, quoted (a quote inside doubled).
fn csv_field(text: &str) -> String {
    format!("\"{}\"", text.replace('"', "\"\""))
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
        let mut head = format!("  {:>6}  {:<name_w$}", "rank", "law");
        let mut units = format!("  {:>6}  {:<name_w$}", "", "");
        for (h, u, _, _) in COLUMNS {
            let w = h.len().max(8);
            head.push_str(&format!("  {h:>w$}"));
            units.push_str(&format!("  {:>w$}", format!("[{u}]")));
        }
        out.push_str(&format!("{head}\n{units}\n"));
        for (rank, name, row) in rows {
            let mut line = format!("  {rank:>6}  {name:<name_w$}");
            for (h, _, key, d) in COLUMNS {
                let w = h.len().max(8);
                line.push_str(&format!("  {:>w$}", cell(row, key, *d)));
            }
            out.push_str(&format!("{line}\n"));
        }
        for n in not_run_lines(sc).into_iter().chain(failed_lines(sc)) {
            out.push_str(&format!("  {n}\n"));
        }
        if let Some(t) = target_line(sc) {
            out.push_str(&format!("  {t}\n"));
        }
    }
    if let Some(f) = failures_line(report) {
        out.push_str(&format!("\n{f}\n"));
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
    header.push_str(",safe,status,error");
    let mut lines = Vec::new();
    for sc in report["scenarios"].as_array().into_iter().flatten() {
        for (rank, name, row) in table_rows(sc) {
            let mut line = format!(
                "{},{rank},{}",
                sc["name"].as_str().unwrap_or("?"),
                csv_field(&name)
            );
            for (_, _, key, _) in COLUMNS {
                line.push_str(&format!(
                    ",{}",
                    row[*key].as_f64().map_or(String::new(), |x| x.to_string())
                ));
            }
            let failed = row["status"] == "failed";
            line.push_str(&format!(
                ",{},{},{}",
                if failed {
                    String::new()
                } else {
                    row["safe"].to_string()
                },
                if failed { "failed" } else { "ok" },
                row["error"].as_str().map_or(String::new(), csv_field)
            ));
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
        for n in failed_lines(sc) {
            md.push_str(&format!("\n**{n}**\n"));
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
    if let Some(f) = failures_line(report) {
        md.push_str(&format!("\n**{f}**\n"));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench_control::jobs::jobs;
    use crate::bench_control::RunMetrics;

    fn ran(wob_kn: f64) -> RunMetrics {
        RunMetrics {
            sim_time_s: 10.0,
            wob_mean_n: wob_kn * 1e3,
            time_in_grade_s: vec![10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..RunMetrics::default()
        }
    }

    /// A failed grid run is no oracle candidate (it might have been the
    /// best), a failed law run is in no row and misses the target, and
    /// every view names the failures.
    #[test]
    fn failed_runs_are_kept_out_of_every_aggregate_and_named() {
        let settings = crate::bench_control::jobs::tests::settings();
        // Scenario a: baseline, 10 kN, 20 kN, fixed, adaptive.
        let all = jobs(&settings);
        let runs = vec![
            RunRecord::new(all[0].clone(), &ran(50.0), 1.0),
            RunRecord::new(all[1].clone(), &ran(55.0), 1.0),
            RunRecord::failed(all[2].clone(), "the model diverged at tick 7".into()),
            RunRecord::new(all[3].clone(), &ran(54.0), 1.0),
            RunRecord::failed(all[4].clone(), "the controller crashed".into()),
        ];
        let r = build(Value::Null, &settings, &runs);
        let sc = &r["scenarios"][0];
        assert_eq!(sc["oracle"]["amplitude_kn"], 10.0, "{sc}");
        assert_eq!(sc["sweep"]["settings"][1]["status"], "failed");
        let laws = sc["laws"].as_array().unwrap();
        assert_eq!(laws.len(), 1);
        assert_eq!(laws[0]["law"], "fixed");
        assert_eq!(sc["adaptive_target"]["met"], false);
        assert_eq!(sc["adaptive_target"]["misses"][0], "1 of its runs failed");
        assert_eq!(r["target"]["met_on_every_scenario"], false);
        assert_eq!(r["failed_runs"], 2);
        let t = text(&r);
        assert!(
            t.contains("FAILED fixed 20 kN at 5 Hz: the model diverged at tick 7")
                && t.contains("FAILED law adaptive: the controller crashed")
                && t.contains("FAILED: 2 of 5 runs failed"),
            "{t}"
        );
        let (_, lines) = csv(&r);
        assert_eq!(
            lines.iter().filter(|l| l.contains(",failed,")).count(),
            2,
            "{lines:?}"
        );
        assert!(markdown(&r).contains("**FAILED law adaptive: the controller crashed**"));
    }
}
