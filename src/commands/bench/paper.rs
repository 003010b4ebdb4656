//! The paper's sweep results (Table 2 and its claims), transcribed, and the
//! markdown that sets them beside a `surfvib sweep --json` of the same cases.

use serde_json::Value;

/// Grade-interval boundaries (m from surface) of Table 2, per amplitude (kN)
/// and frequency (Hz), as printed. The paper marks each interval's grade by
/// shading, which the reference text does not keep, so only the boundaries
/// can be compared; its 10 kN row is garbled in the reference (cells shifted,
/// first intervals of 10 and 20 Hz missing) and is given as far as it reads.
pub const TABLE_2: &[(f64, f64, &str)] = &[
    (10.0, 25.0, "0~1600, ~4200"),
    (10.0, 30.0, "0~1750, ~2330, ~4170, ~4200"),
    (10.0, 10.0, "(?)~1750, ~3530, ~4170"),
    (10.0, 20.0, "(?)~2450, ~4150, ~4200"),
    (20.0, 0.5, "0~1230, ~1755, ~2780, ~4095, ~4180"),
    (20.0, 1.0, "0~1520, ~4110, ~4180, ~4200"),
    (20.0, 5.0, "0~1660, ~1940, ~3970, ~4175, ~4200"),
    (20.0, 10.0, "0~1920, ~2330, ~4170, ~4200"),
    (20.0, 20.0, "0~1415, ~4180, ~4200"),
    (20.0, 25.0, "0~1865, ~4180, ~4200"),
    (20.0, 30.0, "0~1895, ~4180, ~4200"),
    (30.0, 0.5, "0~1455, ~1890, ~1915, ~4200"),
    (30.0, 1.0, "0~555, ~1620, ~1790, ~1915, ~4200"),
    (30.0, 5.0, "0~1775, ~2220, ~2285, ~4160, ~4200"),
    (30.0, 10.0, "0~2210, ~2555, ~4160, ~4200"),
    (30.0, 20.0, "0~2075, ~4175, ~4200"),
    (30.0, 25.0, "0~275, ~2130, ~4165, ~4200"),
    (30.0, 30.0, "0~1570, ~2155, ~4165, ~4200"),
];

/// The amplitudes (kN) and frequencies (Hz) of Table 2.
pub const AMPLITUDES: [f64; 3] = [10.0, 20.0, 30.0];
pub const FREQUENCIES: [f64; 7] = [0.5, 1.0, 5.0, 10.0, 20.0, 25.0, 30.0];

fn paper_cell(amplitude_kn: f64, frequency_hz: f64) -> &'static str {
    TABLE_2
        .iter()
        .find(|(a, f, _)| *a == amplitude_kn && *f == frequency_hz)
        .map_or("(not printed)", |c| c.2)
}

