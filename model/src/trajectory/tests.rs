//! Unit tests of survey parsing, profiles and the minimum-curvature path.

use std::f64::consts::TAU;

use super::arc::{dot, norm, scale, sub, unit_tangent};
use super::*;

const PAPER_RATE: f64 = 0.0524 / 30.0;

fn paper() -> ProfileSpec {
    ProfileSpec {
        kickoff_md: 1290.0,
        landing_md: 2190.0,
        build_rate: PAPER_RATE,
        td_md: 4200.0,
        azimuth: 0.0,
    }
}

fn paper_delta() -> f64 {
    PAPER_RATE * 900.0
}

fn paper_radius() -> f64 {
    1.0 / PAPER_RATE
}

fn horizontal(p: &PathPoint) -> f64 {
    p.north.hypot(p.east)
}

fn station(md: f64, inc_deg: f64, azi_deg: f64) -> Station {
    Station {
        md,
        inc: inc_deg.to_radians(),
        azi: azi_deg.to_radians(),
    }
}

/// Into (-pi, pi], for comparing azimuths.
fn wrap_pi(a: f64) -> f64 {
    let w = wrap_azimuth(a);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

fn assert_vec_close(a: Vec3, b: Vec3, tol: f64, what: &str) {
    assert!(norm(sub(a, b)) <= tol, "{what}: {a:?} vs {b:?} (tol {tol})");
}

/// A 3D well whose arcs change inclination and azimuth together.
fn three_d() -> Trajectory {
    Trajectory::from_stations(vec![
        station(0.0, 0.0, 0.0),
        station(200.0, 5.0, 20.0),
        station(500.0, 35.0, 80.0),
        station(800.0, 60.0, 150.0),
        station(1100.0, 85.0, 250.0),
    ])
    .unwrap()
}

/// MDs strictly inside each interval, away from stations where one-sided
/// derivatives differ.
fn interior_mds(t: &Trajectory) -> Vec<f64> {
    t.stations()
        .windows(2)
        .flat_map(|w| {
            let (a, b) = (w[0].md, w[1].md);
            (1..10).map(move |k| a + (b - a) * (k as f64 - 0.5) / 9.0)
        })
        .collect()
}

fn err(text: &str) -> TrajectoryError {
    Trajectory::from_survey_csv(text).unwrap_err()
}

fn profile_err(p: ProfileSpec) -> TrajectoryError {
    Trajectory::from_profile(&p).unwrap_err()
}

#[test]
fn paper_profile_landing_matches_closed_form() {
    let t = Trajectory::from_profile(&paper()).unwrap();
    let (delta, r) = (paper_delta(), paper_radius());
    let p = t.point(2190.0);
    assert_close(p.inc, delta, 1e-12, "landing inc");
    assert!(
        (p.inc.to_degrees() - 90.06).abs() < 0.01,
        "{}",
        p.inc.to_degrees()
    );
    assert_close(p.tvd, 1290.0 + r * delta.sin(), 1e-9, "landing tvd");
    assert_close(
        horizontal(&p),
        r * (1.0 - delta.cos()),
        1e-9,
        "landing displacement",
    );
}

#[test]
fn paper_profile_td_follows_the_hold() {
    let t = Trajectory::from_profile(&paper()).unwrap();
    let (delta, r) = (paper_delta(), paper_radius());
    let p = t.point(4200.0);
    assert_close(t.td(), 4200.0, 0.0, "td");
    assert_close(
        p.tvd,
        1290.0 + r * delta.sin() + 2010.0 * delta.cos(),
        1e-9,
        "td tvd",
    );
    let disp = r * (1.0 - delta.cos()) + 2010.0 * delta.sin();
    assert_close(horizontal(&p), disp, 1e-9, "td displacement");
    assert_close(p.inc, delta, 1e-12, "td inc");
}

#[test]
fn paper_profile_curvature_by_section() {
    let t = Trajectory::from_profile(&paper()).unwrap();
    for md in [0.0, 500.0, 1289.9] {
        assert_eq!(t.point(md).k_b, 0.0, "vertical at {md}");
    }
    for md in [1290.0, 1300.0, 1700.0, 2189.9] {
        let p = t.point(md);
        assert_close(p.k_b, PAPER_RATE, 1e-15, "build k_b");
        assert_close(p.k_alpha, PAPER_RATE, 1e-12, "build k_alpha");
        assert_close(norm(p.curvature), PAPER_RATE, 1e-15, "build |curvature|");
    }
    for md in [2190.0, 3000.0, 4200.0] {
        assert_eq!(t.point(md).k_b, 0.0, "lateral at {md}");
    }
}

#[test]
fn paper_profile_integral_of_sin_inc_is_the_displacement() {
    let t = Trajectory::from_profile(&paper()).unwrap();
    let (delta, r) = (paper_delta(), paper_radius());
    // Midpoint rule, 1 m steps.
    let integral: f64 = (0..4200).map(|k| t.point(k as f64 + 0.5).inc.sin()).sum();
    let expected = r * (1.0 - delta.cos()) + 2010.0 * delta.sin();
    assert!(
        ((integral - expected) / expected).abs() < 1e-6,
        "{integral} vs {expected}"
    );
}

#[test]
fn tvd_between_is_exact_on_arcs() {
    let t = Trajectory::from_profile(&paper()).unwrap();
    let (delta, r) = (paper_delta(), paper_radius());
    assert_close(
        t.tvd_between(1290.0, 2190.0),
        r * delta.sin(),
        1e-9,
        "build tvd",
    );
    let theta = PAPER_RATE * 300.0;
    assert_close(
        t.tvd_between(1290.0, 1590.0),
        r * theta.sin(),
        1e-9,
        "partial build",
    );
    assert_close(
        t.tvd_between(2190.0, 1290.0),
        -r * delta.sin(),
        1e-9,
        "reversed",
    );
    assert_close(
        t.tvd_between(-10.0, 1000.0),
        1000.0,
        1e-12,
        "clamped vertical",
    );
}

#[test]
fn sampled_survey_reproduces_the_profile() {
    let spec = ProfileSpec {
        azimuth: 37f64.to_radians(),
        ..paper()
    };
    let exact = Trajectory::from_profile(&spec).unwrap();
    let mut csv = String::from("md_m,inc_deg,azi_deg\n");
    for k in 0..=140 {
        let md = 30.0 * k as f64;
        let inc = (PAPER_RATE * (md - 1290.0)).clamp(0.0, paper_delta());
        csv.push_str(&format!("{md},{},37\n", inc.to_degrees()));
    }
    let sampled = Trajectory::from_survey_csv(&csv).unwrap();
    assert_eq!(sampled.stations().len(), 141);
    for k in 0..=600 {
        let md = 7.0 * k as f64;
        let (a, b) = (exact.point(md), sampled.point(md));
        let (ra, rb) = ([a.north, a.east, a.tvd], [b.north, b.east, b.tvd]);
        assert_vec_close(ra, rb, 1e-6, &format!("position at {md}"));
        assert_close(a.k_b, b.k_b, 1e-12, "k_b");
    }
}

#[test]
fn azimuth_wraps_across_north() {
    let csv = "md_m,inc_deg,azi_deg\n0,90,359\n100,90,1\n";
    let t = Trajectory::from_survey_csv(csv).unwrap();
    let end = t.point(100.0);
    let dogleg = t.point(50.0).k_b * 100.0;
    assert_close(dogleg.to_degrees(), 2.0, 1e-9, "dogleg deg");
    assert!(end.north > 99.99, "north {}", end.north);
    assert!(end.east.abs() < 1e-6, "east {}", end.east);
    let mid = t.point(50.0);
    assert!(wrap_pi(mid.azi).abs() < 1e-9, "mid azi {}", mid.azi);
    assert_close(
        mid.k_phi,
        2f64.to_radians() / 100.0,
        1e-12,
        "k_phi (right turn)",
    );
    assert!(mid.curvature[1] > 0.0, "turning towards east at north");
}

#[test]
fn three_d_arc_satisfies_frenet_identities() {
    let t = three_d();
    for md in interior_mds(&t) {
        let p = t.point(md);
        assert_close(norm(p.tangent), 1.0, 1e-12, "|t|");
        assert_close(dot(p.tangent, p.curvature), 0.0, 1e-12, "t . c");
        assert_close(norm(p.curvature), p.k_b, 1e-12, "|c| = k_b");
        let identity = (p.k_alpha.powi(2) + (p.k_phi * p.inc.sin()).powi(2)).sqrt();
        assert_close(identity, p.k_b, 1e-12, "k_b identity");
        assert_vec_close(
            p.tangent,
            unit_tangent(p.inc, p.azi),
            1e-12,
            "t from angles",
        );
    }
}

#[test]
fn three_d_arc_derivatives_match_finite_differences() {
    let t = three_d();
    let h = 1e-4;
    for md in interior_mds(&t) {
        let (p, a, b) = (t.point(md), t.point(md - h), t.point(md + h));
        let dt = scale(sub(b.tangent, a.tangent), 0.5 / h);
        assert_vec_close(p.curvature, dt, 1e-6, "curvature vs d tangent");
        let dr = scale(
            sub([b.north, b.east, b.tvd], [a.north, a.east, a.tvd]),
            0.5 / h,
        );
        assert_vec_close(p.tangent, dr, 1e-6, "tangent vs d position");
        assert_close(p.k_alpha, (b.inc - a.inc) * 0.5 / h, 1e-6, "k_alpha");
        assert_close(p.k_phi, wrap_pi(b.azi - a.azi) * 0.5 / h, 1e-6, "k_phi");
    }
}

#[test]
fn build_curvature_points_up_and_along_azimuth() {
    let az = 45f64.to_radians();
    let t = Trajectory::from_profile(&ProfileSpec {
        azimuth: az,
        ..paper()
    })
    .unwrap();
    // Strictly inside and below 90 deg: at the kickoff the curvature is horizontal,
    // and past 90 deg (the paper lands at 90.06) it points slightly back.
    for md in [1290.5, 1500.0, 2000.0, 2100.0] {
        let c = t.point(md).curvature;
        assert!(c[2] < 0.0, "down component {} at {md}", c[2]);
        assert!(
            c[0] * az.cos() + c[1] * az.sin() > 0.0,
            "along azimuth at {md}"
        );
        assert_close(c[0] * az.sin() - c[1] * az.cos(), 0.0, 1e-15, "planar");
    }
}

#[test]
fn station_positions_match_arc_ends() {
    let t = Trajectory::from_stations(vec![
        station(0.0, 0.0, 0.0),
        station(1000.0, 0.0, 0.0),
        station(1500.0, 1e-5, 10.0),
        station(2000.0, 30.0, 350.0),
        station(2400.0, 170.0, 200.0),
        station(2500.0, 170.0, 200.0),
        station(3000.0, 10.0, 15.0),
    ])
    .unwrap();
    for (i, arc) in t.arcs.iter().enumerate() {
        let end = add(t.positions[i], arc.state(arc.dmd).offset);
        assert_vec_close(end, t.positions[i + 1], 1e-9, &format!("arc {i} end"));
        assert_vec_close(arc.state(arc.dmd).tangent, arc.t2, 1e-12, "arc end tangent");
    }
    // Just below each station must agree with the station itself.
    for s in &t.stations()[1..] {
        let (a, b) = (t.point(s.md - 1e-9), t.point(s.md));
        assert_vec_close(
            [a.north, a.east, a.tvd],
            [b.north, b.east, b.tvd],
            1e-8,
            "continuity",
        );
    }
}

#[test]
fn dogleg_matches_the_field_notes_formula() {
    let pairs = [
        (10.0, 20.0, 30.0, 40.0),
        (90.0, 359.0, 90.0, 1.0),
        (5.0, 0.0, 175.0, 180.0),
    ];
    for (i1, a1, i2, a2) in pairs {
        let (a, b) = (station(0.0, i1, a1), station(1.0, i2, a2));
        let arc = Arc::between(&a, &b);
        let cos_b = (b.inc - a.inc).cos()
            - a.inc.sin() * b.inc.sin() * (1.0 - wrap_pi(b.azi - a.azi).cos());
        assert_close(arc.beta, cos_b.clamp(-1.0, 1.0).acos(), 1e-9, "dogleg");
    }
}

#[test]
fn point_clamps_md_to_the_well() {
    let t = three_d();
    assert_eq!(t.point(-5.0), t.point(0.0));
    assert_eq!(t.point(1e9), t.point(1100.0));
    assert_eq!(t.point(1e9).md, 1100.0);
    assert!(t.point(f64::NAN).tvd.is_nan());
}

#[test]
fn vertical_points_report_heading_azimuth_and_build_rate() {
    let az = 120f64.to_radians();
    let t = Trajectory::from_profile(&ProfileSpec {
        azimuth: az,
        ..paper()
    })
    .unwrap();
    let top = t.point(100.0);
    assert_close(top.azi, az, 1e-12, "vertical-section azimuth");
    assert_eq!((top.k_phi, top.k_alpha, top.inc), (0.0, 0.0, 0.0));
    let kickoff = t.point(1290.0);
    assert_close(kickoff.azi, az, 1e-12, "kickoff azimuth");
    assert_eq!(kickoff.k_alpha, kickoff.k_b);
    assert_eq!(kickoff.k_phi, 0.0);
}

#[test]
fn drop_to_vertical_at_td_decreases_inclination() {
    let t = Trajectory::from_stations(vec![station(0.0, 20.0, 60.0), station(100.0, 0.0, 0.0)])
        .unwrap();
    let td = t.point(100.0);
    assert!(td.inc.abs() < 1e-12);
    assert_close(td.k_alpha, -td.k_b, 1e-15, "k_alpha at td");
    assert_close(td.azi, 60f64.to_radians(), 1e-9, "incoming azimuth");
    assert_close(t.point(99.0).k_alpha, -td.k_b, 1e-12, "k_alpha above td");
}

#[test]
fn straight_inclined_interval_is_a_line() {
    let t = Trajectory::from_stations(vec![station(0.0, 30.0, 200.0), station(50.0, 30.0, 200.0)])
        .unwrap();
    let p = t.point(20.0);
    let expected = scale(unit_tangent(30f64.to_radians(), 200f64.to_radians()), 20.0);
    assert_vec_close([p.north, p.east, p.tvd], expected, 1e-12, "line");
    assert_eq!((p.k_b, p.curvature), (0.0, [0.0; 3]));
}

#[test]
fn profile_build_to_180_is_a_semicircle() {
    let spec = ProfileSpec {
        kickoff_md: 0.0,
        landing_md: PI * 100.0,
        build_rate: 0.01,
        td_md: PI * 100.0,
        azimuth: 0.0,
    };
    let t = Trajectory::from_profile(&spec).unwrap();
    assert_eq!(
        t.stations().len(),
        3,
        "split build, no kickoff or hold station"
    );
    let end = t.point(t.td());
    assert_close(end.tvd, 0.0, 1e-9, "back at surface depth");
    assert_close(end.north, 200.0, 1e-9, "diameter");
    assert_close(end.inc, PI, 1e-9, "pointing up");
}

#[test]
fn csv_accepts_spaces_crlf_comments_and_any_order() {
    let a = Trajectory::from_survey_csv(
        "\u{feff}# survey\r\n md_m , inc_deg , azi_deg \r\n\r\n0,0,0\r\n  # mid\r\n100, 10 ,45\r\n",
    )
    .unwrap();
    let b = Trajectory::from_survey_csv("azi_deg,md_m,inc_deg\n0,0,0\n45,100,10").unwrap();
    assert_eq!(a.stations(), b.stations());
    assert_eq!(a.stations()[1], station(100.0, 10.0, 45.0));
    let w = Trajectory::from_survey_csv("md_m,inc_deg,azi_deg\n0,0,-90\n10,0,720\n").unwrap();
    assert_close(
        w.stations()[0].azi,
        1.5 * PI,
        1e-12,
        "negative azimuth wrapped",
    );
    assert_eq!(w.stations()[1].azi, 0.0);
}

#[test]
fn csv_garbage_never_panics() {
    let fixed = [
        "",
        "\u{0}\u{ff}",
        "md_m,inc_deg,azi_deg",
        " md_m , inc_deg , azi_deg ",
        "md_m,inc_deg,azi_deg\r\n0,0,0\r\n",
        ",,,\n,,,",
        "md_m,inc_deg,azi_deg\n0,0,0\n1e308,180,1e308\n",
        "md_m,inc_deg,azi_deg\n0,0,0\n1e-300,90,0\n",
        "\r\r\r",
        "md_m,inc_deg,azi_deg\n0,0,0\n0.1,180,0\n",
    ];
    for text in fixed {
        if let Ok(t) = Trajectory::from_survey_csv(text) {
            let _ = t.point(t.td() * 0.5);
        }
    }
    // Deterministic pseudo-random text from CSV-ish characters and bytes.
    let alphabet: Vec<char> = "0123456789.,-+e#\n\r nanifmd_incazideg\u{0}\u{ff}é"
        .chars()
        .collect();
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    for _ in 0..3000 {
        let mut text = String::from(if state & 1 == 0 {
            "md_m,inc_deg,azi_deg\n"
        } else {
            ""
        });
        for _ in 0..(state % 60) {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            text.push(alphabet[(state % alphabet.len() as u64) as usize]);
        }
        if let Ok(t) = Trajectory::from_survey_csv(&text) {
            let p = t.point(t.td() * 0.37);
            assert!(p.k_b.is_finite() && p.tvd.is_finite(), "{text:?}");
        }
    }
}

#[test]
fn csv_rejects_missing_header() {
    for text in ["", "\n  \n# only a comment\n"] {
        assert_eq!(err(text), TrajectoryError::MissingHeader);
    }
    assert!(err("").to_string().contains("md_m,inc_deg,azi_deg"));
}

#[test]
fn csv_rejects_bad_header() {
    let e = err("md,inc\n0,0\n");
    assert!(
        matches!(e, TrajectoryError::BadHeader { line: 1, .. }),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "survey line 1: header must be md_m,inc_deg,azi_deg, found \"md,inc\""
    );
    let dup = err("# c\nmd_m,md_m,inc_deg,azi_deg\n");
    assert!(
        matches!(dup, TrajectoryError::BadHeader { line: 2, .. }),
        "{dup:?}"
    );
}

#[test]
fn csv_rejects_extra_columns() {
    let e = err("md_m,inc_deg,tvd_m,azi_deg,dls\n");
    assert_eq!(
        e,
        TrajectoryError::ExtraColumns {
            line: 1,
            names: vec!["tvd_m".into(), "dls".into()]
        }
    );
    let msg = e.to_string();
    assert!(
        msg.contains("survey line 1") && msg.contains("tvd_m") && msg.contains("dls"),
        "{msg}"
    );
}

#[test]
fn csv_rejects_wrong_field_count() {
    let e = err("md_m,inc_deg,azi_deg\n0,0,0\n\n# c\n30,1\n");
    assert_eq!(
        e,
        TrajectoryError::WrongFieldCount {
            line: 5,
            expected: 3,
            found: 2
        }
    );
    assert_eq!(e.to_string(), "survey line 5: expected 3 values, found 2");
}

#[test]
fn csv_rejects_non_numbers() {
    let e = err("md_m,inc_deg,azi_deg\n0,0,0\n30,abc,0\n");
    assert!(
        matches!(
            e,
            TrajectoryError::NotANumber {
                line: 3,
                field: "inc_deg",
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "survey line 3: inc_deg = \"abc\" is not a number"
    );
}

#[test]
fn csv_rejects_non_finite() {
    let e = err("md_m,inc_deg,azi_deg\n0,0,0\n30,1,NaN\n");
    assert!(
        matches!(
            e,
            TrajectoryError::NonFinite {
                field: "azi_deg",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().starts_with("survey line 3: azi_deg = NaN"),
        "{e}"
    );
    let e = err("md_m,inc_deg,azi_deg\n0,0,0\ninf,1,0\n");
    assert!(e.to_string().contains("survey line 3: md_m = inf"), "{e}");
}

#[test]
fn csv_rejects_inclination_out_of_range() {
    for (bad, shown) in [("190", "190"), ("-0.5", "-0.5")] {
        let e = err(&format!("md_m,inc_deg,azi_deg\n0,0,0\n30,{bad},0\n"));
        assert!(
            matches!(e, TrajectoryError::InclinationOutOfRange { .. }),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("survey line 3: inc_deg = {shown} ")),
            "{msg}"
        );
        assert!(msg.contains("[0, 180]"), "{msg}");
    }
}

#[test]
fn csv_rejects_non_increasing_md() {
    let e = err("md_m,inc_deg,azi_deg\n0,0,0\n500,1,0\n400,2,0\n");
    assert_eq!(
        e.to_string(),
        "survey line 4: md_m = 400 is not greater than the previous station's 500 \
             (measured depth must increase strictly)"
    );
    let equal = err("md_m,inc_deg,azi_deg\n0,0,0\n500,1,0\n500,2,0\n");
    assert!(
        matches!(equal, TrajectoryError::MdNotIncreasing { .. }),
        "{equal:?}"
    );
}

#[test]
fn csv_rejects_first_md_not_zero() {
    let e = err("md_m,inc_deg,azi_deg\n12.5,0,0\n30,1,0\n");
    assert!(matches!(e, TrajectoryError::FirstMdNotZero { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("survey line 2: md_m = 12.5") && msg.contains("must be 0"),
        "{msg}"
    );
}

#[test]
fn csv_rejects_too_few_stations() {
    assert_eq!(
        err("md_m,inc_deg,azi_deg\n"),
        TrajectoryError::TooFewStations { found: 0 }
    );
    let e = err("md_m,inc_deg,azi_deg\n0,0,0\n");
    assert_eq!(e, TrajectoryError::TooFewStations { found: 1 });
    assert!(e.to_string().contains("found 1 station"), "{e}");
}

#[test]
fn stations_errors_name_the_index() {
    let nan = Trajectory::from_stations(vec![
        station(0.0, 0.0, 0.0),
        Station {
            inc: f64::NAN,
            ..station(10.0, 0.0, 0.0)
        },
    ]);
    let e = nan.unwrap_err();
    assert!(
        matches!(
            e,
            TrajectoryError::NonFinite {
                at: StationRef::Index(1),
                field: "inc_deg",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().starts_with("station index 1: inc_deg = NaN"),
        "{e}"
    );
    let steep = Trajectory::from_stations(vec![station(0.0, 0.0, 0.0), station(10.0, 200.0, 0.0)]);
    let msg = steep.unwrap_err().to_string();
    assert!(msg.starts_with("station index 1: inc_deg = 200 "), "{msg}");
    assert!(Trajectory::from_stations(vec![]).is_err());
}

#[test]
fn rejects_a_180_degree_dogleg() {
    let e = err("md_m,inc_deg,azi_deg\n0,90,0\n100,90,180\n");
    assert!(
        matches!(
            e,
            TrajectoryError::DoglegTooLarge {
                at: StationRef::Line(3),
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("survey line 3: dogleg of 180 deg"),
        "{e}"
    );
}

#[test]
fn profile_rejects_kickoff_below_landing() {
    let e = profile_err(ProfileSpec {
        kickoff_md: 2500.0,
        ..paper()
    });
    assert!(
        matches!(e, TrajectoryError::KickoffNotAboveLanding { .. }),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "profile: kickoff_md_m = 2500 must be less than landing_md_m = 2190"
    );
}

#[test]
fn profile_rejects_negative_kickoff() {
    let e = profile_err(ProfileSpec {
        kickoff_md: -1.0,
        ..paper()
    });
    assert_eq!(e, TrajectoryError::KickoffNegative { kickoff_md_m: -1.0 });
    assert!(e.to_string().contains("kickoff_md_m = -1"), "{e}");
}

#[test]
fn profile_rejects_td_above_landing() {
    let e = profile_err(ProfileSpec {
        td_md: 2000.0,
        ..paper()
    });
    assert!(matches!(e, TrajectoryError::TdAboveLanding { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "profile: td_md_m = 2000 must be at least landing_md_m = 2190"
    );
}

#[test]
fn profile_rejects_non_positive_build_rate() {
    let e = profile_err(ProfileSpec {
        build_rate: -1f64.to_radians() / 30.0,
        ..paper()
    });
    assert!(
        matches!(e, TrajectoryError::BuildRateNotPositive { .. }),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("build_rate_deg_per_30m = -1 "),
        "{e}"
    );
    assert!(Trajectory::from_profile(&ProfileSpec {
        build_rate: 0.0,
        ..paper()
    })
    .is_err());
}

#[test]
fn profile_rejects_landing_inclination_over_180() {
    // 7 deg/30 m over 900 m lands at 210 deg.
    let e = profile_err(ProfileSpec {
        build_rate: 7f64.to_radians() / 30.0,
        ..paper()
    });
    assert!(
        matches!(e, TrajectoryError::LandingInclinationTooLarge { .. }),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("of 210 deg") && msg.contains("build_rate_deg_per_30m = 7 "),
        "{msg}"
    );
    assert!(
        msg.contains("= 900 m") && msg.contains("exceeds 180 deg"),
        "{msg}"
    );
    // Exactly 180 deg is allowed.
    let flip = ProfileSpec {
        build_rate: 6f64.to_radians() / 30.0,
        ..paper()
    };
    assert!(Trajectory::from_profile(&flip).is_ok());
}

#[test]
fn profile_rejects_non_finite() {
    let e = profile_err(ProfileSpec {
        azimuth: f64::NAN,
        ..paper()
    });
    assert_eq!(
        e.to_string(),
        "profile: azimuth_deg = NaN is not finite (NaN and infinity are not allowed)"
    );
    let e = profile_err(ProfileSpec {
        td_md: f64::INFINITY,
        ..paper()
    });
    assert!(
        matches!(
            e,
            TrajectoryError::ProfileNonFinite {
                field: "td_md_m",
                ..
            }
        ),
        "{e:?}"
    );
}
