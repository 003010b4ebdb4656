//! Survey CSV parsing never panics and names the line; a config that passes
//! validation but is extreme (every number of the paper's config set to a
//! huge, tiny, negative or non-finite value) builds a model or gives an
//! error, never a panic or an out-of-memory abort.

use std::path::Path;

use proptest::prelude::*;
use surfvib_plant::model::trajectory::{Trajectory, TrajectoryError};
use surfvib_plant::model::{Model, ModelError, ModelSpec};
use surfvib_shared::config::{Config, PAPER_TOML};

fn survey_text() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/surveys/3d-build-turn.csv");
    std::fs::read_to_string(p).unwrap()
}

/// A row-level refusal says which line.
fn check_survey_error(e: &TrajectoryError) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(!msg.trim().is_empty());
    match e {
        TrajectoryError::BadHeader { line, .. }
        | TrajectoryError::ExtraColumns { line, .. }
        | TrajectoryError::WrongFieldCount { line, .. }
        | TrajectoryError::NotANumber { line, .. } => {
            prop_assert!(
                msg.contains(&format!("line {line}")),
                "names the line: {msg}"
            );
        }
        TrajectoryError::NonFinite { field, .. } => {
            prop_assert!(msg.contains(field) && msg.contains("line"), "{msg}");
        }
        TrajectoryError::InclinationOutOfRange { .. }
        | TrajectoryError::MdNotIncreasing { .. }
        | TrajectoryError::FirstMdNotZero { .. }
        | TrajectoryError::DoglegTooLarge { .. } => {
            prop_assert!(msg.contains("line"), "names the line: {msg}");
        }
        _ => {}
    }
    Ok(())
}

fn parse_survey(text: &str) -> Result<(), TestCaseError> {
    match Trajectory::from_survey_csv(text) {
        Ok(t) => {
            // A survey that parses gives finite geometry everywhere.
            let td = t.td();
            prop_assert!(td.is_finite() && td > 0.0);
            for f in [0.0, 0.37, 1.0] {
                let p = t.point(f * td);
                prop_assert!(p.tvd.is_finite() && p.inc.is_finite(), "{:?}", p);
            }
        }
        Err(e) => check_survey_error(&e)?,
    }
    Ok(())
}

fn field_text() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e400".to_string()),
        Just("-1e308".to_string()),
        Just("4.9e-324".to_string()),
        Just("-0".to_string()),
        Just("".to_string()),
        Just("abc".to_string()),
        Just("1,2".to_string()),
        Just("\"5\"".to_string()),
        Just("0x10".to_string()),
        Just("\u{feff}1".to_string()),
        Just("1\u{200b}".to_string()),
        Just("１２".to_string()),
        any::<f64>().prop_map(|x| format!("{x}")),
        (-400.0..5000.0f64).prop_map(|x| format!("{x}")),
        any::<String>(),
    ]
}

#[derive(Debug, Clone)]
enum Edit {
    Field(usize, usize, String),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Append(String),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<usize>(), 0..4usize, field_text()).prop_map(|(l, f, t)| Edit::Field(l, f, t)),
        1 => any::<usize>().prop_map(Edit::DeleteLine),
        1 => any::<usize>().prop_map(Edit::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        1 => any::<String>().prop_map(Edit::Append),
    ]
}