/// Our grade intervals as Table 2 writes them, with the grade after each:
/// "0~1230: 1, ~4200: 0".
fn our_cell(case: &Value) -> String {
    let Some(intervals) = case["grade_intervals"].as_array() else {
        return "?".to_string();
    };
    intervals
        .iter()
        .enumerate()
        .map(|(i, iv)| {
            let to = iv["to_m"].as_f64().unwrap_or(f64::NAN);
            let g = &iv["grade"];
            if i == 0 {
                format!("{:.0}~{to:.0}: {g}", iv["from_m"].as_f64().unwrap_or(0.0))
            } else {
                format!("~{to:.0}: {g}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn case_at(sweep: &Value, amplitude_kn: f64, frequency_hz: f64) -> Option<&Value> {
    sweep["cases"].as_array()?.iter().find(|c| {
        c["amplitude_kn"].as_f64() == Some(amplitude_kn)
            && c["frequency_hz"].as_f64() == Some(frequency_hz)
    })
}

/// The frequency with the highest mean WOB at one amplitude, with that WOB (kN).
fn best_frequency(sweep: &Value, amplitude_kn: f64) -> Option<(f64, f64)> {
    FREQUENCIES
        .iter()
        .filter_map(|&f| Some((f, case_at(sweep, amplitude_kn, f)?["wob_mean_kn"].as_f64()?)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The side-by-side section for docs/benchmarks.md. `sweep` is the JSON of
/// `surfvib sweep --amplitudes 10,20,30 --frequencies 0.5,...,30 --json`.
pub fn markdown(sweep: &Value, provenance_line: &str, heat_maps: &[String]) -> String {
    let mut md = String::new();
    md.push_str("## Against the paper: the amplitude x frequency sweep (Table 2)\n\n");
    md.push_str(provenance_line);
    md.push_str("\n\n");
    md.push_str(
        "The paper's case (4200 m horizontal well, Dahl friction, 60 kN nominal WOB) under every \
         exciting force of its Table 2. The paper's grades are shading in its table, which the \
         reference text does not keep: its column gives the interval boundaries only; ours gives \
         each interval's grade (Table 1: 0 below 0.5 g RMS, 1 to 1 g, 2 to 2 g, 3 to 3 g, ...). \
         Why the two differ is worked through in docs/validation.md (section \"sweep\").\n\n",
    );
    for pic in heat_maps {
        md.push_str(&format!("![]({pic})\n\n"));
    }
    md.push_str("### The paper's claims\n\n| claim (paper) | ours | agrees |\n|---|---|---|\n");
    for &a in &AMPLITUDES {
        if let Some((f, wob)) = best_frequency(sweep, a) {
            let at10 = case_at(sweep, a, 10.0)
                .and_then(|c| c["wob_mean_kn"].as_f64())
                .unwrap_or(f64::NAN);
            md.push_str(&format!(
                "| {a:.0} kN: optimum near 10 Hz (\"5 Hz to 10 Hz is the optimum frequency range\") \
                 | highest mean WOB at {f} Hz ({wob:.1} kN; {at10:.1} kN at 10 Hz) | {} |\n",
                yes_no((5.0..=10.0).contains(&f))
            ));
        }
        let near_bit: Vec<String> = FREQUENCIES
            .iter()
            .filter_map(|&f| {
                let g = case_at(sweep, a, f)?["rms_near_bit_g"].as_f64()?;
                Some(format!("{f} Hz {g:.2} g"))
            })
            .collect();
        let all_two = FREQUENCIES.iter().all(|&f| {
            case_at(sweep, a, f)
                .and_then(|c| c["rms_near_bit_g"].as_f64())
                .is_some_and(|g| (1.0..2.0).contains(&g))
        });
        md.push_str(&format!(
            "| {a:.0} kN: near bit always grade 2 (1-2 g RMS) | near-bit RMS: {} | {} |\n",
            near_bit.join(", "),
            yes_no(all_two)
        ));
        let hot: Vec<String> = FREQUENCIES
            .iter()
            .filter(|&&f| {
                case_at(sweep, a, f)
                    .and_then(|c| c["max_grade"].as_u64())
                    .is_some_and(|g| g >= 3)
            })
            .map(|f| format!("{f} Hz"))
            .collect();
        let expected: Vec<String> = if a >= 30.0 {
            vec!["0.5 Hz".into(), "30 Hz".into()]
        } else {
            Vec::new()
        };
        md.push_str(&format!(
            "| {a:.0} kN: grade 3 {} | grade 3 or more at: {} | {} |\n",
            if expected.is_empty() {
                "nowhere".to_string()
            } else {
                "only below 1 Hz and above 25 Hz".to_string()
            },
            if hot.is_empty() {
                "nowhere".to_string()
            } else {
                hot.join(", ")
            },
            yes_no(hot == expected)
        ));
    }
    md.push_str(
        "\n### Grade by depth, cell by cell\n\n| amplitude | frequency | paper: boundaries (m) | ours: \
         boundaries (m): grade | our mean WOB |\n|---:|---:|---|---|---:|\n",
    );
    if let Some(base) = case_at(sweep, 0.0, 0.0) {
        md.push_str(&format!(
            "| 0 kN | - | 0~4200 | {} | {:.1} kN |\n",
            our_cell(base),
            base["wob_mean_kn"].as_f64().unwrap_or(f64::NAN)
        ));
    }
    for &a in &AMPLITUDES {
        for &f in &FREQUENCIES {
            let Some(c) = case_at(sweep, a, f) else {
                continue;
            };
            md.push_str(&format!(
                "| {a:.0} kN | {f} Hz | {} | {} | {:.1} kN |\n",
                paper_cell(a, f),
                our_cell(c),
                c["wob_mean_kn"].as_f64().unwrap_or(f64::NAN)
            ));
        }
    }
    md.push('\n');
    md
}

fn yes_no(ok: bool) -> &'static str {
    if ok {
        "yes"
    } else {
        "no"
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    #[test]
    fn sets_paper_and_ours_side_by_side() {
        let sweep = json!({"cases": [
            {"amplitude_kn": 0.0, "frequency_hz": 0.0, "wob_mean_kn": 60.0, "rms_near_bit_g": 0.0,
             "max_grade": 0, "grade_intervals": [{"from_m": 0.0, "to_m": 4200.0, "grade": 0}]},
            {"amplitude_kn": 20.0, "frequency_hz": 10.0, "wob_mean_kn": 150.0, "rms_near_bit_g": 1.5,
             "max_grade": 2, "grade_intervals": [{"from_m": 0.0, "to_m": 1900.0, "grade": 2},
                                                 {"from_m": 1900.0, "to_m": 4200.0, "grade": 1}]},
            {"amplitude_kn": 20.0, "frequency_hz": 5.0, "wob_mean_kn": 120.0, "rms_near_bit_g": 0.4,
             "max_grade": 1, "grade_intervals": [{"from_m": 0.0, "to_m": 4200.0, "grade": 1}]},
        ]});
        let md = super::markdown(&sweep, "Command: `x`", &[]);
        assert!(
            md.contains(
                "| 20 kN | 10 Hz | 0~1920, ~2330, ~4170, ~4200 | 0~1900: 2, ~4200: 1 | 150.0 kN |"
            ),
            "{md}"
        );
        assert!(
            md.contains("highest mean WOB at 10 Hz (150.0 kN; 150.0 kN at 10 Hz) | yes"),
            "{md}"
        );
        assert!(
            md.contains("| 0 kN | - | 0~4200 | 0~4200: 0 | 60.0 kN |"),
            "{md}"
        );
    }
}
