//! Unit tests of parsing, loading and printing; the validation rules are in
//! `rules`.

use std::path::Path;

use super::*;

mod rules;

const ORIGIN: &str = "test.toml";

fn parse(text: &str) -> Result<Config, ConfigError> {
    Config::from_toml_str(text, ORIGIN)
}

/// `PAPER_TOML` with `from` (which must occur exactly once) replaced by `to`.
fn paper_with(from: &str, to: &str) -> String {
    assert_eq!(
        PAPER_TOML.matches(from).count(),
        1,
        "{from:?} in paper.toml"
    );
    PAPER_TOML.replacen(from, to, 1)
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text.find(needle).expect("needle present");
    text[..at].matches('\n').count() + 1
}

fn expect_parse(text: &str) -> (Option<usize>, Option<usize>, Option<String>, String, String) {
    match parse(text) {
        Err(e @ ConfigError::Parse { .. }) => {
            let shown = e.to_string();
            let ConfigError::Parse {
                line,
                column,
                key,
                message,
                ..
            } = e
            else {
                unreachable!()
            };
            (line, column, key, message, shown)
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn two_sections(lengths: [Option<f64>; 2]) -> impl Fn(&mut Config) {
    move |c: &mut Config| {
        let s = c.string.sections[0].clone();
        c.string.sections = lengths
            .iter()
            .map(|&length_m| Section {
                length_m,
                ..s.clone()
            })
            .collect();
    }
}

#[test]
fn paper_default_parses_and_validates() {
    let c = Config::paper_default();
    assert!(c.validate_all().is_empty(), "{:?}", c.validate_all());
    let p = c.well.profile.expect("the paper's well is a profile");
    assert_eq!(
        (p.kickoff_md_m, p.landing_md_m, p.td_md_m),
        (1290.0, 2190.0, 4200.0)
    );
    let s = &c.string.sections[0];
    assert_eq!((s.od_m, s.id_m, s.length_m), (0.127, 0.1086, None));
    assert_eq!((c.friction.mu_static, c.friction.mu_dynamic), (0.30, 0.25));
    // The paper's build rate lands the well horizontal.
    let inc = p.build_rate_deg_per_30m * (p.landing_md_m - p.kickoff_md_m) / 30.0;
    assert!((inc - 90.0).abs() < 0.1, "{inc}");
}

#[test]
fn to_toml_round_trips() {
    let c = Config::paper_default();
    let text = c.to_toml();
    assert_eq!(parse(&text).expect("re-parses"), c, "{text}");

    // Every optional field set, so that Some/None both survive.
    let mut full = c.clone();
    full.well.survey = Some("surveys/well a.csv".into());
    full.numerics.dt_s = Some(5e-5);
    full.string.sections = vec![
        Section {
            name: "collars".into(),
            od_m: 0.1651,
            id_m: 0.0714,
            length_m: Some(120.5),
            density_kg_m3: 7850.0,
            youngs_modulus_pa: 2.1e11,
        },
        c.string.sections[0].clone(),
    ];
    full.operation.amplitude_kn = 12.5;
    full.friction.model = FrictionModel::Lugre;
    full.friction.normal_force = NormalForce::Full;
    full.operation.excitation = Excitation::Displacement;
    let text = full.to_toml();
    assert_eq!(parse(&text).expect("re-parses"), full, "{text}");
}

#[test]
fn unknown_top_level_key_names_it_with_line() {
    let text = format!("# one\n# two\nno_such_section = 1\n{PAPER_TOML}");
    let (line, column, _, message, shown) = expect_parse(&text);
    assert!(message.contains("no_such_section"), "{message}");
    assert_eq!((line, column), (Some(3), Some(1)), "{shown}");
    assert!(shown.starts_with("test.toml:3:1: "), "{shown}");
    assert!(!shown.contains('\n'), "{shown}");
}

#[test]
fn unknown_nested_key_names_it_and_the_expected_ones() {
    let text = paper_with("mu_static = 0.30", "mu_statc = 0.30");
    let (line, column, _, message, shown) = expect_parse(&text);
    assert!(message.contains("mu_statc"), "{message}");
    assert!(
        message.contains("mu_static"),
        "expected keys listed: {message}"
    );
    assert_eq!(line, Some(line_of(&text, "mu_statc")), "{shown}");
    assert_eq!(column, Some(1), "{shown}");
}

#[test]
fn unknown_key_in_array_of_tables_is_refused() {
    let text = paper_with("od_m = 0.127", "od_m = 0.127\nwall_mm = 9.2");
    let (line, _, _, message, shown) = expect_parse(&text);
    assert!(message.contains("wall_mm"), "{message}");
    assert_eq!(line, Some(line_of(&text, "wall_mm")), "{shown}");
}

#[test]
fn wrong_type_points_at_the_value() {
    let text = paper_with("od_m = 0.127", "od_m = \"wide\"");
    let (line, column, key, message, shown) = expect_parse(&text);
    assert_eq!(line, Some(line_of(&text, "\"wide\"")), "{shown}");
    assert_eq!(column, Some(8), "{shown}");
    assert!(
        message.contains("string") || message.contains("invalid type"),
        "{message}"
    );
    // The key path is a bonus toml gives; when present it must be this key.
    if let Some(key) = key {
        assert!(key.ends_with("od_m"), "{key}");
    }
}

#[test]
fn bad_enum_value_lists_the_variants() {
    let text = paper_with("model = \"elastoplastic\"", "model = \"stribeck\"");
    let (line, _, _, message, _) = expect_parse(&text);
    assert!(
        message.contains("stribeck") && message.contains("lugre"),
        "{message}"
    );
    assert_eq!(line, Some(line_of(&text, "stribeck")));
}

#[test]
fn syntax_error_has_line_and_column_on_one_line() {
    let text = paper_with("[fluid]", "[fluid");
    let (line, column, _, _, shown) = expect_parse(&text);
    assert_eq!(line, Some(line_of(&text, "[fluid")), "{shown}");
    assert!(column.is_some(), "{shown}");
    assert!(!shown.contains('\n'), "{shown}");
}

#[test]
fn missing_fields_are_named() {
    let (_, _, _, message, shown) = expect_parse("");
    assert!(message.contains("missing field `well`"), "{message}");
    assert!(shown.starts_with("test.toml"), "{shown}");

    let at = PAPER_TOML.find("[bit]").unwrap();
    let end = PAPER_TOML.find("[operation]").unwrap();
    let text = format!("{}{}", &PAPER_TOML[..at], &PAPER_TOML[end..]);
    let (_, _, _, message, _) = expect_parse(&text);
    assert!(message.contains("missing field `bit`"), "{message}");

    let text = paper_with("mu_dynamic = 0.25\n", "");
    let (_, _, _, message, _) = expect_parse(&text);
    assert!(message.contains("mu_dynamic"), "{message}");
}

#[test]
fn integers_are_accepted_for_floats_and_defaults_fill_in() {
    let text = paper_with("td_md_m = 4200.0", "td_md_m = 4200");
    assert_eq!(parse(&text).unwrap().well.profile.unwrap().td_md_m, 4200.0);

    let at = PAPER_TOML.find("[numerics]").unwrap();
    let c = parse(&PAPER_TOML[..at]).expect("numerics is optional");
    assert_eq!(c.numerics, Numerics::default());
    assert_eq!(c.friction.karnopp_window_m_s, 1e-4);
}

#[test]
fn bom_is_tolerated() {
    let text = format!("\u{feff}{PAPER_TOML}");
    assert_eq!(parse(&text).unwrap(), Config::paper_default());
}

#[test]
fn garbage_bytes_are_an_error_not_a_panic() {
    match Config::from_toml_bytes(b"\x00\xff\xfe garbage [[[", ORIGIN) {
        Err(
            e @ ConfigError::NotUtf8 {
                offset: 1, line: 1, ..
            },
        ) => {
            let shown = e.to_string();
            assert!(
                shown.contains("test.toml") && shown.contains("UTF-8"),
                "{shown}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Valid UTF-8 but not TOML.
    assert!(matches!(
        Config::from_toml_bytes(b"\x00 garbage [[[", ORIGIN),
        Err(ConfigError::Parse { .. })
    ));
    let mut bytes = PAPER_TOML.as_bytes().to_vec();
    bytes.extend_from_slice(b"\n# caf\xe9\n");
    match Config::from_toml_bytes(&bytes, ORIGIN) {
        Err(ConfigError::NotUtf8 { offset, line, .. }) => {
            assert_eq!(offset, bytes.len() - 2);
            assert_eq!(line, PAPER_TOML.matches('\n').count() + 2);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn from_file_reads_and_names_the_file() {
    let missing = Path::new("/nonexistent/surfvib/paper.toml");
    match Config::from_file(missing) {
        Err(e @ ConfigError::Io { .. }) => {
            assert!(e
                .to_string()
                .starts_with("/nonexistent/surfvib/paper.toml: "))
        }
        other => panic!("{other:?}"),
    }
    let path = std::env::temp_dir().join(format!("surfvib-config-{}.toml", std::process::id()));
    std::fs::write(&path, paper_with("mu_static = 0.30", "mu_static = 0.1")).unwrap();
    let result = Config::from_file(&path);
    std::fs::remove_file(&path).unwrap();
    let shown = result.unwrap_err().to_string();
    assert!(
        shown.starts_with(&format!("{}: friction.mu_static = 0.1 ", path.display())),
        "{shown}"
    );
}

#[test]
fn truncated_or_corrupted_text_never_panics() {
    let bytes = PAPER_TOML.as_bytes();
    let check = |b: &[u8]| match Config::from_toml_bytes(b, ORIGIN) {
        Ok(c) => assert!(c.validate().is_ok()),
        Err(e) => {
            let shown = e.to_string();
            assert!(shown.starts_with(ORIGIN), "{shown}");
            assert!(!shown.contains('\n'), "not one line: {shown:?}");
        }
    };
    let mut refused = 0;
    for end in 0..=bytes.len() {
        check(&bytes[..end]);
        refused += usize::from(Config::from_toml_bytes(&bytes[..end], ORIGIN).is_err());
    }
    // Only prefixes that end inside [numerics] (which is optional) or in
    // the commented [vibrator] after it can parse.
    let required = PAPER_TOML.find("\n# The vibrator").unwrap_or(bytes.len());
    assert!(
        refused > required * 9 / 10,
        "{refused} of {required} (of {})",
        bytes.len()
    );
    for at in (0..bytes.len()).step_by(7) {
        for b in [b'=', b'[', b']', b'"', b'\n', b'.', b'-', b'x', 0xff] {
            let mut m = bytes.to_vec();
            m[at] = b;
            check(&m);
        }
    }
}

#[test]
fn display_shapes_are_stable() {
    // The CLI prints these verbatim; pin one of each shape.
    let e = ConfigError::Parse {
        origin: "a.toml".into(),
        line: Some(3),
        column: Some(7),
        key: Some("friction.mu_static".into()),
        message: "invalid type: string \"x\", expected f64".into(),
    };
    assert_eq!(
        e.to_string(),
        "a.toml:3:7: invalid type: string \"x\", expected f64 (in `friction.mu_static`)"
    );
    let e = ConfigError::Parse {
        origin: "a.toml".into(),
        line: None,
        column: None,
        key: None,
        message: "missing field `well`".into(),
    };
    assert_eq!(e.to_string(), "a.toml: missing field `well`");
    let e = parse(&paper_with(
        "kickoff_md_m = 1290.0",
        "kickoff_md_m = 2500.0",
    ))
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "test.toml: well.profile.kickoff_md_m = 2500 must be less than \
             well.profile.landing_md_m = 2190 (kickoff must be above landing)"
    );
}

#[test]
fn telemetry_defaults_to_ideal_and_the_paper_has_none() {
    assert!(!PAPER_TOML.contains("[telemetry]"));
    let c = Config::paper_default();
    assert_eq!(c.telemetry, Telemetry::default());
    assert_eq!(c.telemetry.mode, TelemetryMode::Ideal);
    assert_eq!(c.telemetry.effective_latency_s(), 0.0);
    assert_eq!(c.telemetry.effective_stale_after_s(), 1.0);
}

#[test]
fn telemetry_mode_alone_gives_that_modes_defaults() {
    let c = parse(&format!(
        "{PAPER_TOML}\n[telemetry]\nmode = \"mud_pulse\"\n"
    ))
    .unwrap();
    let t = c.telemetry;
    assert_eq!(t, Telemetry::of_mode(TelemetryMode::MudPulse));
    assert_eq!(t.frame_bits(), 24 + 10 + 8 + 80);
    assert_eq!(t.frame_period_s(), 30.5);
    assert_eq!(t.effective_latency_s(), 3.0);
    assert_eq!(t.effective_stale_after_s(), 3.0 * 30.5);

    let c = parse(&format!("{PAPER_TOML}\n[telemetry]\nmode = \"wired\"\n")).unwrap();
    assert_eq!(c.telemetry.effective_latency_s(), 0.05);
    assert_eq!(c.telemetry.sample_interval_s, 0.01);
    assert_eq!(c.telemetry.effective_stale_after_s(), 1.0);
}

#[test]
fn telemetry_fields_parse_and_round_trip() {
    let text = format!(
        "{PAPER_TOML}
[telemetry]
mode = \"mud_pulse\"
latency_s = 2.5
bit_rate_bps = 2
sync_bits = 16
filler_bits = 0
wob_bits = 12
wob_range_kn = 300.0
rms_bits = 6
rms_range_g = 4.0
sample_interval_s = 0.02
stale_after_s = 200.0
wob_average_s = 0
"
    );
    let c = parse(&text).unwrap();
    let t = c.telemetry;
    assert_eq!(t.mode, TelemetryMode::MudPulse);
    assert_eq!(t.effective_latency_s(), 2.5);
    assert_eq!(
        (t.sync_bits, t.wob_bits, t.rms_bits, t.filler_bits),
        (16, 12, 6, 0)
    );
    assert_eq!(t.frame_period_s(), 17.0);
    assert_eq!(t.effective_stale_after_s(), 200.0);
    assert_eq!(
        (t.wob_range_kn, t.rms_range_g, t.wob_average_s),
        (300.0, 4.0, 0.0)
    );
    assert_eq!(parse(&c.to_toml()).unwrap(), c);
    // Ideal has no delay whatever latency_s says.
    let mut ideal = c.clone();
    ideal.telemetry.mode = TelemetryMode::Ideal;
    assert_eq!(ideal.telemetry.effective_latency_s(), 0.0);
}

#[test]
fn telemetry_unknown_keys_and_modes_are_refused() {
    let (line, _, _, message, shown) =
        expect_parse(&format!("{PAPER_TOML}\n[telemetry]\nlatency = 3\n"));
    assert!(message.contains("latency"), "{message}");
    assert!(
        message.contains("latency_s"),
        "expected keys listed: {message}"
    );
    assert!(line.is_some(), "{shown}");
    let (_, _, _, message, _) =
        expect_parse(&format!("{PAPER_TOML}\n[telemetry]\nmode = \"smoke\"\n"));
    assert!(message.contains("mud_pulse"), "{message}");
    let (_, _, _, message, _) =
        expect_parse(&format!("{PAPER_TOML}\n[telemetry]\nwob_bits = -1\n"));
    assert!(!message.is_empty());
}

#[test]
fn paper_toml_is_serde_json_compatible() {
    // The schema is plain serde, so a tool may record it as JSON too.
    let c = Config::paper_default();
    let json = serde_json::to_string(&c).unwrap();
    assert_eq!(serde_json::from_str::<Config>(&json).unwrap(), c);
}
