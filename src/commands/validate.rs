//! `surfvib validate`: runs the validation suite of `surfvib_plant::validation`
//! in parallel and prints, for every entry, its section, name, expected and
//! obtained values and verdict. Exit code 1 when a hard check fails.
//!
//! `--markdown PATH` also writes the generated report (docs/validation.md).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Instant, SystemTime, UNIX_EPOCH};
use surfvib_shared::outln;

use serde_json::{json, Value};
use surfvib_plant::model::solver::TICK;
use surfvib_plant::model::{Model, ModelError, ModelSpec, DEFAULT_COURANT};
use surfvib_plant::validation::{
    self, all_cases, fields, parse_sweep_cell, tally, Case, Entry, Quality, Tally, Verdict,
    SECTIONS, SECTION_SWEEP,
};
use surfvib_shared::config::{Config, FrictionModel, NormalForce};

use crate::error::{CliError, CliResult};
use crate::output::{print_json, write_doc};
use crate::parallel;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON: {"entries": [...], "passed": .., "failed": ..}.
    #[arg(long)]
    pub json: bool,
    /// Also write the generated report here (docs/validation.md).
    #[arg(long, value_name = "PATH")]
    pub markdown: Option<PathBuf>,
    /// Shorter runs (as the tests use): quicker, less converged statistics.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub jobs: usize,
}

pub fn run(args: Args) -> CliResult {
    let quality = if args.quick {
        Quality::Quick
    } else {
        Quality::Full
    };
    let cases = all_cases();
    let started = Instant::now();
    let per_case: Vec<Vec<Entry>> = parallel::map(&cases, args.jobs, |c| run_case(c, quality));
    let wall = started.elapsed().as_secs_f64();
    let entries: Vec<Entry> = per_case.into_iter().flatten().collect();
    let t = tally(&entries);

    if args.json {
        let rows: Vec<Value> = entries.iter().map(entry_json).collect();
        print_json(&json!({
            "entries": rows,
            "passed": t.passed,
            "failed": t.failed,
            "agrees": t.agrees,
            "departs": t.departs,
            "info": t.info,
            "quick": args.quick,
            "wall_time_s": wall,
        }));
    } else {
        print_text(&entries);
        outln!("{}", summary_line(&t));
    }
    if let Some(path) = &args.markdown {
        write_doc(path, &markdown(&entries, &t, quality))?;
        if !args.json {
            outln!("wrote {}", path.display());
        }
    }
    if t.failed > 0 {
        return Err(CliError::failed(format!(
            "{} hard check{} failed",
            t.failed,
            if t.failed == 1 { "" } else { "s" }
        )));
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs one case; a panic inside it becomes a failed entry instead of
/// taking the whole report down.
fn run_case(case: &Case, quality: Quality) -> Vec<Entry> {
    let run = case.run;
    match std::panic::catch_unwind(move || run(quality)) {
        Ok(entries) => entries,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            vec![Entry::new(
                "case errors",
                case.name,
                "the case runs",
                format!("panicked: {msg}"),
                Verdict::Fail,
                "",
            )]
        }
    }
}

fn summary_line(t: &Tally) -> String {
    format!(
        "{} checks passed, {} failed; {} paper trends agree, {} depart",
        t.passed, t.failed, t.agrees, t.departs
    )
}

fn entry_json(e: &Entry) -> Value {
    json!({
        "section": e.section,
        "name": e.name,
        "expected": e.expected,
        "obtained": e.obtained,
        "verdict": e.verdict.as_str(),
        "note": e.note,
    })
}

fn print_text(entries: &[Entry]) {
    let mut section = "";
    for e in entries {
        if e.section != section {
            section = e.section;
            outln!();
            outln!("== {section} ==");
        }
        outln!("[{}] {}", e.verdict.label(), e.name);
        if !e.expected.is_empty() {
            outln!("    expected: {}", e.expected);
        }
        outln!("    obtained: {}", e.obtained);
        if !e.note.is_empty() {
            outln!("    note:     {}", e.note);
        }
    }
    outln!();
}

// ---- the generated page ----

/// Civil date (UTC) of a Unix time, by days-from-civil inverted (H. Hinnant).
fn utc_date(secs: u64) -> (i64, u32, u32) {
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

fn today() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = utc_date(secs);
    format!("{y:04}-{m:02}-{d:02}")
}

/// A table cell: no pipes, no newlines.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn markdown(entries: &[Entry], t: &Tally, quality: Quality) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Validation of the surfvib model");
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "Generated by `surfvib validate{} --markdown docs/validation.md` on {} (UTC). Do not edit: \
         rerun the command.",
        if quality == Quality::Quick { " --quick" } else { "" },
        today()
    );
    let _ = writeln!(md);
    let _ = writeln!(md, "**{}.**", summary_line(t));
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "Hard checks (PASS/FAIL) test the numerics against closed forms and the paper's totals; \
         a failure is a bug. Paper trends (AGREES/DEPARTS) compare with the paper's words, quoted \
         in *expected*; a departure is explained in the note with the numbers of the runs. INFO \
         rows are figures."
    );
    let _ = writeln!(md);
    model_choices(&mut md);

    for section in SECTIONS
        .iter()
        .copied()
        .chain(std::iter::once("case errors"))
    {
        let rows: Vec<&Entry> = entries.iter().filter(|e| e.section == section).collect();
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(md, "## {section}");
        let _ = writeln!(md);
        if section == SECTION_SWEEP {
            sweep_tables(&mut md, &rows);
        } else {
            let (tabular, verdicts): (Vec<&Entry>, Vec<&Entry>) = rows
                .iter()
                .partition(|e| e.verdict == Verdict::Info && fields(&e.obtained).is_some());
            verdict_table(&mut md, &verdicts);
            field_table(&mut md, &tabular);
        }
    }
    md
}

