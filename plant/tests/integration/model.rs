//! Behaviour of the model as a whole: equilibrium, boundaries, errors,
//! determinism across compiled copies of the node loop.

use surfvib_plant::model::solver::Simd;
use surfvib_plant::model::{Model, ModelError, ModelSpec, DEFAULT_COURANT};
use surfvib_shared::config::{Config, FrictionModel, NormalForce};

fn paper() -> Config {
    Config::paper_default()
}

fn model(cfg: &Config) -> Model {
    Model::new(&ModelSpec::from_config(cfg, None).unwrap()).unwrap()
}

fn all_variants() -> Vec<Config> {
    let mut out = vec![];
    for law in FrictionModel::ALL {
        for nf in [NormalForce::Gravity, NormalForce::Full] {
            let mut c = paper();
            c.friction.model = law;
            c.friction.normal_force = nf;
            out.push(c);
        }
    }
    out
}

#[test]
fn the_paper_scheme_cannot_hold_the_string_at_rest() {
    // sgn(0) = 0: a node at rest feels no friction, so the slack-off
    // equilibrium (friction at its static limit) is lost on the first step
    // and the string starts to slide (the model = "paper" documentation).
    let mut cfg = paper();
    cfg.friction.model = FrictionModel::Paper;
    cfg.bit.rop_coefficient_m_per_s_per_kn = 0.0;
    let mut m = model(&cfg);
    m.run_steps(200);
    let vmax = m.velocity().iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(vmax > 1e-6, "max |v| = {vmax}");
}

#[test]
fn initial_state_is_an_exact_equilibrium() {
    // No drilling (the rock does not move) and no excitation: nothing may move.
    // The paper's printed scheme is the exception (next test).
    for mut cfg in all_variants()
        .into_iter()
        .filter(|c| c.friction.model != FrictionModel::Paper)
    {
        cfg.bit.rop_coefficient_m_per_s_per_kn = 0.0;
        let mut m = model(&cfg);
        let wob0 = m.outputs().wob;
        m.run_steps(2000);
        let vmax = m.velocity().iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            vmax < 1e-9,
            "{:?}/{:?}: max |v| = {vmax}",
            cfg.friction.model,
            cfg.friction.normal_force
        );
        let wob = m.outputs().wob;
        assert!(
            (wob - wob0).abs() < 1e-3 * wob0,
            "WOB drifted {wob0} -> {wob}"
        );
    }
}

#[test]
fn initial_wob_and_hook_load_follow_eq_12() {
    let m = model(&paper());
    let o = m.outputs();
    assert_eq!(o.wob, 60e3);
    let expected = m.axial_weight_total() - 60e3 - m.static_friction_total();
    assert!(
        (o.hook_load - expected).abs() < 1e-6 * expected,
        "{} vs {expected}",
        o.hook_load
    );
}

