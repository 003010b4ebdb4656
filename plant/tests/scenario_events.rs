//! Scenario events applied by the plant's per-tick logic (`PlantCore`),
//! on the paper's well.

use surfvib_plant::model::telemetry::{TelemetryChannel, TelemetryConfig};
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_plant::rt::actuator::{Actuator, DriveLimits};
use surfvib_plant::rt::core::{CommandOutcome, CoreSettings, PlantCore};
use surfvib_shared::config::{Config, PAPER_TOML};
use surfvib_shared::wire::{
    Command, GroundTruth, PlantSample, FLAG_FINAL, FLAG_WOB_VALID, PROTOCOL_VERSION,
};

/// A core on the paper's well with these `[[scenario.events]]` (TOML).
fn core_with(events: &str) -> PlantCore {
    let text = format!(
        "{PAPER_TOML}\n[scenario]\nname = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\n{events}"
    );
    let config = Config::from_toml_str(&text, "test.toml").unwrap();
    let spec = ModelSpec::from_config(&config, None).unwrap();
    let model = Model::new(&spec).unwrap();
    let telemetry = TelemetryChannel::new(TelemetryConfig::from_config(&config.telemetry)).unwrap();
    let actuator = Actuator::new(DriveLimits::default(), 10.0);
    let mut core = PlantCore::new(
        model,
        telemetry,
        actuator,
        CoreSettings {
            tick_ns: 1_000_000,
            watchdog_ns: 500_000_000,
            lockstep: true,
            settle_ticks: 0,
            sections: spec.kickoff_landing,
        },
    );
    core.set_scenario(&config.scenario.as_ref().unwrap().events)
        .unwrap();
    core
}

fn event(trigger: &str, kind: &str, keys: &str) -> String {
    format!("[[scenario.events]]\n{trigger}\nkind = \"{kind}\"\n{keys}\n")
}

/// Runs ticks `from..to`, returning every sample and ground truth.
fn run(core: &mut PlantCore, from: u64, to: u64) -> Vec<(PlantSample, GroundTruth)> {
    (from..to).map(|k| core.tick(k, false)).collect()
}

fn command(seq: u64, answers_tick: u64, amplitude_n: f64) -> Command {
    Command {
        protocol_version: PROTOCOL_VERSION,
        enable: 1,
        seq,
        answers_tick,
        amplitude_n,
        frequency_hz: 10.0,
        send_time_ns: seq,
        sample_send_time_ns: 0,
    }
}

#[test]
fn nominal_wob_resets_the_hook_load_at_its_tick() {
    let mut core = core_with(&event("at_s = 0.5", "nominal_wob", "nominal_wob_kn = 80.0"));
    let before = core.model().hook_static();
    let out = run(&mut core, 0, 500);
    assert!(out.iter().all(|(s, _)| s.hook_load_n == before));
    assert!(core.fired().is_empty());
    let (s, _) = core.tick(500, false);
    assert_eq!(core.fired(), &[0]);
    assert_eq!(core.model().hook_static(), before - 20e3);
    assert_eq!(s.hook_load_n, before - 20e3);
    core.tick(501, false);
    assert!(core.fired().is_empty(), "an event fires once");
}

#[test]
fn nominal_wob_with_ramp_s_slacks_off_linearly_in_time() {
    let mut core = core_with(&event(
        "at_s = 0.5",
        "nominal_wob",
        "nominal_wob_kn = 80.0\nramp_s = 2.0",
    ));
    let before = core.model().hook_static();
    run(&mut core, 0, 500);
    assert_eq!(core.model().hook_static(), before);
    // Tick 500 is t = 0.5 s: the ramp starts there, at its first value.
    core.tick(500, false);
    assert_eq!(core.fired(), &[0]);
    assert_eq!(core.model().nominal_wob(), 60e3);
    // Halfway (t = 1.5 s): 10 of the 20 kN.
    run(&mut core, 501, 1501);
    let half = core.model().nominal_wob();
    assert!((half - 70e3).abs() < 1e-6, "{half}");
    assert!((core.model().hook_static() - (before - 10e3)).abs() < 1e-6);
    // At t = 2.5 s it is there, and stays.
    run(&mut core, 1501, 3000);
    assert_eq!(core.model().nominal_wob(), 80e3);
    assert!((core.model().hook_static() - (before - 20e3)).abs() < 1e-6);
}

