//! Unit tests of scenario parsing, inheritance and validation.

use super::*;
use crate::config::{Config, ConfigError, Telemetry, TelemetryMode, PAPER_TOML};
use std::path::{Path, PathBuf};

const ORIGIN: &str = "test.toml";

/// The paper's config plus `scenario` (TOML text of the [scenario] table and its events).
fn with(scenario: &str) -> String {
    format!("{PAPER_TOML}\n{scenario}")
}

fn parse(text: &str) -> Result<Config, ConfigError> {
    Config::from_toml_str(text, ORIGIN)
}

const HEAD: &str = "[scenario]\nname = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\n";

/// A scenario with one event table per element of `events` (each the
/// body of a `[[scenario.events]]`).
fn events(events: &[&str]) -> String {
    let mut s = with(HEAD);
    for e in events {
        s.push_str("\n[[scenario.events]]\n");
        s.push_str(e);
        s.push('\n');
    }
    s
}

/// The first validation error: (field, value, whole message).
fn invalid(text: &str) -> (String, String, String) {
    match parse(text) {
        Err(e @ ConfigError::Invalid { .. }) => {
            let shown = e.to_string();
            let ConfigError::Invalid { field, value, .. } = e else {
                unreachable!()
            };
            (field, value, shown)
        }
        other => panic!("expected a validation error, got {other:?}"),
    }
}