#[test]
fn unstable_time_step_is_refused_with_the_limit() {
    let mut cfg = paper();
    cfg.numerics.dt_s = Some(0.01);
    let err = Model::new(&ModelSpec::from_config(&cfg, None).unwrap()).unwrap_err();
    match &err {
        ModelError::Unstable { dt, limit, h } => {
            assert_eq!(*dt, 0.01);
            // h / sqrt(E / rho) for the paper's pipe at h = 5 m.
            let expected = 5.0 / (2.1e11f64 / 7850.0).sqrt();
            assert!(
                (limit - expected).abs() < 1e-9,
                "limit {limit} vs {expected}"
            );
            assert_eq!(*h, 5.0);
        }
        other => panic!("unexpected {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("stability limit") && msg.contains("9.667e-4"),
        "{msg}"
    );
}

#[test]
fn default_time_step_divides_the_tick_and_is_stable() {
    let m = model(&paper());
    let per_tick = 1e-3 / m.dt();
    assert!(
        (per_tick - per_tick.round()).abs() < 1e-9,
        "dt {} does not divide 1 ms",
        m.dt()
    );
    assert!(m.dt() <= DEFAULT_COURANT * m.stability_limit() + 1e-15);
    // The paper's grid: 5e-4 s, ten times the paper's tau.
    assert!((m.dt() - 5e-4).abs() < 1e-15, "dt {}", m.dt());
}

#[test]
fn vibration_stays_bounded_and_finite() {
    for mut cfg in all_variants() {
        cfg.operation.amplitude_kn = 30.0;
        cfg.operation.frequency_hz = 25.0;
        let mut m = model(&cfg);
        m.run_steps(20_000);
        let o = m.outputs();
        assert!(
            o.wob.is_finite() && o.wob >= 0.0 && o.wob < 500e3,
            "WOB {}",
            o.wob
        );
        assert!(m
            .displacement()
            .iter()
            .all(|u| u.is_finite() && u.abs() < 10.0));
    }
}

#[test]
fn lift_off_gives_zero_wob_not_tension() {
    let mut m = model(&paper());
    m.lift_off_bottom(0.5);
    m.run_steps(100);
    let o = m.outputs();
    assert_eq!(o.wob, 0.0);
    assert!(o.off_bottom);
    assert_eq!(o.rop, 0.0);
}

#[test]
fn excitation_retune_is_phase_continuous() {
    let mut cfg = paper();
    cfg.operation.amplitude_kn = 20.0;
    cfg.operation.frequency_hz = 10.0;
    let mut m = model(&cfg);
    m.run_steps(777);
    let before = m.exciter();
    m.set_excitation(20e3, 3.0);
    let after = m.exciter();
    assert_eq!(before.phase, after.phase);
    m.step();
    let dphi = m.exciter().phase - after.phase;
    assert!((dphi - std::f64::consts::TAU * 3.0 * m.dt()).abs() < 1e-12);
}

#[test]
fn every_compiled_node_loop_gives_identical_bits() {
    for mut cfg in all_variants() {
        cfg.operation.amplitude_kn = 20.0;
        cfg.operation.frequency_hz = 10.0;
        let mut a = model(&cfg);
        let mut b = model(&cfg);
        a.set_simd(Simd::Baseline);
        b.set_simd(Simd::detect());
        a.run_steps(3000);
        b.run_steps(3000);
        assert_eq!(
            a.displacement(),
            b.displacement(),
            "{:?}",
            cfg.friction.model
        );
        assert_eq!(a.velocity(), b.velocity());
        assert_eq!(a.outputs(), b.outputs());
        // The block close and the lane sum have their own compiled copies.
        assert!(a.sensors().updates() > 10);
        assert_eq!(a.sensors().window_rms(), b.sensors().window_rms());
        assert_eq!(a.sensors().peak_window_rms(), b.sensors().peak_window_rms());
        assert_eq!(a.sensors().overall_rms(), b.sensors().overall_rms());
        let friction = a.applied_friction();
        assert_eq!(
            a.lane_sum(friction).to_bits(),
            b.lane_sum(friction).to_bits()
        );
    }
}

#[test]
fn nominal_wob_change_moves_the_hook_load() {
    let mut m = model(&paper());
    let h0 = m.outputs().hook_load;
    m.set_nominal_wob(100e3);
    m.step();
    assert!((m.outputs().hook_load - (h0 - 40e3)).abs() < 1e-6);
}

#[test]
fn probes_read_the_acceleration_of_their_nodes() {
    let mut cfg = paper();
    cfg.operation.amplitude_kn = 20.0;
    cfg.operation.frequency_hz = 10.0;
    let mut m = model(&cfg);
    let nodes = m.set_probes(&[0.0, 1290.0, 4200.0]);
    assert_eq!(nodes, vec![0, 258, 840]);
    for _ in 0..500 {
        let before: Vec<f64> = nodes.iter().map(|&p| m.velocity()[p]).collect();
        m.step();
        for (r, v0) in m.probes().zip(before) {
            let expected = (m.velocity()[r.node] - v0) / m.dt();
            assert!((r.acceleration - expected).abs() <= 1e-12 * expected.abs().max(1e-12));
            assert_eq!(r.displacement, m.displacement()[r.node]);
        }
    }
    // The surface probe is the top node the outputs report.
    let top = m.probes().next().unwrap();
    assert_eq!(top.acceleration, m.outputs().surface_acceleration);
}

#[test]
fn displacement_excitation_moves_the_top_as_prescribed() {
    let mut cfg = paper();
    cfg.operation.excitation = surfvib_shared::config::Excitation::Displacement;
    cfg.operation.displacement_amplitude_m = 2e-3;
    cfg.operation.frequency_hz = 5.0;
    let mut m = model(&cfg);
    let rest = m.displacement()[0];
    for _ in 0..2000 {
        m.step();
        let e = m.exciter();
        let expected = rest + 2e-3 * e.phase.sin();
        assert!(
            (m.displacement()[0] - expected).abs() < 1e-12,
            "top at {} instead of {expected}",
            m.displacement()[0]
        );
    }
    // The hook supplies the force that takes: it swings about its static value.
    assert!(m.outputs().hook_load.is_finite());
}

#[test]
fn a_state_that_stops_being_finite_ends_an_offline_run_naming_the_node() {
    use surfvib_plant::offline::{run, RunOptions};
    let mut m = Model::new(&ModelSpec::from_config(&paper(), None).unwrap()).unwrap();
    assert!(m.state_is_finite());
    assert_eq!(m.divergence(), None);
    let (_, v) = m.state_mut();
    v[300] = f64::INFINITY;
    let opts = RunOptions {
        duration: 10.0,
        settle: 1.0,
        sample_interval: 0.0,
    };
    let r = run(&mut m, &opts, &mut |_| {});
    let d = r.diverged.expect("the run notices the state");
    // Checked every 100 steps: the run stops at the first check, and the
    // non-finite state has spread at most one node per step from node 300.
    assert_eq!(d.step, 100);
    assert!((200..=300).contains(&d.node), "{d:?}");
    assert!(d.to_string().contains(&format!("node {}", d.node)));
}
