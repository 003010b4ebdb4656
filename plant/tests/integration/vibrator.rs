//! The vibrator's envelope on the real boundary motion: the stroke holds,
//! force and power never exceed their limits, and on a long frictionless
//! vertical string the largest force delivered without saturation is
//! min(F_max, Z omega X_max, Z v_max).

use surfvib_plant::model::trajectory::{Station, Trajectory};
use surfvib_plant::model::vibrator::VibratorSpec;
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_shared::config::{Config, Excitation, VibratorModel};

fn paper_spec(vibrator: VibratorSpec, amplitude: f64, frequency: f64) -> ModelSpec {
    let cfg = Config::paper_default();
    let mut spec = ModelSpec::from_config(&cfg, None).unwrap();
    spec.vibrator = Some(vibrator);
    spec.amplitude = amplitude;
    spec.frequency = frequency;
    spec
}

const WIDE: VibratorSpec = VibratorSpec {
    stroke: 1.0,
    max_speed: 10.0,
    max_force: 1e7,
    max_power: 1e10,
};

#[test]
fn the_envelope_is_the_default_and_ideal_turns_it_off() {
    let mut cfg = Config::paper_default();
    let spec = ModelSpec::from_config(&cfg, None).unwrap();
    assert_eq!(
        spec.vibrator,
        Some(VibratorSpec {
            stroke: 0.075,
            max_speed: 0.5,
            max_force: 60e3,
            max_power: 30e3,
        })
    );
    cfg.vibrator.model = Some(VibratorModel::Ideal);
    assert!(ModelSpec::from_config(&cfg, None)
        .unwrap()
        .vibrator
        .is_none());
    cfg.vibrator.model = None;
    cfg.operation.excitation = Excitation::Displacement;
    assert!(ModelSpec::from_config(&cfg, None)
        .unwrap()
        .vibrator
        .is_none());
}

#[test]
fn absent_envelope_changes_nothing() {
    let mut cfg = Config::paper_default();
    cfg.vibrator.model = Some(VibratorModel::Ideal);
    let mut spec = ModelSpec::from_config(&cfg, None).unwrap();
    assert!(spec.vibrator.is_none());
    spec.amplitude = 20e3;
    let mut ideal = Model::new(&spec).unwrap();
    // An envelope that never binds gives the same motion bit for bit.
    spec.vibrator = Some(WIDE);
    let mut wide = Model::new(&spec).unwrap();
    for _ in 0..20_000 {
        ideal.step();
        wide.step();
    }
    assert_eq!(ideal.displacement(), wide.displacement());
    assert_eq!(ideal.outputs(), wide.outputs());
    assert!(ideal.vibrator_saturation().is_none());
    let s = wide.vibrator_saturation().unwrap();
    assert_eq!(s.any_s, 0.0, "{s:?}");
    assert!(s.peak_stroke > 0.0 && s.peak_force > 19e3, "{s:?}");
}

#[test]
fn a_displacement_beyond_the_stroke_is_held_at_the_stroke() {
    // 50 kN at 1 Hz moves the top about 58 mm; the stroke is 20 mm.
    let stroke = 0.02;
    let spec = paper_spec(VibratorSpec { stroke, ..WIDE }, 50e3, 1.0);
    let mut m = Model::new(&spec).unwrap();
    let mut worst: f64 = 0.0;
    let mut bound_steps = 0;
    for _ in 0..(10.0 / m.dt()) as usize {
        m.step();
        let st = m.vibrator_state().unwrap();
        // The stroke used is the top's displacement from its mount.
        let x = m.displacement()[0] - m.vibrator_mount().unwrap();
        assert_eq!(x, st.stroke_used);
        worst = worst.max(x.abs());
        if st.saturating() {
            bound_steps += 1;
        }
    }
    let s = m.vibrator_saturation().unwrap();
    assert!(worst <= stroke * (1.0 + 1e-9), "|x_osc| reached {worst} m");
    // The piston decelerates onto the stop (STROKE_APPROACH_S), so it
    // comes within a fraction of a percent of it rather than touching it.
    assert!(worst >= stroke * 0.99, "the stroke never bound: {worst}");
    assert!(s.stroke_s > 1.0, "{s:?}");
    assert_eq!(s.overrun_s, 0.0, "{s:?}");
    assert!((s.any_s - bound_steps as f64 * m.dt()).abs() < 1e-9);
}

/// Steps `m` for `seconds` and checks every step's force and power against
/// `v`, the power from the model's own outputs (hook load, top velocity,
/// mount motion), not from the envelope's record.
fn check_force_and_power(m: &mut Model, v: VibratorSpec, seconds: f64) {
    let tau = m.dt();
    for _ in 0..(seconds / tau) as usize {
        let mount_before = m.vibrator_mount().unwrap();
        m.step();
        let f = m.outputs().hook_load - m.hook_static();
        let mount_velocity = (m.vibrator_mount().unwrap() - mount_before) / tau;
        let v_osc = m.velocity()[0] - mount_velocity;
        let tol = 1e-9 * v.max_force + 1e-6 * m.hook_static().abs() * 1e-6;
        assert!(
            f.abs() <= v.max_force + tol,
            "force {f} N > {}",
            v.max_force
        );
        let p = (f * v_osc).abs();
        assert!(
            p <= v.max_power * (1.0 + 1e-6) + 1e-3,
            "power {p} W > {} W at t = {}",
            v.max_power,
            m.time()
        );
    }
}

