//! Every validation rule names the field, the value and what is allowed.

use super::*;

/// One validation case: mutate the paper's configuration, expect the
/// first error on `field` with `value`, and `also` in the message.
struct Case {
    field: &'static str,
    value: &'static str,
    also: &'static [&'static str],
    mutate: Box<dyn Fn(&mut Config)>,
}

fn case(
    field: &'static str,
    value: &'static str,
    also: &'static [&'static str],
    mutate: impl Fn(&mut Config) + 'static,
) -> Case {
    Case {
        field,
        value,
        also,
        mutate: Box::new(mutate),
    }
}

fn profile(c: &mut Config) -> &mut Profile {
    c.well.profile.as_mut().unwrap()
}

fn s0(c: &mut Config) -> &mut Section {
    &mut c.string.sections[0]
}

fn cases() -> Vec<Case> {
    vec![
        // well
        case("well.profile", "(absent)", &["well.survey"], |c| {
            c.well.profile = None
        }),
        case("well.survey", "\"  \"", &["CSV"], |c| {
            c.well.survey = Some("  ".into())
        }),
        case("well.profile.kickoff_md_m", "-1", &[">= 0"], |c| {
            profile(c).kickoff_md_m = -1.0
        }),
        case(
            "well.profile.kickoff_md_m",
            "2500",
            &["must be less than well.profile.landing_md_m = 2190 (kickoff"],
            |c| profile(c).kickoff_md_m = 2500.0,
        ),
        case("well.profile.kickoff_md_m", "2190", &["landing"], |c| {
            profile(c).kickoff_md_m = 2190.0
        }),
        case("well.profile.td_md_m", "2000", &["2190"], |c| {
            profile(c).td_md_m = 2000.0
        }),
        case("well.profile.build_rate_deg_per_30m", "0", &["> 0"], |c| {
            profile(c).build_rate_deg_per_30m = 0.0
        }),
        case("well.profile.build_rate_deg_per_30m", "-3", &["> 0"], |c| {
            profile(c).build_rate_deg_per_30m = -3.0
        }),
        case(
            "well.profile.build_rate_deg_per_30m",
            "7",
            &["210.0 deg", "at most 6 deg/30 m"],
            |c| profile(c).build_rate_deg_per_30m = 7.0,
        ),
        case("well.profile.azimuth_deg", "360", &["[0, 360)"], |c| {
            profile(c).azimuth_deg = 360.0
        }),
        case("well.profile.azimuth_deg", "-1", &["[0, 360)"], |c| {
            profile(c).azimuth_deg = -1.0
        }),
        // fluid
        case(
            "fluid.mud_density_kg_m3",
            "3000",
            &["[0, 3000) kg/m3"],
            |c| c.fluid.mud_density_kg_m3 = 3000.0,
        ),
        case("fluid.mud_density_kg_m3", "-1", &["[0, 3000)"], |c| {
            c.fluid.mud_density_kg_m3 = -1.0
        }),
        case(
            "fluid.mud_density_kg_m3",
            "1170",
            &["string.sections[0].density_kg_m3 = 1100", "float"],
            |c| s0(c).density_kg_m3 = 1100.0,
        ),
        case("fluid.drag_n_s_per_m2", "-5", &[">= 0"], |c| {
            c.fluid.drag_n_s_per_m2 = -5.0
        }),
        // string
        case("string.sections", "[]", &["at least one"], |c| {
            c.string.sections.clear()
        }),
        case(
            "string.sections[0].id_m",
            "0.13",
            &["string.sections[0].id_m = 0.13 must be less than od_m = 0.127"],
            |c| s0(c).id_m = 0.13,
        ),
        case("string.sections[0].id_m", "-0.01", &[">= 0"], |c| {
            s0(c).id_m = -0.01
        }),
        case("string.sections[0].od_m", "1.5", &["(0, 1] m"], |c| {
            s0(c).od_m = 1.5
        }),
        case("string.sections[0].od_m", "0", &["(0, 1] m"], |c| {
            s0(c).od_m = 0.0
        }),
        case("string.sections[0].length_m", "0", &["> 0 m"], |c| {
            s0(c).length_m = Some(0.0)
        }),
        case(
            "string.sections[0].length_m",
            "-10",
            &["> 0 m"],
            two_sections([Some(-10.0), None]),
        ),
        case(
            "string.sections[0].length_m",
            "(absent)",
            &["only on the last (top) section, string.sections[1]"],
            two_sections([None, None]),
        ),
        case(
            "string.sections[0].density_kg_m3",
            "0",
            &["(0, 25000)"],
            |c| s0(c).density_kg_m3 = 0.0,
        ),
        case(
            "string.sections[0].density_kg_m3",
            "30000",
            &["(0, 25000) kg/m3"],
            |c| s0(c).density_kg_m3 = 30000.0,
        ),
        case(
            "string.sections[0].youngs_modulus_pa",
            "210",
            &["[1e9, 1e12] Pa"],
            |c| s0(c).youngs_modulus_pa = 210.0,
        ),
        case(
            "string.sections[0].youngs_modulus_pa",
            "2.1e8",
            &["[1e9, 1e12] Pa"],
            |c| s0(c).youngs_modulus_pa = 2.1e8,
        ),
        case(
            "sum of string.sections[].length_m",
            "4300",
            &["well.profile.td_md_m = 4200", "100 m", "string.sections[1]"],
            two_sections([Some(4300.0), None]),
        ),
        case(
            "sum of string.sections[].length_m",
            "4200",
            &["positive length"],
            two_sections([Some(4200.0), None]),
        ),
        case(
            "sum of string.sections[].length_m",
            "4100",
            &[
                "must equal well.profile.td_md_m = 4200",
                "100 m too short",
                "omit length_m",
            ],
            two_sections([Some(3000.0), Some(1100.0)]),
        ),
        case(
            "sum of string.sections[].length_m",
            "4200.001",
            &["0.001", "too long"],
            |c| s0(c).length_m = Some(4200.001),
        ),
        // friction
        case(
            "friction.mu_static",
            "0.2",
            &["at least friction.mu_dynamic = 0.25"],
            |c| c.friction.mu_static = 0.2,
        ),
        case("friction.mu_static", "2.5", &["[0, 2]"], |c| {
            c.friction.mu_static = 2.5
        }),
        case("friction.mu_dynamic", "-0.1", &["[0, 2]"], |c| {
            c.friction.mu_dynamic = -0.1
        }),
        case("friction.v_critical_m_s", "0", &["> 0 m/s"], |c| {
            c.friction.v_critical_m_s = 0.0
        }),
        case("friction.presliding_m", "0", &["(0, 1) m"], |c| {
            c.friction.presliding_m = 0.0
        }),
        case("friction.presliding_m", "1", &["(0, 1) m"], |c| {
            c.friction.presliding_m = 1.0
        }),
        case("friction.stribeck_velocity_m_s", "-1", &["> 0"], |c| {
            c.friction.stribeck_velocity_m_s = -1.0
        }),
        case("friction.lugre_damping_ratio", "2.5", &["[0, 2]"], |c| {
            c.friction.lugre_damping_ratio = 2.5
        }),
        case("friction.lugre_damping_ratio", "-0.1", &["[0, 2]"], |c| {
            c.friction.lugre_damping_ratio = -0.1
        }),
        case("friction.karnopp_window_m_s", "0", &["> 0 m/s"], |c| {
            c.friction.karnopp_window_m_s = 0.0
        }),
        // bit
        case(
            "bit.rop_coefficient_m_per_s_per_kn",
            "-1e-5",
            &[">= 0"],
            |c| c.bit.rop_coefficient_m_per_s_per_kn = -1e-5,
        ),
        case("bit.wob_critical_kn", "-1", &[">= 0 kN"], |c| {
            c.bit.wob_critical_kn = -1.0
        }),
        case("bit.wob_exponent", "0", &["(0, 5]"], |c| {
            c.bit.wob_exponent = 0.0
        }),
        case("bit.wob_exponent", "6", &["(0, 5]"], |c| {
            c.bit.wob_exponent = 6.0
        }),
        // operation
        case("operation.nominal_wob_kn", "-60", &["[0, 10000] kN"], |c| {
            c.operation.nominal_wob_kn = -60.0
        }),
        case("operation.amplitude_kn", "-1", &["[0, 10000] kN"], |c| {
            c.operation.amplitude_kn = -1.0
        }),
        case(
            "operation.displacement_amplitude_m",
            "1",
            &["[0, 1) m"],
            |c| c.operation.displacement_amplitude_m = 1.0,
        ),
        case(
            "operation.displacement_amplitude_m",
            "-0.1",
            &["[0, 1) m"],
            |c| c.operation.displacement_amplitude_m = -0.1,
        ),
        case("operation.frequency_hz", "-1", &["[0, 1000] Hz"], |c| {
            c.operation.frequency_hz = -1.0
        }),
        case("operation.frequency_hz", "2000", &["[0, 1000] Hz"], |c| {
            c.operation.frequency_hz = 2000.0
        }),
        case(
            "operation.frequency_hz",
            "0",
            &["operation.amplitude_kn = 5 is nonzero"],
            |c| {
                c.operation.amplitude_kn = 5.0;
                c.operation.frequency_hz = 0.0;
            },
        ),
        case(
            "operation.frequency_hz",
            "0",
            &["operation.displacement_amplitude_m = 0.01 is nonzero"],
            |c| {
                c.operation.displacement_amplitude_m = 0.01;
                c.operation.frequency_hz = 0.0;
            },
        ),
        // numerics
        case("numerics.dx_m", "0", &["(0, 100] m"], |c| {
            c.numerics.dx_m = 0.0
        }),
        case("numerics.dx_m", "200", &["(0, 100] m"], |c| {
            c.numerics.dx_m = 200.0
        }),
        case("numerics.dt_s", "0", &["> 0 s"], |c| {
            c.numerics.dt_s = Some(0.0)
        }),
        case("numerics.dt_s", "-5e-5", &["> 0 s"], |c| {
            c.numerics.dt_s = Some(-5e-5)
        }),
        case("numerics.rms_window_s", "0", &["(0, 60] s"], |c| {
            c.numerics.rms_window_s = 0.0
        }),
        case("numerics.rms_window_s", "100", &["(0, 60] s"], |c| {
            c.numerics.rms_window_s = 100.0
        }),
        // telemetry
        case("telemetry.latency_s", "-1", &["[0, 60] s"], |c| {
            c.telemetry.latency_s = Some(-1.0)
        }),
        case(
            "telemetry.latency_s",
            "120",
            &["[0, 60] s", "mud pulse"],
            |c| c.telemetry.latency_s = Some(120.0),
        ),
        case(
            "telemetry.sample_interval_s",
            "1e-4",
            &["[0.001, 60] s"],
            |c| c.telemetry.sample_interval_s = 1e-4,
        ),
        case("telemetry.bit_rate_bps", "0.1", &["[0.5, 20] bit/s"], |c| {
            c.telemetry.bit_rate_bps = 0.1
        }),
        case("telemetry.bit_rate_bps", "100", &["1-12 bit/s"], |c| {
            c.telemetry.bit_rate_bps = 100.0
        }),
        case("telemetry.sync_bits", "1001", &["[0, 1000] bits"], |c| {
            c.telemetry.sync_bits = 1001
        }),
        case(
            "telemetry.filler_bits",
            "20000",
            &["[0, 10000] bits"],
            |c| c.telemetry.filler_bits = 20_000,
        ),
        case("telemetry.wob_bits", "33", &["[0, 32] bits"], |c| {
            c.telemetry.wob_bits = 33
        }),
        case("telemetry.wob_range_kn", "0", &["(0, 10000] kN"], |c| {
            c.telemetry.wob_range_kn = 0.0
        }),
        case("telemetry.rms_bits", "40", &["[0, 32] bits"], |c| {
            c.telemetry.rms_bits = 40
        }),
        case("telemetry.rms_range_g", "-5", &["(0, 100] g"], |c| {
            c.telemetry.rms_range_g = -5.0
        }),
        case("telemetry.sync_bits", "0", &["at least one bit"], |c| {
            c.telemetry = Telemetry {
                sync_bits: 0,
                filler_bits: 0,
                wob_bits: 0,
                rms_bits: 0,
                ..Telemetry::default()
            }
        }),
        case(
            "telemetry.stale_after_s",
            "0",
            &["(0, 3600] s", "omit"],
            |c| c.telemetry.stale_after_s = Some(0.0),
        ),
        case("telemetry.wob_average_s", "61", &["[0, 60] s"], |c| {
            c.telemetry.wob_average_s = 61.0
        }),
    ]
}