#[test]
fn a_friction_interval_changes_only_the_nodes_in_it() {
    let keys = "from_md_m = 3900.0\nto_md_m = 4200.0\nmu_static = 0.35\nmu_dynamic = 0.30";
    let mut with = core_with(&event("at_s = 0.0", "friction", keys));
    let mut without = core_with("");
    run(&mut with, 0, 11);
    run(&mut without, 0, 11);
    let md = with.model().grid().md.clone();
    for (p, &m) in md.iter().enumerate() {
        let want = if (3900.0..=4200.0).contains(&m) {
            (0.35, 0.30)
        } else {
            (0.30, 0.25)
        };
        assert_eq!(
            with.model().friction_coefficients(p),
            want,
            "node {p} at {m} m"
        );
    }
    // Ten ticks are twenty steps: a change travels at most twenty nodes.
    let h = md[1] - md[0];
    let (fa, fb) = (
        with.model().applied_friction(),
        without.model().applied_friction(),
    );
    let mut changed = 0;
    for (p, &m) in md.iter().enumerate() {
        if m < 3900.0 - 21.0 * h {
            assert_eq!(fa[p].to_bits(), fb[p].to_bits(), "node {p} at {m} m");
            assert_eq!(
                with.model().velocity()[p].to_bits(),
                without.model().velocity()[p].to_bits()
            );
        } else if m >= 3900.0 && fa[p] != fb[p] {
            changed += 1;
        }
    }
    assert!(changed > 10, "only {changed} nodes in the interval feel it");
}

#[test]
fn rop_law_changes_the_rate_of_penetration() {
    let keys = "rop_coefficient_m_per_s_per_kn = 2.5e-5\nwob_critical_kn = 25.0";
    let mut with = core_with(&event("at_s = 0.2", "rop_law", keys));
    let mut without = core_with("");
    let a = run(&mut with, 0, 200);
    let b = run(&mut without, 0, 200);
    assert_eq!(a.last().unwrap().1.rop_m_s, b.last().unwrap().1.rop_m_s);
    let bit = with.model().bit_law();
    assert_ne!(bit.rop_coefficient, 2.5e-5);
    with.tick(200, false);
    let bit = with.model().bit_law();
    assert_eq!(
        (bit.rop_coefficient, bit.wob_critical),
        (2.5e-5, 25e3),
        "both constants replaced"
    );
    assert_eq!(bit.wob_exponent, without.model().bit_law().wob_exponent);
    let (_, g) = with.tick(201, false);
    let (_, g0) = {
        without.tick(200, false);
        without.tick(201, false)
    };
    let expect = bit.rop(g.wob_n);
    assert_eq!(g.rop_m_s, expect);
    assert!(g.rop_m_s < g0.rop_m_s, "{} vs {}", g.rop_m_s, g0.rop_m_s);
}

#[test]
fn a_dropout_invalidates_telemetry_for_its_window() {
    // Ideal channel, stale after 1 s: invalid from 2 s on, back once it ends.
    let mut core = core_with(&event(
        "at_s = 1.0",
        "telemetry_dropout",
        "duration_s = 2.0",
    ));
    let out = run(&mut core, 0, 4000);
    let valid = |k: usize| out[k].0.flags & FLAG_WOB_VALID != 0;
    assert!(valid(999) && valid(1000) && valid(1999));
    assert!(!valid(2100) && !valid(2999));
    assert!(valid(3000) && valid(3999));
    assert!(core.telemetry().lost_count() == 0 || !core.telemetry().dropout());
}