/// The stability bound of the elastoplastic wall spring at the default step,
/// found by asking the model for a contact far too stiff.
fn contact_bound(cfg: &Config) -> String {
    let mut stiff = cfg.clone();
    stiff.friction.presliding_m = 1e-12;
    let Ok(spec) = ModelSpec::from_config(&stiff, None) else {
        return String::new();
    };
    match Model::new(&spec) {
        Err(ModelError::ContactUnstable {
            dt, min_presliding, ..
        }) => format!(
            " the explicit step stays stable with the wall spring for delta >= {:.2} um at dt = \
             {:.4e} s (the model refuses a smaller presliding_m with exit 2)",
            min_presliding * 1e6,
            dt
        ),
        _ => String::new(),
    }
}

fn model_choices(md: &mut String) {
    let cfg = Config::paper_default();
    let f = &cfg.friction;
    let law = match f.model {
        FrictionModel::Elastoplastic if f.breakaway_ratio >= 1.0 => {
            "elastoplastic (Dupont et al. 2002) at breakaway_ratio 1: the spring-slider, elastic \
             to mu N, then sliding, with the paper's static/dynamic switch"
        }
        FrictionModel::Elastoplastic => {
            "elastoplastic (Dupont et al. 2002) with the paper's static/dynamic switch"
        }
        FrictionModel::Paper => "the paper's printed scheme, eqs. (15)-(18): sgn(du) mu N",
        FrictionModel::Dahl => "Dahl (eq. 11, i = 1) with the paper's static/dynamic switch",
        FrictionModel::Lugre => "LuGre with a Stribeck curve",
        FrictionModel::Coulomb => "Coulomb with a Karnopp stick window",
    };
    let normal = match f.normal_force {
        NormalForce::Gravity => {
            "gravity only (w sin alpha): reproduces the paper's 173/144 kN totals"
        }
        NormalForce::Full => "full eq. (10) (tension x curvature + gravity)",
    };
    let _ = writeln!(md, "## Model choices and defaults");
    let _ = writeln!(md);
    let _ = writeln!(md, "The paper case is `configs/paper.toml` (embedded):");
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "- friction: {law}; mu_s = {}, mu_d = {}, switch at |v| = {} m/s;",
        f.mu_static, f.mu_dynamic, f.v_critical_m_s
    );
    let _ = writeln!(
        md,
        "- pre-sliding displacement {} um (not given by the paper; tangential stiffness K = mu_d F_n / \
         delta). No measured value for steel on rock or filter cake was found; published proxies \
         put it at micrometres to about 100 um (LuGre's sigma0 = 1e5 N/m per N of friction, i.e. \
         10 um, Canudas de Wit et al. 1995; rock friction slip distances 1-100 um, Dieterich \
         1979); the old default of 1 mm had no source. This law is the default for what sections \
         12-15 show: where the reverse travel is well beyond delta its mean friction meets the \
         rigid closed form (section 12), it does not creep under a bias plus a small ripple \
         (Dahl does: section 13), its released friction power stays below the power the \
         vibrator puts in (section 14), and its wave dies where rigid Coulomb friction says \
         (section 15). Section 11 shows the sensitivity to delta (5-100 um), breakaway_ratio and \
         the contact damping;",
        f.presliding_m * 1e6
    );
    let _ = writeln!(
        md,
        "- contact damping sigma1 = 2 zeta sqrt(K m) while the contact is elastic, zeta = {} \
         (Canudas de Wit et al. 1995 damp the bristle near critically); without it the elastic \
         contact rings at its own frequency and the running RMS depends on the grid (section 11);{}",
        f.contact_damping_ratio,
        contact_bound(&cfg)
    );
    let _ = writeln!(
        md,
        "- fluid drag c = {} N s/m^2 (not given by the paper); section 11 shows the sensitivity;",
        cfg.fluid.drag_n_s_per_m2
    );
    let _ = writeln!(md, "- normal force: {normal};");
    let _ = writeln!(
        md,
        "- the other laws for comparison: LuGre (Stribeck velocity {} m/s, bristle damping ratio {}), \
         Coulomb-Karnopp (window {} m/s);",
        f.stribeck_velocity_m_s, f.lugre_damping_ratio, f.karnopp_window_m_s
    );
    let _ = writeln!(
        md,
        "- bit: ROP = K' (WOB - WOB_cri)^a with K' = {} m/s per kN, WOB_cri = {} kN, a = {}; \
         hook load by eq. (12) from the static-friction slack-off at the nominal WOB ({} kN);",
        cfg.bit.rop_coefficient_m_per_s_per_kn,
        cfg.bit.wob_critical_kn,
        cfg.bit.wob_exponent,
        cfg.operation.nominal_wob_kn
    );
    let mut dt_line = format!(
        "- time step: by default DEFAULT_COURANT = {DEFAULT_COURANT} of the stability limit of \
         eq. (23), rounded down to a whole divisor of the real-time tick TICK = {} ms",
        TICK * 1e3
    );
    if let Ok(spec) = ModelSpec::from_config(&cfg, None) {
        if let Ok(m) = Model::new(&spec) {
            let _ = write!(
                dt_line,
                "; for the paper case (h = {} m, {} nodes) dt = {:.4e} s, Courant {:.3} \
                 (limit {:.4e} s; the paper's tau = 5e-5 s is Courant {:.3})",
                m.grid().h,
                m.nodes(),
                m.dt(),
                m.dt() / m.stability_limit(),
                m.stability_limit(),
                5e-5 / m.stability_limit()
            );
        }
    }
    let _ = writeln!(md, "{dt_line}.");
    let _ = writeln!(md);
}