fn assert_first_error(c: &Config, field: &str, value: &str, also: &[&str]) {
    let err = c.validate().expect_err(field);
    let shown = err.to_string();
    match &err {
        ConfigError::Invalid {
            origin: None,
            field: f,
            value: v,
            ..
        } => {
            assert_eq!((f.as_str(), v.as_str()), (field, value), "{shown}");
        }
        other => panic!("{other:?}"),
    }
    assert!(shown.starts_with(&format!("{field} = {value} ")), "{shown}");
    for a in also {
        assert!(shown.contains(a), "{a:?} not in {shown:?}");
    }
    assert!(!shown.contains('\n'), "{shown}");
}

#[test]
fn each_rule_names_field_and_value() {
    let cases = cases();
    assert!(cases.len() > 50);
    for Case {
        field,
        value,
        also,
        mutate,
    } in cases
    {
        let mut c = Config::paper_default();
        mutate(&mut c);
        assert_first_error(&c, field, value, also);
    }
}

/// Reaches one float field of a configuration.
type Accessor = fn(&mut Config) -> &mut f64;

/// Every float field, by dotted path.
fn float_fields() -> Vec<(&'static str, Accessor)> {
    vec![
        ("well.profile.kickoff_md_m", |c| {
            &mut profile(c).kickoff_md_m
        }),
        ("well.profile.landing_md_m", |c| {
            &mut profile(c).landing_md_m
        }),
        ("well.profile.build_rate_deg_per_30m", |c| {
            &mut profile(c).build_rate_deg_per_30m
        }),
        ("well.profile.td_md_m", |c| &mut profile(c).td_md_m),
        ("well.profile.azimuth_deg", |c| &mut profile(c).azimuth_deg),
        ("fluid.mud_density_kg_m3", |c| {
            &mut c.fluid.mud_density_kg_m3
        }),
        ("fluid.drag_n_s_per_m2", |c| &mut c.fluid.drag_n_s_per_m2),
        ("string.sections[0].od_m", |c| &mut s0(c).od_m),
        ("string.sections[0].id_m", |c| &mut s0(c).id_m),
        ("string.sections[0].length_m", |c| {
            s0(c).length_m.insert(4200.0)
        }),
        ("string.sections[0].density_kg_m3", |c| {
            &mut s0(c).density_kg_m3
        }),
        ("string.sections[0].youngs_modulus_pa", |c| {
            &mut s0(c).youngs_modulus_pa
        }),
        ("friction.mu_static", |c| &mut c.friction.mu_static),
        ("friction.mu_dynamic", |c| &mut c.friction.mu_dynamic),
        ("friction.v_critical_m_s", |c| {
            &mut c.friction.v_critical_m_s
        }),
        ("friction.presliding_m", |c| &mut c.friction.presliding_m),
        ("friction.stribeck_velocity_m_s", |c| {
            &mut c.friction.stribeck_velocity_m_s
        }),
        ("friction.lugre_damping_ratio", |c| {
            &mut c.friction.lugre_damping_ratio
        }),
        ("friction.karnopp_window_m_s", |c| {
            &mut c.friction.karnopp_window_m_s
        }),
        ("bit.rop_coefficient_m_per_s_per_kn", |c| {
            &mut c.bit.rop_coefficient_m_per_s_per_kn
        }),
        ("bit.wob_critical_kn", |c| &mut c.bit.wob_critical_kn),
        ("bit.wob_exponent", |c| &mut c.bit.wob_exponent),
        ("operation.nominal_wob_kn", |c| {
            &mut c.operation.nominal_wob_kn
        }),
        ("operation.amplitude_kn", |c| &mut c.operation.amplitude_kn),
        ("operation.displacement_amplitude_m", |c| {
            &mut c.operation.displacement_amplitude_m
        }),
        ("operation.frequency_hz", |c| &mut c.operation.frequency_hz),
        ("numerics.dx_m", |c| &mut c.numerics.dx_m),
        ("numerics.dt_s", |c| c.numerics.dt_s.insert(5e-5)),
        ("numerics.rms_window_s", |c| &mut c.numerics.rms_window_s),
        ("telemetry.latency_s", |c| c.telemetry.latency_s.insert(3.0)),
        ("telemetry.sample_interval_s", |c| {
            &mut c.telemetry.sample_interval_s
        }),
        ("telemetry.bit_rate_bps", |c| &mut c.telemetry.bit_rate_bps),
        ("telemetry.wob_range_kn", |c| &mut c.telemetry.wob_range_kn),
        ("telemetry.rms_range_g", |c| &mut c.telemetry.rms_range_g),
        ("telemetry.stale_after_s", |c| {
            c.telemetry.stale_after_s.insert(10.0)
        }),
        ("telemetry.wob_average_s", |c| {
            &mut c.telemetry.wob_average_s
        }),
    ]
}