#[test]
fn sensor_faults_bias_stick_and_add_seeded_noise() {
    let faults = [
        event(
            "at_s = 0.1",
            "sensor_fault",
            "sensor = \"wob\"\nfault = \"bias\"\nbias_kn = 5.0",
        ),
        event(
            "at_s = 0.1",
            "sensor_fault",
            "sensor = \"surface_accel\"\nfault = \"stuck\"\nstuck_at_g = 0.5\nduration_s = 0.1",
        ),
        event(
            "at_s = 0.1",
            "sensor_fault",
            "sensor = \"hook_load\"\nfault = \"stuck\"",
        ),
    ]
    .concat();
    let mut with = core_with(&faults);
    let mut without = core_with("");
    let a = run(&mut with, 0, 1600);
    let b = run(&mut without, 0, 1600);
    for k in 0..1600 {
        let ((sa, ga), (sb, gb)) = (a[k], b[k]);
        assert_eq!(ga, gb, "ground truth untouched at tick {k}");
        // The tool reads the bias; the channel's 1 s running mean takes it in.
        if k < 100 {
            assert_eq!(sa.wob_n, sb.wob_n, "tick {k}");
        } else if k >= 1200 {
            assert!((sa.wob_n - sb.wob_n - 5e3).abs() < 1.0, "tick {k}");
        }
        if (100..200).contains(&k) {
            assert_eq!(sa.surface_accel_m_s2, 0.5 * 9.80665);
        } else {
            assert_eq!(sa.surface_accel_m_s2, sb.surface_accel_m_s2, "tick {k}");
        }
        if k >= 100 {
            assert_eq!(
                sa.hook_load_n, a[99].0.hook_load_n,
                "stuck at its last reading"
            );
        }
    }
    // Surface RMS is computed from the faulty acceleration.
    assert!(a[199].0.surface_rms_m_s2 > 3.0 * b[199].0.surface_rms_m_s2);

    let noisy = |seed: u64| {
        let mut c = core_with(&event(
            "at_s = 0.0",
            "sensor_fault",
            &format!("sensor = \"hook_load\"\nfault = \"noise\"\nstd_kn = 2.0\nseed = {seed}"),
        ));
        run(&mut c, 0, 2000)
            .iter()
            .map(|(s, _)| s.hook_load_n)
            .collect::<Vec<_>>()
    };
    let clean: Vec<f64> = run(&mut core_with(""), 0, 2000)
        .iter()
        .map(|(s, _)| s.hook_load_n)
        .collect();
    let (n1, n1b, n2) = (noisy(1), noisy(1), noisy(2));
    assert_eq!(n1, n1b, "the same seed gives the same noise");
    assert_ne!(n1, n2, "another seed gives other noise");
    let e: Vec<f64> = n1.iter().zip(&clean).map(|(x, c)| x - c).collect();
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let std = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
    assert!(mean.abs() < 200.0, "mean {mean}");
    assert!((std - 2e3).abs() < 150.0, "std {std}");
}

#[test]
fn actuator_limits_clamp_the_target_and_reject_beyond() {
    let mut core = core_with(&event(
        "at_s = 0.5",
        "actuator_limits",
        "max_amplitude_kn = 30.0",
    ));
    core.tick(0, false);
    assert_eq!(core.command(&command(1, 0, 40e3)), CommandOutcome::Applied);
    run(&mut core, 1, 500);
    assert_eq!(core.actuator().target().0, 40e3);
    core.tick(500, false);
    assert_eq!(core.actuator().target().0, 30e3);
    assert_eq!(core.actuator().limits.max_amplitude, 30e3);
    assert_eq!(
        core.command(&command(2, 500, 40e3)),
        CommandOutcome::Rejected(surfvib_plant::rt::core::Refusal::AmplitudeOutOfRange)
    );
    assert_eq!(
        core.command(&command(3, 500, 30e3)),
        CommandOutcome::Applied
    );
}

#[test]
fn commands_are_lost_in_the_window_only() {
    let mut core = core_with(&event("at_s = 1.0", "command_loss", "duration_s = 0.3"));
    run(&mut core, 0, 1000);
    assert!(!core.commands_lost_now());
    assert_eq!(
        core.command(&command(1, 999, 10e3)),
        CommandOutcome::Applied
    );
    core.tick(1000, false);
    assert!(core.commands_lost_now());
    assert_eq!(core.command(&command(2, 1000, 10e3)), CommandOutcome::Lost);
    run(&mut core, 1001, 1300);
    assert_eq!(core.command(&command(3, 1299, 10e3)), CommandOutcome::Lost);
    core.tick(1300, false);
    assert!(!core.commands_lost_now());
    // Sent during the window (it answers a sample of the window), late.
    assert_eq!(core.command(&command(4, 1299, 10e3)), CommandOutcome::Lost);
    assert_eq!(
        core.command(&command(5, 1300, 10e3)),
        CommandOutcome::Applied
    );
    assert_eq!(core.stats().commands_lost, 3);
    assert_eq!(core.stats().commands_applied, 2);
}

#[test]
fn end_stops_the_run_at_its_tick() {
    let mut core = core_with(&event("at_s = 0.25", "end", ""));
    let out = run(&mut core, 0, 250);
    assert!(out.iter().all(|(s, _)| s.flags & FLAG_FINAL == 0));
    assert!(!core.ended());
    let (s, _) = core.tick(250, false);
    assert!(core.ended());
    assert_ne!(s.flags & FLAG_FINAL, 0);
}