fn apply(lines: &mut Vec<String>, e: &Edit) {
    let n = lines.len().max(1);
    match e {
        Edit::Field(l, f, t) => {
            if let Some(line) = lines.get_mut(l % n) {
                let mut fields: Vec<String> = line.split(',').map(str::to_string).collect();
                if *f < fields.len() {
                    fields[*f] = t.clone();
                } else {
                    fields.push(t.clone());
                }
                *line = fields.join(",");
            }
        }
        Edit::DeleteLine(l) => {
            if !lines.is_empty() {
                lines.remove(l % n);
            }
        }
        Edit::DuplicateLine(l) => {
            if let Some(line) = lines.get(l % n).cloned() {
                lines.insert(l % n, line);
            }
        }
        Edit::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
        }
        Edit::Append(t) => lines.push(t.clone()),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_is_not_a_survey_and_never_panics(text in any::<String>()) {
        parse_survey(&text)?;
    }

    #[test]
    fn csv_shaped_noise_never_panics(
        bytes in prop::collection::vec(prop::sample::select(b"md_incazi,\n\r#.-+e0123456789 nafi".to_vec()), 0..300)
    ) {
        parse_survey(&String::from_utf8(bytes).unwrap())?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn mutated_surveys_never_panic_and_refusals_name_the_line(
        edits in prop::collection::vec(edit(), 1..5)
    ) {
        let mut lines: Vec<String> = survey_text().lines().map(str::to_string).collect();
        for e in &edits {
            apply(&mut lines, e);
        }
        parse_survey(&lines.join("\n"))?;
    }
}

#[test]
fn the_acceptance_bad_survey_names_line_3_and_the_column() {
    let e = Trajectory::from_survey_csv("md_m,inc_deg,azi_deg\n0,0,0\n100,abc,0\n").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("line 3") && msg.contains("inc_deg") && msg.contains("abc"),
        "{msg}"
    );
}

/// The value text of every `key = number` line of `text`: (byte range).
fn number_values(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if let Some(eq) = line.find('=') {
            let value = line[eq + 1..].trim_start();
            let start =
                offset + line.len() - line[eq + 1..].len() + (line[eq + 1..].len() - value.len());
            let end_rel = value
                .find(|c: char| c.is_whitespace() || c == '#')
                .unwrap_or(value.len());
            if value[..end_rel].parse::<f64>().is_ok() {
                out.push((start, start + end_rel));
            }
        }
        offset += line.len();
    }
    out
}

/// Every number of the paper's config, set in turn to each extreme value:
/// the config is refused (naming the field) or, if it passes validation,
/// the model is built or refused with an error. Exhaustive, deterministic.
#[test]
fn extreme_values_in_every_field_give_errors_not_panics() {
    let extremes = [
        "0",
        "-0.0",
        "-1",
        "1e-300",
        "4.9e-324",
        "1e-9",
        "1e9",
        "1e300",
        "1.7976931348623157e308",
        "nan",
        "inf",
        "-inf",
    ];
    let spans = number_values(PAPER_TOML);
    assert!(spans.len() > 20, "found the config's numbers");
    let (mut refused, mut built, mut model_errors) = (0, 0, 0);
    for &(a, b) in &spans {
        for x in extremes {
            let text = format!("{}{}{}", &PAPER_TOML[..a], x, &PAPER_TOML[b..]);
            let config = match Config::from_toml_str(&text, "extreme.toml") {
                Ok(c) => c,
                Err(e) => {
                    assert!(e.to_string().starts_with("extreme.toml"), "{e}");
                    refused += 1;
                    continue;
                }
            };
            let spec = match ModelSpec::from_config(&config, None) {
                Ok(s) => s,
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    model_errors += 1;
                    continue;
                }
            };
            match Model::new(&spec) {
                Ok(m) => {
                    assert!(m.dt().is_finite() && m.dt() > 0.0);
                    built += 1;
                }
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    model_errors += 1;
                }
            }
        }
    }
    assert!(
        refused > 0 && built > 0,
        "refused {refused}, built {built}, model errors {model_errors}"
    );
}

#[test]
fn absurd_dx_and_dt_are_errors_before_any_allocation() {
    let mut config = Config::from_toml_str(PAPER_TOML, "paper.toml").unwrap();
    config.numerics.dx_m = 4.9e-324;
    let spec = ModelSpec::from_config(&config, None).unwrap();
    let Err(e) = Model::new(&spec) else {
        panic!("not refused")
    };
    assert!(matches!(e, ModelError::TooManyNodes { .. }), "{e}");
    assert!(e.to_string().contains("dx = "), "{e}");

    config.numerics.dx_m = 5.0;
    config.numerics.dt_s = Some(1e-300);
    let spec = ModelSpec::from_config(&config, None).unwrap();
    let Err(e) = Model::new(&spec) else {
        panic!("not refused")
    };
    assert!(matches!(e, ModelError::TimeStepTooSmall(_)), "{e}");
    assert!(e.to_string().contains("dt = "), "{e}");
}