#[test]
fn every_float_field_refuses_nan_and_infinities() {
    let fields = float_fields();
    for (field, get) in &fields {
        // The accessor alone (which may fill an Option) keeps it valid.
        let mut c = Config::paper_default();
        get(&mut c);
        assert!(c.validate().is_ok(), "{field}: {:?}", c.validate());
        for (x, shown) in [
            (f64::NAN, "nan"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            let mut c = Config::paper_default();
            *get(&mut c) = x;
            assert_first_error(&c, field, shown, &["finite"]);
        }
    }
}

#[test]
fn toml_nan_and_inf_literals_are_refused_with_origin() {
    for (from, to, field, value) in [
        (
            "mu_static = 0.30",
            "mu_static = nan",
            "friction.mu_static",
            "nan",
        ),
        (
            "od_m = 0.127",
            "od_m = inf",
            "string.sections[0].od_m",
            "inf",
        ),
        (
            "td_md_m = 4200.0",
            "td_md_m = -inf",
            "well.profile.td_md_m",
            "-inf",
        ),
        (
            "drag_n_s_per_m2 = 5.0",
            "drag_n_s_per_m2 = +inf",
            "fluid.drag_n_s_per_m2",
            "inf",
        ),
        ("dx_m = 5.0", "dx_m = -nan", "numerics.dx_m", "nan"),
        (
            "amplitude_kn = 0.0",
            "amplitude_kn = +nan",
            "operation.amplitude_kn",
            "nan",
        ),
    ] {
        let shown = parse(&paper_with(from, to)).expect_err(to).to_string();
        let want = format!("test.toml: {field} = {value} must be a finite number");
        assert!(shown.starts_with(&want), "{shown}");
    }
}

#[test]
fn lengths_that_add_up_are_accepted() {
    let ok = [
        two_sections([Some(3000.0), Some(1200.0)]),
        two_sections([Some(3000.0), Some(1200.0 + 1e-7)]),
        two_sections([Some(4199.0), None]),
    ];
    for (i, m) in ok.iter().enumerate() {
        let mut c = Config::paper_default();
        m(&mut c);
        assert!(c.validate().is_ok(), "{i}: {:?}", c.validate());
    }
    // With a survey the TD is unknown here, so any positive lengths pass,
    // and the (still validated) profile need not match them.
    let mut c = Config::paper_default();
    two_sections([Some(9000.0), Some(5.0)])(&mut c);
    c.well.survey = Some("well.csv".into());
    assert!(c.validate().is_ok(), "{:?}", c.validate());
    c.well.profile = None;
    assert!(c.validate().is_ok(), "{:?}", c.validate());
}

#[test]
fn validate_all_reports_every_problem_in_order() {
    let mut c = Config::paper_default();
    c.numerics.dx_m = -5.0;
    s0(&mut c).id_m = 0.2;
    c.friction.mu_static = f64::NAN;
    let fields: Vec<String> = c
        .validate_all()
        .into_iter()
        .map(|e| match e {
            ConfigError::Invalid { field, .. } => field,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(
        fields,
        [
            "string.sections[0].id_m",
            "friction.mu_static",
            "numerics.dx_m"
        ]
    );
    assert_eq!(
        c.validate().unwrap_err().to_string(),
        "string.sections[0].id_m = 0.2 must be less than od_m = 0.127"
    );
}