#[test]
fn a_depth_trigger_fires_when_the_bit_gets_there() {
    let mut core = core_with(&event("at_bit_depth_m = 4200.0005", "end", ""));
    let mut k = 0;
    let mut depth_before = 0.0;
    while !core.ended() {
        let (s, g) = core.tick(k, false);
        if core.ended() {
            assert_ne!(s.flags & FLAG_FINAL, 0);
            assert!(depth_before >= 4200.0005, "{depth_before}");
        } else {
            depth_before = g.bit_depth_m;
            assert!(k < 20_000, "never got there");
        }
        k += 1;
    }
    assert!(k > 1);
}

#[test]
fn a_telemetry_event_swaps_the_channel_and_keeps_the_last_values() {
    // Ideal to wired with 2 s latency at 1 s: the new channel delivers from
    // 3 s on; until then the last ideal value stays valid for its 1 s stale
    // time, with its age growing.
    let mut core = core_with(&event(
        "at_s = 1.0",
        "telemetry",
        "mode = \"wired\"\nlatency_s = 2.0\nstale_after_s = 1.0",
    ));
    let out = run(&mut core, 0, 3500);
    assert_eq!(
        core.telemetry().config().mode,
        surfvib_shared::config::TelemetryMode::Wired
    );
    let (s999, s1500) = (out[999].0, out[1500].0);
    assert_eq!(s999.wob_age_s, 0.0);
    assert_ne!(s1500.flags & FLAG_WOB_VALID, 0);
    assert_eq!(s1500.wob_n, out[1000].0.wob_n, "the carried value");
    assert!((s1500.wob_age_s - 0.5).abs() < 2e-3, "{}", s1500.wob_age_s);
    assert_eq!(out[2500].0.flags & FLAG_WOB_VALID, 0, "stale by now");
    let s = out[3400].0;
    assert_ne!(s.flags & FLAG_WOB_VALID, 0, "the new channel delivers");
    assert!(s.wob_age_s >= 2.0 - 1e-9, "{}", s.wob_age_s);
}

#[global_allocator]
static GLOBAL: surfvib_testkit::Counting = surfvib_testkit::Counting;

#[test]
fn firing_events_allocates_nothing() {
    let events = [
        event("at_s = 0.05", "nominal_wob", "nominal_wob_kn = 70.0"),
        event(
            "at_s = 0.05",
            "friction",
            "from_md_m = 1000.0\nto_md_m = 2000.0\nmu_static = 0.2\nmu_dynamic = 0.15",
        ),
        event(
            "at_s = 0.06",
            "friction",
            "from_md_m = 1500.0\nto_md_m = 2500.0\nmu_static = 0.4\nmu_dynamic = 0.35",
        ),
        event("at_s = 0.07", "rop_law", "wob_exponent = 1.2"),
        event("at_s = 0.08", "telemetry", "mode = \"mud_pulse\""),
        event("at_s = 0.09", "telemetry_dropout", "duration_s = 0.05"),
        event(
            "at_s = 0.1",
            "sensor_fault",
            "sensor = \"surface_accel\"\nfault = \"noise\"\nstd_g = 0.1\nduration_s = 0.05",
        ),
        event("at_s = 0.11", "actuator_limits", "max_amplitude_kn = 30.0"),
        event("at_s = 0.12", "command_loss", "duration_s = 0.05"),
        event("at_s = 0.13", "telemetry", "mode = \"wired\""),
        event("at_s = 0.2", "end", ""),
    ]
    .concat();
    let mut core = core_with(&events);
    core.tick(0, false);
    let before = surfvib_testkit::allocations();
    let mut fired = 0;
    let mut k = 1;
    while !core.ended() {
        core.tick(k, false);
        fired += core.fired().len();
        core.command(&command(k, k, 10e3));
        k += 1;
    }
    assert_eq!(surfvib_testkit::allocations() - before, 0);
    assert_eq!((fired, k), (11, 201));
    assert_eq!(core.model().friction_coefficients(0), (0.30, 0.25));
    let md = core.model().grid().md.clone();
    let at = |m: f64| md.iter().position(|&x| x >= m).unwrap();
    assert_eq!(core.model().friction_coefficients(at(1200.0)), (0.2, 0.15));
    assert_eq!(core.model().friction_coefficients(at(2000.0)), (0.4, 0.35));
    assert_eq!(core.model().friction_coefficients(at(2600.0)), (0.30, 0.25));
}