fn verdict_table(md: &mut String, rows: &[&Entry]) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(md, "| check | expected | obtained | verdict | note |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for e in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | **{}** | {} |",
            cell(&e.name),
            cell(&e.expected),
            cell(&e.obtained),
            e.verdict.label(),
            cell(&e.note)
        );
    }
    let _ = writeln!(md);
}

/// Info rows whose `obtained` is `key: value | ...`: one column per key.
fn field_table(md: &mut String, rows: &[&Entry]) {
    if rows.is_empty() {
        return;
    }
    let keys: Vec<&str> = fields(&rows[0].obtained)
        .unwrap_or_default()
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    let _ = writeln!(md, "| case | {} |", keys.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(keys.len()));
    for e in rows {
        let f = fields(&e.obtained).unwrap_or_default();
        let values: Vec<String> = keys
            .iter()
            .map(|k| {
                f.iter()
                    .find(|(key, _)| key == k)
                    .map_or(String::new(), |(_, v)| cell(v))
            })
            .collect();
        let _ = writeln!(md, "| {} | {} |", cell(&e.name), values.join(" | "));
    }
    let mut notes: Vec<&str> = rows
        .iter()
        .map(|e| e.note.as_str())
        .filter(|n| !n.is_empty())
        .collect();
    notes.dedup();
    for n in notes {
        let _ = writeln!(md);
        let _ = writeln!(md, "{n}.");
    }
    let _ = writeln!(md);
}

/// Table-2 cells list at most this many grade intervals.
const MAX_INTERVALS: usize = 6;