#[test]
fn force_and_power_never_exceed_their_limits() {
    for (f_hz, power_kw) in [(1.0, 30.0), (5.0, 10.0), (10.0, 30.0), (20.0, 5.0)] {
        let v = VibratorSpec {
            stroke: 0.075,
            max_speed: 0.5,
            max_force: 60e3,
            max_power: power_kw * 1e3,
        };
        let mut m = Model::new(&paper_spec(v, 500e3, f_hz)).unwrap();
        check_force_and_power(&mut m, v, 6.0);
        let s = m.vibrator_saturation().unwrap();
        assert!(s.peak_force <= v.max_force * (1.0 + 1e-12), "{s:?}");
        assert!(s.peak_power <= v.max_power * (1.0 + 1e-9), "{s:?}");
        assert!(s.any_s > 1.0, "{f_hz} Hz: nothing bound: {s:?}");
        if power_kw <= 10.0 {
            assert!(s.power_s > 0.1, "{f_hz} Hz: power never bound: {s:?}");
        } else {
            assert!(s.force_s > 0.1, "{f_hz} Hz: force never bound: {s:?}");
        }
    }
}

/// A frictionless vertical string so long that no reflection reaches the
/// top during the run: the top sees Z = A sqrt(E rho).
fn long_vertical(vibrator: VibratorSpec) -> ModelSpec {
    let mut cfg = Config::paper_default();
    cfg.numerics.dx_m = 10.0;
    let td = 70_000.0;
    let at = |md: f64| Station {
        md,
        inc: 0.0,
        azi: 0.0,
    };
    let path = Trajectory::from_stations(vec![at(0.0), at(td)]).unwrap();
    let mut spec = ModelSpec::from_config(&cfg, Some(path)).unwrap();
    spec.friction.mu_static = 0.0;
    spec.friction.mu_dynamic = 0.0;
    spec.drag = 0.0;
    spec.bit.rop_coefficient = 0.0;
    spec.amplitude = 0.0;
    spec.vibrator = Some(vibrator);
    spec
}

/// Whether a force amplitude `amplitude` at `f_hz` is delivered without any
/// limit binding once ramped up (a linear ramp from zero leaves no mean
/// offset in the top's motion) and held for a while.
fn deliverable(spec: &ModelSpec, amplitude: f64, f_hz: f64) -> bool {
    let mut m = Model::new(spec).unwrap();
    let ramp = (6.0 / f_hz).max(6.0);
    let hold = (4.0 / f_hz).max(2.0);
    let tau = m.dt();
    while m.time() < ramp {
        m.set_excitation(amplitude * m.time() / ramp, f_hz);
        m.step();
    }
    m.set_excitation(amplitude, f_hz);
    let before = m.vibrator_saturation().unwrap().any_s;
    let c = spec.sections[0].wave_speed();
    assert!(
        2.0 * spec.length() / c > ramp + hold + tau,
        "string too short"
    );
    while m.time() < ramp + hold {
        m.step();
    }
    m.vibrator_saturation().unwrap().any_s == before
}

/// The largest deliverable amplitude, by bisection, N.
fn largest_deliverable(spec: &ModelSpec, f_hz: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 120e3);
    for _ in 0..10 {
        let mid = 0.5 * (lo + hi);
        if deliverable(spec, mid, f_hz) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn feasible_region_is_min_of_force_stroke_and_flow() {
    let envelopes = [
        // Stroke at low frequency, then force.
        VibratorSpec {
            stroke: 0.05,
            max_speed: 0.6,
            max_force: 50e3,
            max_power: 1e10,
        },
        // Stroke at low frequency, then flow.
        VibratorSpec {
            stroke: 0.05,
            max_speed: 0.25,
            max_force: 200e3,
            max_power: 1e10,
        },
    ];
    let freqs = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0];
    let mut rows = Vec::new();
    std::thread::scope(|scope| {
        let handles: Vec<_> = envelopes
            .iter()
            .map(|v| {
                scope.spawn(move || {
                    let spec = long_vertical(*v);
                    let s = spec.sections[0];
                    let z = s.area() * (s.youngs_modulus * s.density).sqrt();
                    freqs
                        .iter()
                        .map(|&f| {
                            let w = std::f64::consts::TAU * f;
                            let expected = v.max_force.min(z * w * v.stroke).min(z * v.max_speed);
                            (*v, f, z, expected, largest_deliverable(&spec, f))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            rows.extend(h.join().unwrap());
        }
    });
    let mut worst: f64 = 0.0;
    for (v, f, z, expected, got) in &rows {
        let rel = (got - expected) / expected;
        println!(
            "X {:.3} m, v {:.2} m/s, F {:.0} kN, Z {:.1} kN s/m, {f:5.1} Hz: expected {:6.2} kN, \
             largest delivered {:6.2} kN ({:+.1}%)",
            v.stroke,
            v.max_speed,
            v.max_force / 1e3,
            z / 1e3,
            expected / 1e3,
            got / 1e3,
            100.0 * rel
        );
        worst = worst.max(rel.abs());
    }
    assert!(worst < 0.10, "worst relative error {:.1}%", 100.0 * worst);
}