/// A parse error: (line, whole message).
fn parse_err(text: &str) -> (Option<usize>, String) {
    match parse(text) {
        Err(e @ ConfigError::Parse { .. }) => {
            let shown = e.to_string();
            let ConfigError::Parse { line, .. } = e else {
                unreachable!()
            };
            (line, shown)
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn line_of_nth(text: &str, needle: &str, n: usize) -> usize {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == needle)
        .nth(n)
        .map(|(i, _)| i + 1)
        .expect("needle present")
}

const EVERY_KIND: &[&str] = &[
        "at_s = 1.0\nkind = \"nominal_wob\"\nnominal_wob_kn = 80.0",
        "at_s = 2.0\nkind = \"friction\"\nfrom_md_m = 3000\nto_md_m = 4200\nmu_static = 0.2\nmu_dynamic = 0.15",
        "at_s = 3.0\nkind = \"rop_law\"\nwob_critical_kn = 30",
        "at_s = 4.0\nkind = \"telemetry\"\nmode = \"mud_pulse\"\nbit_rate_bps = 2",
        "at_s = 5.0\nkind = \"telemetry_dropout\"\nduration_s = 10",
        "at_s = 6.0\nkind = \"sensor_fault\"\nsensor = \"hook_load\"\nfault = \"noise\"\nstd_kn = 2\nseed = 42\nduration_s = 3",
        "at_s = 7.0\nkind = \"actuator_limits\"\nmax_amplitude_kn = 30\nmax_frequency_hz = 20",
        "at_s = 8.0\nkind = \"command_loss\"\nduration_s = 0.2",
        "at_bit_depth_m = 4200.5\nkind = \"controller_kill\"\nrestart_after_s = 2",
        "at_s = 9.0\nkind = \"controller_hang\"\nduration_s = 1",
        "at_s = 50.0\nkind = \"end\"",
    ];

#[test]
fn every_kind_parses_round_trips_and_is_listed() {
    let text = events(EVERY_KIND);
    let c = parse(&text).unwrap();
    let s = c.scenario.as_ref().unwrap();
    let kinds: Vec<&str> = s.events.iter().map(|e| e.action.kind()).collect();
    assert_eq!(kinds, EVENT_KINDS);
    assert_eq!(s.events[8].trigger, Trigger::BitDepth(4200.5));
    assert_eq!(s.events[0].trigger, Trigger::Time(1.0));
    assert_eq!(
        s.events[0].action,
        Action::NominalWob {
            nominal_wob_kn: 80.0,
            ramp_s: None
        }
    );
    assert_eq!(
        s.events[2].action,
        Action::RopLaw {
            rop_coefficient_m_per_s_per_kn: None,
            wob_critical_kn: Some(30.0),
            wob_exponent: None
        }
    );
    let Action::Telemetry(t) = &s.events[3].action else {
        panic!("{:?}", s.events[3])
    };
    // A telemetry event is a whole channel: the mode's defaults plus its keys.
    assert_eq!(
        *t,
        Telemetry {
            bit_rate_bps: 2.0,
            ..Telemetry::of_mode(TelemetryMode::MudPulse)
        }
    );
    let Action::SensorFault(f) = &s.events[5].action else {
        panic!()
    };
    assert_eq!(
        f.spec(),
        FaultSpec::Noise {
            std: 2000.0,
            seed: 42
        }
    );
    assert_eq!(s.controller, ControllerLaw::Adaptive);

    // Written out, it reads back equal, with each event's trigger and kind first.
    let out = c.to_toml();
    assert_eq!(parse(&out).unwrap(), c, "{out}");
    let first = out.find("[[scenario.events]]").unwrap();
    assert!(
        out[first..].starts_with("[[scenario.events]]\nat_s = 1.0\nkind = \"nominal_wob\"\n"),
        "{out}"
    );
    // And as JSON.
    let json = serde_json::to_string(&c).unwrap();
    assert_eq!(serde_json::from_str::<Config>(&json).unwrap(), c);
}

#[test]
fn a_plain_config_has_no_scenario() {
    let c = Config::paper_default();
    assert!(c.scenario.is_none());
    assert!(!c.to_toml().contains("scenario"));
}

#[test]
fn defaults_and_optional_keys() {
    let c = parse(&with(HEAD)).unwrap();
    let s = c.scenario.unwrap();
    assert_eq!(s.mode, RunMode::Lockstep);
    assert_eq!(s.controller, ControllerLaw::Adaptive);
    assert!(s.events.is_empty() && s.expect.is_empty() && s.description.is_empty());
    let c = parse(&with(
        "[scenario]\nname = \"f\"\nmode = \"real_time\"\nduration_s = 5\ncontroller = \"fixed\"\n\
             fixed_amplitude_kn = 15\nfixed_frequency_hz = 8\n[scenario.expect]\nmax_grade = 2\n",
    ))
    .unwrap();
    let s = c.scenario.unwrap();
    assert_eq!(
        (
            s.mode,
            s.controller,
            s.fixed_amplitude_kn,
            s.fixed_frequency_hz
        ),
        (
            RunMode::RealTime,
            ControllerLaw::Fixed,
            Some(15.0),
            Some(8.0)
        )
    );
    assert_eq!(s.expect.max_grade, Some(2));
    assert_eq!(s.duration_s, 5.0);
}

#[test]
fn parse_errors_name_the_event_index_and_its_line() {
    let ok = "at_s = 1.0\nkind = \"end\"";
    for (second, needles) in [
        (
            "at_s = 10.0\nkind = \"lubricate\"",
            &[
                "scenario.events[1]",
                "unknown variant `lubricate`",
                "nominal_wob",
            ][..],
        ),
        (
            "at_s = 10.0\nkind = \"nominal_wob\"\nnominal_wob = 70",
            &[
                "scenario.events[1]",
                "unknown field `nominal_wob`",
                "nominal_wob_kn",
            ],
        ),
        (
            "at_s = 10.0\nkind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"bias\"\nbias = 3",
            &["scenario.events[1]", "unknown field `bias`", "bias_kn"],
        ),
        (
            "at_s = 10.0\nkind = \"end\"\nfoo = 1",
            &["scenario.events[1]", "unknown field `foo`"],
        ),
        (
            "at_s = 10.0\nat_bit_depth_m = 4200.5\nkind = \"end\"",
            &[
                "scenario.events[1]",
                "two triggers",
                "at_s = 10",
                "at_bit_depth_m = 4200.5",
            ],
        ),
        (
            "kind = \"end\"",
            &["scenario.events[1]", "no trigger", "at_s", "at_bit_depth_m"],
        ),
        (
            "at_s = 10.0",
            &["scenario.events[1]", "no kind", "controller_hang"],
        ),
        (
            "at_s = 10.0\nkind = \"telemetry\"\nlatency_s = 2",
            &["scenario.events[1]", "needs mode"],
        ),
        (
            "at_s = \"ten\"\nkind = \"end\"",
            &["scenario.events[1].at_s", "invalid type"],
        ),
        (
            "at_s = 10.0\nkind = \"telemetry\"\nmode = \"smoke\"",
            &["scenario.events[1]", "mud_pulse"],
        ),
    ] {
        let text = events(&[ok, second]);
        let (line, shown) = parse_err(&text);
        for n in needles {
            assert!(shown.contains(n), "{n:?} not in {shown}");
        }
        assert_eq!(
            line,
            Some(line_of_nth(&text, "[[scenario.events]]", 1)),
            "{shown}"
        );
        assert!(shown.starts_with("test.toml:"), "{shown}");
        assert!(!shown.contains('\n'), "{shown}");
    }
}

#[test]
fn order_rules_name_both_events() {
    let (field, value, shown) = invalid(&events(&[
        "at_s = 30.0\nkind = \"command_loss\"\nduration_s = 1",
        "at_bit_depth_m = 4200.2\nkind = \"nominal_wob\"\nnominal_wob_kn = 70",
        "at_s = 10.0\nkind = \"command_loss\"\nduration_s = 1",
    ]));
    assert_eq!(
        (field.as_str(), value.as_str()),
        ("scenario.events[2].at_s", "10")
    );
    assert!(shown.contains("scenario.events[0].at_s = 30"), "{shown}");
    assert!(shown.contains("out of order"), "{shown}");

    let (field, _, shown) = invalid(&events(&[
        "at_bit_depth_m = 4200.5\nkind = \"end\"",
        "at_bit_depth_m = 4200.3\nkind = \"end\"",
    ]));
    assert_eq!(field, "scenario.events[1].at_bit_depth_m");
    assert!(
        shown.contains("scenario.events[0].at_bit_depth_m = 4200.5"),
        "{shown}"
    );

    // Equal triggers and interleaved kinds are fine.
    parse(&events(&[
        "at_s = 10.0\nkind = \"command_loss\"\nduration_s = 1",
        "at_bit_depth_m = 4200.5\nkind = \"nominal_wob\"\nnominal_wob_kn = 70",
        "at_s = 10.0\nkind = \"telemetry_dropout\"\nduration_s = 1",
        "at_bit_depth_m = 4200.5\nkind = \"end\"",
        "at_s = 20.0\nkind = \"end\"",
    ]))
    .unwrap();

    // Nothing after an end of the same trigger kind.
    let (field, _, shown) = invalid(&events(&[
        "at_s = 20.0\nkind = \"end\"",
        "at_s = 20.0\nkind = \"command_loss\"\nduration_s = 1",
    ]));
    assert_eq!(field, "scenario.events[1].at_s");
    assert!(
        shown.contains("after the end at scenario.events[0]"),
        "{shown}"
    );
}

#[test]
fn triggers_lie_within_the_run_and_the_well() {
    for (event, field, value, also) in [
            ("at_s = 60.0\nkind = \"end\"", "scenario.events[0].at_s", "60", "[0, 60) s"),
            ("at_s = -1.0\nkind = \"end\"", "scenario.events[0].at_s", "-1", "[0, 60) s"),
            ("at_s = nan\nkind = \"end\"", "scenario.events[0].at_s", "nan", "finite"),
            (
                "at_bit_depth_m = 4500.0\nkind = \"end\"",
                "scenario.events[0].at_bit_depth_m",
                "4500",
                "300 m beyond TD",
            ),
            (
                "at_bit_depth_m = 4200.0\nkind = \"end\"",
                "scenario.events[0].at_bit_depth_m",
                "4200",
                "already passed",
            ),
            (
                "at_bit_depth_m = inf\nkind = \"end\"",
                "scenario.events[0].at_bit_depth_m",
                "inf",
                "finite",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = 4000\nto_md_m = 4300\nmu_static = 0.3\nmu_dynamic = 0.2",
                "scenario.events[0].to_md_m",
                "4300",
                "beyond TD",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = 4000\nto_md_m = 4000\nmu_static = 0.3\nmu_dynamic = 0.2",
                "scenario.events[0].to_md_m",
                "4000",
                "greater than scenario.events[0].from_md_m = 4000",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = -5\nto_md_m = 4000\nmu_static = 0.3\nmu_dynamic = 0.2",
                "scenario.events[0].from_md_m",
                "-5",
                ">= 0",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = 0\nto_md_m = 4000\nmu_static = 0.2\nmu_dynamic = 0.3",
                "scenario.events[0].mu_static",
                "0.2",
                "at least scenario.events[0].mu_dynamic = 0.3",
            ),
        ] {
            let (f, v, shown) = invalid(&events(&[event]));
            assert_eq!((f.as_str(), v.as_str()), (field, value), "{shown}");
            assert!(shown.contains(also), "{also:?} not in {shown}");
            assert!(shown.starts_with("test.toml: "), "{shown}");
        }
}

#[test]
fn every_value_is_checked() {
    for (event, field, value, also) in [
            ("kind = \"nominal_wob\"\nnominal_wob_kn = -1", "nominal_wob_kn", "-1", "[0, 10000] kN"),
            (
                "kind = \"nominal_wob\"\nnominal_wob_kn = 80\nramp_s = 0",
                "ramp_s",
                "0",
                "(0, 86400] s",
            ),
            ("kind = \"rop_law\"", "", "(kind = \"rop_law\" with no constant)", "at least one"),
            ("kind = \"rop_law\"\nwob_exponent = 6", "wob_exponent", "6", "(0, 5]"),
            ("kind = \"rop_law\"\nrop_coefficient_m_per_s_per_kn = -1e-5", "rop_coefficient_m_per_s_per_kn", "-1e-5", ">= 0"),
            ("kind = \"telemetry\"\nmode = \"mud_pulse\"\nbit_rate_bps = 100", "bit_rate_bps", "100", "[0.5, 20]"),
            ("kind = \"telemetry_dropout\"\nduration_s = 0", "duration_s", "0", "(0, 86400] s"),
            ("kind = \"command_loss\"\nduration_s = inf", "duration_s", "inf", "finite"),
            ("kind = \"controller_hang\"\nduration_s = -1", "duration_s", "-1", "(0, 86400]"),
            ("kind = \"controller_kill\"\nrestart_after_s = 0", "restart_after_s", "0", "(0, 86400]"),
            ("kind = \"actuator_limits\"", "", "(kind = \"actuator_limits\" with no limit)", "at least one"),
            ("kind = \"actuator_limits\"\nmax_amplitude_kn = -3", "max_amplitude_kn", "-3", "[0, 10000]"),
            ("kind = \"actuator_limits\"\nmin_frequency_hz = 20\nmax_frequency_hz = 10", "max_frequency_hz", "10", "at least scenario.events[0].min_frequency_hz = 20"),
            ("kind = \"actuator_limits\"\nfrequency_rate_hz_per_s = 0", "frequency_rate_hz_per_s", "0", "(0, 10000] Hz/s"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"bias\"\nbias_g = 1", "bias_g", "1", "bias_kn"),
            ("kind = \"sensor_fault\"\nsensor = \"surface_accel\"\nfault = \"bias\"", "bias_g", "(absent)", "must be given"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"noise\"\nstd_kn = 0", "std_kn", "0", "(0, 10000] kN"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"stuck\"\nstd_kn = 1", "std_kn", "1", "not a key of fault = \"stuck\""),
            ("kind = \"sensor_fault\"\nsensor = \"downhole_rms\"\nfault = \"stuck\"\nstuck_at_g = -1", "stuck_at_g", "-1", "[0, 100] g"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"bias\"\nbias_kn = 1\nseed = 3", "seed", "3", "only for fault = \"noise\""),
            ("kind = \"sensor_fault\"\nsensor = \"hook_load\"\nfault = \"stuck\"\nduration_s = 0", "duration_s", "0", "(0, 86400]"),
        ] {
            let text = events(&[&format!("at_s = 1\n{event}")]);
            let (f, v, shown) = invalid(&text);
            let want = if field.is_empty() {
                "scenario.events[0]".to_owned()
            } else {
                format!("scenario.events[0].{field}")
            };
            assert_eq!((f.as_str(), v.as_str()), (want.as_str(), value), "{shown}");
            assert!(shown.contains(also), "{also:?} not in {shown}");
        }
    // Stuck needs no value; its value is optional.
    parse(&events(&[
        "at_s = 1\nkind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"stuck\"",
    ]))
    .unwrap();
}

#[test]
fn scenario_table_rules() {
    let base = "mode = \"lockstep\"\nduration_s = 60.0\n";
    for (table, field, value, also) in [
            (format!("name = \"Bad Name\"\n{base}"), "scenario.name", "\"Bad Name\"", "a-z"),
            (format!("name = \"\"\n{base}"), "scenario.name", "\"\"", "1 to 64"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 0".to_owned(), "scenario.duration_s", "0", "(0, 86400] s"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = nan".to_owned(), "scenario.duration_s", "nan", "finite"),
            (format!("name = \"t\"\n{base}fixed_amplitude_kn = 10"), "scenario.fixed_amplitude_kn", "10", "only allowed with scenario.controller = \"fixed\""),
            (format!("name = \"t\"\n{base}controller = \"fixed\"\nfixed_frequency_hz = 0"), "scenario.fixed_frequency_hz", "0", "(0, 1000] Hz"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmax_grade = 8"), "scenario.expect.max_grade", "8", "0 to 7"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmin_wob_gain_percent = 50\nmax_wob_gain_percent = 40"), "scenario.expect.max_wob_gain_percent", "40", "at least scenario.expect.min_wob_gain_percent = 50"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmin_watchdog_trips = 2\nmax_watchdog_trips = 1"), "scenario.expect.max_watchdog_trips", "1", "at least"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmin_wob_gain_percent = -200"), "scenario.expect.min_wob_gain_percent", "-200", "[-100, 100000]"),
            (format!("name = \"t\"\n{base}controller = \"external\"\n[[scenario.events]]\nat_s = 5\nkind = \"controller_kill\""), "scenario.events[0].kind", "\"controller_kill\"", "launcher starts"),
        ] {
            let (f, v, shown) = invalid(&with(&format!("[scenario]\n{table}\n")));
            assert_eq!((f.as_str(), v.as_str()), (field, value), "{shown}");
            assert!(shown.contains(also), "{also:?} not in {shown}");
        }
    for (table, needle) in [
            ("name = \"t\"\nduration_s = 60.0\n", "missing field `mode`"),
            ("name = \"t\"\nmode = \"fast\"\nduration_s = 60.0\n", "real_time"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\nlength_s = 3\n", "unknown field `length_s`"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\ncontroller = \"pid\"\n", "adaptive"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\n[scenario.expect]\nmax_grades = 1\n", "unknown field `max_grades`"),
        ] {
            let (_, shown) = parse_err(&with(&format!("[scenario]\n{table}")));
            assert!(shown.contains(needle), "{needle:?} not in {shown}");
        }
}

#[test]
fn a_survey_well_checks_depths_once_its_td_is_known() {
    let survey = |sections: &str| {
        let text = events(&["at_bit_depth_m = 9000.0\nkind = \"end\""]);
        let text = text.replacen(
            "[well.profile]",
            "[well]\nsurvey = \"w.csv\"\n[well.profile]",
            1,
        );
        text.replacen(
            "youngs_modulus_pa = 2.1e11",
            &format!("youngs_modulus_pa = 2.1e11\n{sections}"),
            1,
        )
    };
    // Top section fills to the surface: the TD comes with the survey.
    let c = parse(&survey("")).unwrap();
    let errs = c.scenario.as_ref().unwrap().validate_for_td(4500.0);
    let shown: Vec<String> = errs.iter().map(|e| e.to_string()).collect();
    assert_eq!(shown.len(), 1, "{shown:?}");
    assert!(
        shown[0].starts_with("scenario.events[0].at_bit_depth_m = 9000 must be in (4500, 4600]"),
        "{shown:?}"
    );
    assert!(c.scenario.unwrap().validate_for_td(8950.0).is_empty());
    // Every section has a length: their sum is the TD.
    let (f, _, shown) = invalid(&survey("length_m = 4500.0"));
    assert_eq!(f, "scenario.events[0].at_bit_depth_m");
    assert!(
        shown.contains("sum of string.sections[].length_m = 4500"),
        "{shown}"
    );
}

/// A scratch directory for one test.
fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("surfvib-shared-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn base_supplies_the_missing_sections_whole() {
    let d = scratch("base");
    // A base with a survey next to it, in another directory.
    // Its presliding_m differs from the default, so inheriting it shows.
    let base_text = PAPER_TOML
        .replacen(
            "[well.profile]",
            "[well]\nsurvey = \"surveys/w.csv\"\n[well.profile]",
            1,
        )
        .replacen("presliding_m = 2.0e-5", "presliding_m = 5.0e-5", 1);
    assert!(base_text.contains("presliding_m = 5.0e-5"));
    write(&d, "wells/base.toml", &base_text);
    let child = write(
            &d,
            "scenarios/child.toml",
            "[scenario]\nname = \"c\"\nbase = \"../wells/base.toml\"\nmode = \"lockstep\"\nduration_s = 10\n\
             [friction]\nmodel = \"coulomb\"\nnormal_force = \"full\"\nmu_static = 0.4\nmu_dynamic = 0.3\n",
        );
    let c = Config::from_file(&child).unwrap();
    let paper = Config::paper_default();
    // The base's survey stays the base's file, now named from the child.
    assert_eq!(c.well.survey.as_deref(), Some("../wells/surveys/w.csv"));
    assert_eq!(c.well.profile, paper.well.profile);
    // A section the child gives replaces the base's whole (defaults, not the base's keys).
    assert_eq!(c.friction.mu_static, 0.4);
    assert_eq!(c.friction.presliding_m, 2e-5);
    assert_eq!(c.friction.normal_force, crate::config::NormalForce::Full);
    assert_eq!(
        (c.fluid, c.bit, c.operation),
        (paper.fluid, paper.bit, paper.operation)
    );
    let s = c.scenario.as_ref().unwrap();
    assert_eq!((s.name.as_str(), s.base.as_deref()), ("c", None));
    // Written out, it stands alone.
    assert_eq!(
        Config::from_toml_str(&c.to_toml(), "elsewhere/x.toml").unwrap(),
        c
    );

    // A scenario may be the base of another; its [scenario] is not inherited.
    let grandchild = write(
        &d,
        "scenarios/grandchild.toml",
        "[scenario]\nname = \"g\"\nbase = \"child.toml\"\nmode = \"real_time\"\nduration_s = 5\n",
    );
    let g = Config::from_file(&grandchild).unwrap();
    assert_eq!(g.friction, c.friction);
    assert_eq!(g.well.survey.as_deref(), Some("../wells/surveys/w.csv"));
    assert_eq!(g.scenario.unwrap().mode, RunMode::RealTime);
    let _ = std::fs::remove_dir_all(&d);
}

/// `[vibrator]` inherits like every other section: whole from the base
/// when the scenario leaves it out, replaced whole when it gives it; an
/// omitted `model` follows the loaded config's own excitation.
#[test]
fn base_supplies_the_vibrator_section_whole() {
    use crate::vibrator::{Vibrator, VibratorModel};
    let d = scratch("base-vibrator");
    let base_text = format!(
        "{PAPER_TOML}\n[vibrator]\nstroke_m = 0.05\nmax_amplitude_kn = 30\n\
             frequency_rate_hz_per_s = 2\n"
    );
    write(&d, "base.toml", &base_text);
    let head = |name: &str| {
        format!("[scenario]\nname = \"{name}\"\nbase = \"base.toml\"\nmode = \"lockstep\"\nduration_s = 10\n")
    };
    let inherits = write(&d, "inherits.toml", &head("i"));
    let c = Config::from_file(&inherits).unwrap();
    assert_eq!(c.vibrator.stroke_m, 0.05);
    assert_eq!(c.vibrator.max_amplitude_kn, 30.0);
    assert_eq!(c.vibrator.frequency_rate_hz_per_s, 2.0);
    assert_eq!(c.vibrator.max_frequency_hz, 40.0);
    assert_eq!(c.vibrator_model(), VibratorModel::Hydraulic);
    assert_eq!(
        Config::from_toml_str(&c.to_toml(), "elsewhere/x.toml").unwrap(),
        c
    );

    let replaces = write(
        &d,
        "replaces.toml",
        &format!("{}[vibrator]\nmin_frequency_hz = 2\n", head("r")),
    );
    let c = Config::from_file(&replaces).unwrap();
    assert_eq!(
        c.vibrator,
        Vibrator {
            min_frequency_hz: 2.0,
            ..Vibrator::default()
        }
    );

    // The base's section has no `model`: with the child's displacement
    // excitation it is ideal, not the base's hydraulic.
    let op = &PAPER_TOML[PAPER_TOML.find("[operation]").unwrap()..];
    let op = &op[..op[1..].find("\n[").map_or(op.len(), |i| i + 1)];
    let displaced = write(
        &d,
        "displaced.toml",
        &format!(
            "{}{}",
            head("d"),
            op.replace("excitation = \"force\"", "excitation = \"displacement\"")
        ),
    );
    let c = Config::from_file(&displaced).unwrap();
    assert_eq!(c.vibrator.max_amplitude_kn, 30.0);
    assert_eq!(c.vibrator_model(), VibratorModel::Ideal);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn base_problems_name_the_right_file() {
    let d = scratch("base-errors");
    let head = |base: &str| {
        format!(
            "[scenario]\nname = \"c\"\nbase = \"{base}\"\nmode = \"lockstep\"\nduration_s = 10\n"
        )
    };
    let missing = write(&d, "missing.toml", &head("nope.toml"));
    let shown = Config::from_file(&missing).unwrap_err().to_string();
    assert!(
        shown.starts_with(&format!(
            "{}: scenario.base = \"nope.toml\"",
            missing.display()
        )),
        "{shown}"
    );
    assert!(shown.contains("cannot read"), "{shown}");

    write(
        &d,
        "broken.toml",
        &PAPER_TOML.replacen("mu_static = 0.30", "mu_static = 0.1", 1),
    );
    let child = write(&d, "child.toml", &head("broken.toml"));
    let shown = Config::from_file(&child).unwrap_err().to_string();
    assert!(
        shown.starts_with(&format!(
            "{}: friction.mu_static = 0.1",
            d.join("broken.toml").display()
        )),
        "{shown}"
    );

    write(&d, "a.toml", &head("b.toml"));
    let b = write(&d, "b.toml", &head("a.toml"));
    let shown = Config::from_file(&b).unwrap_err().to_string();
    assert!(shown.contains("must not lead back"), "{shown}");

    // An unknown key in the child is still a parse error with its line.
    let bad = write(
        &d,
        "bad.toml",
        &format!("{}\n[fluid]\nmud_density = 1\n", head("broken.toml")),
    );
    let shown = Config::from_file(&bad).unwrap_err().to_string();
    assert!(
        shown.starts_with(&format!("{}:8:", bad.display())),
        "{shown}"
    );
    assert!(shown.contains("mud_density"), "{shown}");

    // Without a base, every section is required as before.
    let (_, shown) = parse_err("[scenario]\nname = \"c\"\nmode = \"lockstep\"\nduration_s = 10\n");
    assert!(shown.contains("missing field `well`"), "{shown}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn fault_values_convert_to_si() {
    let f = SensorFault {
        sensor: Sensor::SurfaceAccel,
        fault: FaultKind::Bias,
        bias_kn: None,
        bias_g: Some(0.5),
        stuck_at_kn: None,
        stuck_at_g: None,
        std_kn: None,
        std_g: None,
        seed: None,
        duration_s: None,
    };
    assert_eq!(
        f.spec(),
        FaultSpec::Bias {
            offset: 0.5 * 9.80665
        }
    );
    let stuck = SensorFault {
        sensor: Sensor::Wob,
        fault: FaultKind::Stuck,
        stuck_at_kn: Some(50.0),
        bias_g: None,
        ..f
    };
    assert_eq!(
        stuck.spec(),
        FaultSpec::Stuck {
            value: Some(50_000.0)
        }
    );
    let last = SensorFault {
        stuck_at_kn: None,
        ..stuck
    };
    assert_eq!(last.spec(), FaultSpec::Stuck { value: None });
}