/// The sweep: the Table-2-like grade layout, the WOB/RMS table, then the claims.
fn sweep_tables(md: &mut String, rows: &[&Entry]) {
    let cells: Vec<(f64, f64, &Entry)> = rows
        .iter()
        .filter_map(|e| parse_sweep_cell(&e.name).map(|(a, f)| (a, f, *e)))
        .collect();
    let claims: Vec<&Entry> = rows
        .iter()
        .copied()
        .filter(|e| parse_sweep_cell(&e.name).is_none())
        .collect();
    let mut amps: Vec<f64> = cells.iter().map(|c| c.0).filter(|&a| a > 0.0).collect();
    amps.sort_by(f64::total_cmp);
    amps.dedup();
    let mut freqs: Vec<f64> = cells.iter().filter(|c| c.0 > 0.0).map(|c| c.1).collect();
    freqs.sort_by(f64::total_cmp);
    freqs.dedup();
    let field = |e: &Entry, key: &str| -> String {
        fields(&e.obtained)
            .and_then(|f| {
                f.into_iter()
                    .find(|(k, _)| *k == key)
                    .map(|(_, v)| v.to_string())
            })
            .unwrap_or_default()
    };
    let grades_cell = |e: &Entry| -> String {
        let g = field(e, "grades");
        let n = g.split(", ").count();
        if n <= MAX_INTERVALS {
            cell(&g).replace(", ", "<br>")
        } else {
            format!(
                "{} intervals; by grade {}",
                n,
                cell(&field(e, "length by grade")).replace(", ", "<br>")
            )
        }
    };
    let find = |a: f64, f: f64| cells.iter().find(|c| c.0 == a && c.1 == f).map(|c| c.2);
    let baseline = cells.iter().find(|c| c.0 == 0.0).map(|c| c.2);

    let _ = writeln!(
        md,
        "Grade by depth interval (m), as the paper's Table 2 (\"0~1230: 0, ~1755: 1\": grade 0 from \
         0 to 1230 m, grade 1 to 1755 m). Where the standing wave splits the string into more than \
         {MAX_INTERVALS} intervals the cell gives the length of string in each grade instead (the \
         full list is in `surfvib validate --json`):"
    );
    let _ = writeln!(md);
    let header: Vec<String> = freqs
        .iter()
        .map(|f| format!("{} Hz", validation_num(*f)))
        .collect();
    let _ = writeln!(md, "| kN \\ Hz | 0 | {} |", header.join(" | "));
    let _ = writeln!(md, "|---|---|{}", "---|".repeat(freqs.len()));
    for &a in &amps {
        let base = baseline.map_or(String::new(), &grades_cell);
        let row: Vec<String> = freqs
            .iter()
            .map(|&f| find(a, f).map_or(String::new(), &grades_cell))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            validation_num(a),
            base,
            row.join(" | ")
        );
    }
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "Mean WOB / WOB std / largest running RMS anywhere / near-bit RMS / where the vibrator's envelope cut the force (the limit and the share of the time; - never):"
    );
    let _ = writeln!(md);
    let _ = writeln!(md, "| kN \\ Hz | 0 | {} |", header.join(" | "));
    let _ = writeln!(md, "|---|---|{}", "---|".repeat(freqs.len()));
    let summary = |e: &Entry| {
        format!(
            "{}<br>{}<br>{}<br>{}<br>{}",
            field(e, "mean WOB"),
            field(e, "WOB std"),
            field(e, "rms max"),
            field(e, "near-bit rms"),
            field(e, "envelope")
        )
    };
    for &a in &amps {
        let base = baseline.map_or(String::new(), &summary);
        let row: Vec<String> = freqs
            .iter()
            .map(|&f| find(a, f).map_or(String::new(), &summary))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            validation_num(a),
            base,
            row.join(" | ")
        );
    }
    let _ = writeln!(md);
    if let Some(e) = cells.first() {
        let _ = writeln!(md, "{}.", e.2.note);
        let _ = writeln!(md);
    }
    verdict_table(md, &claims);
}

/// 10, 0.5: the number as the validation names write it.
fn validation_num(x: f64) -> String {
    // parse_sweep_cell(sweep_cell_name(..)) round-trips, so reuse the name format.
    let name = validation::sweep_cell_name(x, 0.0);
    name.split(" kN").next().unwrap_or_default().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(utc_date(0), (1970, 1, 1));
        assert_eq!(utc_date(951_782_400), (2000, 2, 29));
        assert_eq!(utc_date(1_709_251_199), (2024, 2, 29));
        assert_eq!(utc_date(1_735_689_600), (2025, 1, 1));
    }
}
