//! Bad commands never reach the model: `PlantCore::command` with arbitrary
//! f64 bit patterns (NaN with any payload, infinities, subnormals, negative
//! zero, values just past the limits) is rejected and counted by reason,
//! the last good setting stays, and what the exciter applies stays finite
//! and inside the actuator's limits.

use proptest::prelude::*;
use surfvib_plant::model::telemetry::{TelemetryChannel, TelemetryConfig};
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_plant::rt::actuator::{Actuator, DriveLimits};
use surfvib_plant::rt::core::{CommandOutcome, CoreSettings, PlantCore, Refusal, Rejections};
use surfvib_shared::config::{Config, PAPER_TOML};
use surfvib_shared::wire::{Command, PROTOCOL_VERSION};

fn core() -> PlantCore {
    let config = Config::from_toml_str(PAPER_TOML, "paper.toml").unwrap();
    let spec = ModelSpec::from_config(&config, None).unwrap();
    PlantCore::new(
        Model::new(&spec).unwrap(),
        TelemetryChannel::new(TelemetryConfig::from_config(&config.telemetry)).unwrap(),
        Actuator::new(DriveLimits::default(), 10.0),
        CoreSettings {
            tick_ns: 1_000_000,
            watchdog_ns: 500_000_000,
            lockstep: true,
            settle_ticks: 0,
            sections: spec.kickoff_landing,
        },
    )
}

/// The next f64 above / below a positive finite `x` (`f64::next_up` needs
/// Rust 1.86; the workspace supports 1.85).
fn next_up(x: f64) -> f64 {
    f64::from_bits(x.to_bits() + 1)
}

fn next_down(x: f64) -> f64 {
    f64::from_bits(x.to_bits() - 1)
}

/// Any f64: raw bit patterns (every NaN payload, signalling ones too),
/// proptest's special classes, and values on and just past the limits.
fn any_f64() -> impl Strategy<Value = f64> {
    let l = DriveLimits::default();
    prop_oneof![
        any::<u64>().prop_map(f64::from_bits),
        prop::num::f64::ANY,
        (0u64..(1 << 52)).prop_map(f64::from_bits), // positive subnormals and zero
        -1e5..1e5f64,
        Just(l.max_amplitude),
        Just(next_up(l.max_amplitude)),
        Just(l.min_frequency),
        Just(next_down(l.min_frequency)),
        Just(next_up(l.max_frequency)),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
    ]
}

#[derive(Debug, Clone, Copy)]
struct Cmd {
    enable: u32,
    amplitude: f64,
    frequency: f64,
}

fn any_cmd() -> impl Strategy<Value = Cmd> {
    (
        prop_oneof![Just(0u32), Just(1u32), any::<u32>()],
        any_f64(),
        any_f64(),
    )
        .prop_map(|(enable, amplitude, frequency)| Cmd {
            enable,
            amplitude,
            frequency,
        })
}

/// What the actuator must say, from the limits alone.
fn expected(c: Cmd, l: &DriveLimits) -> Option<&'static str> {
    if c.enable > 1 {
        Some("bad_enable")
    } else if !c.amplitude.is_finite() || !c.frequency.is_finite() {
        Some("not_finite")
    } else if c.amplitude < 0.0 || c.amplitude > l.max_amplitude {
        Some("amplitude")
    } else if c.enable != 0 && (c.frequency < l.min_frequency || c.frequency > l.max_frequency) {
        Some("frequency")
    } else {
        None
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn bad_commands_are_refused_counted_and_never_reach_the_model(
        cmds in prop::collection::vec(any_cmd(), 1..40)
    ) {
        let mut core = core();
        let limits = DriveLimits::default();
        let mut want = Rejections::default();
        let mut applied = 0u64;
        let mut target = core.actuator().target();
        for (i, c) in cmds.iter().enumerate() {
            let k = i as u64;
            let (sample, _) = core.tick(k, false);
            let outcome = core.command(&Command {
                protocol_version: PROTOCOL_VERSION,
                enable: c.enable,
                seq: k + 1,
                answers_tick: k,
                amplitude_n: c.amplitude,
                frequency_hz: c.frequency,
                send_time_ns: k + 1,
                sample_send_time_ns: 0,
            });
            match expected(*c, &limits) {
                None => {
                    prop_assert_eq!(outcome, CommandOutcome::Applied, "{:?}", c);
                    applied += 1;
                    let f = if c.enable != 0 { c.frequency } else { target.1 };
                    target = (if c.enable != 0 { c.amplitude } else { 0.0 }, f);
                }
                Some(why) => {
                    prop_assert!(matches!(outcome, CommandOutcome::Rejected(_)), "{:?}", c);
                    match why {
                        "not_finite" => want.not_finite += 1,
                        "amplitude" => want.amplitude_out_of_range += 1,
                        "bad_enable" => want.bad_enable += 1,
                        _ => want.frequency_out_of_range += 1,
                    }
                }
            }
            // A refused command leaves the target as the last good one set it.
            prop_assert_eq!(core.actuator().target(), target);
            // What the exciter applies (and publishes) stays physical.
            for (a, f) in [core.actuator().applied(), (sample.applied_amplitude_n, sample.applied_frequency_hz)] {
                prop_assert!(a.is_finite() && (0.0..=limits.max_amplitude).contains(&a), "amplitude {}", a);
                prop_assert!(f.is_finite() && (limits.min_frequency..=limits.max_frequency).contains(&f), "frequency {}", f);
            }
            prop_assert!(sample.hook_load_n.is_finite() && sample.surface_accel_m_s2.is_finite());
        }
        let stats = *core.stats();
        prop_assert_eq!(stats.rejections, want);
        prop_assert_eq!(stats.commands_applied, applied);
        prop_assert_eq!(
            stats.commands_rejected,
            want.not_finite + want.amplitude_out_of_range + want.frequency_out_of_range
                + want.bad_enable
        );
        // The published count is the same one.
        let (last, _) = core.tick(cmds.len() as u64, true);
        prop_assert_eq!(last.rejected_commands, stats.commands_rejected);
    }
}

#[test]
fn each_reason_is_counted_on_its_own() {
    let mut core = core();
    let mut seq = 0;
    let mut send = |core: &mut PlantCore, enable, amplitude_n, frequency_hz| {
        seq += 1;
        core.tick(seq - 1, false);
        core.command(&Command {
            protocol_version: PROTOCOL_VERSION,
            enable,
            seq,
            answers_tick: seq - 1,
            amplitude_n,
            frequency_hz,
            send_time_ns: seq,
            sample_send_time_ns: 0,
        })
    };
    assert_eq!(send(&mut core, 1, 20e3, 10.0), CommandOutcome::Applied);
    // NaN with a payload and the sign bit set, still NaN.
    let nan = f64::from_bits(0xfff0_0000_dead_beef);
    assert!(nan.is_nan());
    assert_eq!(
        send(&mut core, 1, nan, 10.0),
        CommandOutcome::Rejected(Refusal::NotFinite)
    );
    assert_eq!(
        send(&mut core, 0, 0.0, f64::NEG_INFINITY),
        CommandOutcome::Rejected(Refusal::NotFinite)
    );
    assert_eq!(
        send(&mut core, 1, -1e-310, 10.0),
        CommandOutcome::Rejected(Refusal::AmplitudeOutOfRange)
    );
    assert_eq!(
        send(&mut core, 1, 50e3 + 1e-9, 10.0),
        CommandOutcome::Rejected(Refusal::AmplitudeOutOfRange)
    );
    assert_eq!(
        send(&mut core, 1, 20e3, 0.499),
        CommandOutcome::Rejected(Refusal::FrequencyOutOfRange)
    );
    // Disabled: the frequency is not used, so it need only be finite; the
    // amplitude is still checked (a disabled command is no licence for 60 kN).
    assert_eq!(send(&mut core, 0, 0.0, 1e9), CommandOutcome::Applied);
    assert_eq!(
        send(&mut core, 0, 60e3, 10.0),
        CommandOutcome::Rejected(Refusal::AmplitudeOutOfRange)
    );
    assert_eq!(
        core.stats().rejections,
        Rejections {
            not_finite: 2,
            amplitude_out_of_range: 3,
            frequency_out_of_range: 1,
            ..Rejections::default()
        }
    );
    assert_eq!(core.stats().commands_rejected, 6);
    assert_eq!(core.actuator().target(), (0.0, 10.0));
}

/// A command for `core` answering `tick` with `seq`, enabled at 20 kN, 10 Hz.
fn cmd(seq: u64, answers_tick: u64, enable: u32) -> Command {
    Command {
        protocol_version: PROTOCOL_VERSION,
        enable,
        seq,
        answers_tick,
        amplitude_n: 20e3,
        frequency_hz: 10.0,
        send_time_ns: 0,
        sample_send_time_ns: 0,
    }
}

#[test]
fn enable_must_be_0_or_1() {
    let mut core = core();
    core.tick(0, false);
    for (seq, enable) in [(1, 2), (2, 0xFFFF_FFFF), (3, 1 << 31)] {
        assert_eq!(
            core.command(&cmd(seq, 0, enable)),
            CommandOutcome::Rejected(Refusal::BadEnable)
        );
    }
    assert_eq!(core.stats().rejections.bad_enable, 3);
    assert_eq!(core.actuator().target().0, 0.0, "nothing was switched on");
    assert_eq!(core.command(&cmd(4, 0, 1)), CommandOutcome::Applied);
}

#[test]
fn a_command_answering_a_future_tick_is_refused() {
    let mut core = core();
    core.tick(0, false);
    core.tick(1, false);
    assert_eq!(
        core.command(&cmd(1, 2, 1)),
        CommandOutcome::Rejected(Refusal::FutureTick)
    );
    assert_eq!(
        core.command(&cmd(2, u64::MAX, 1)),
        CommandOutcome::Rejected(Refusal::FutureTick)
    );
    assert_eq!(core.stats().rejections.future_tick, 2);
    assert_eq!(core.command(&cmd(3, 1, 1)), CommandOutcome::Applied);
}

#[test]
fn one_command_with_the_largest_seq_does_not_make_later_ones_stale() {
    let mut core = core();
    core.tick(0, false);
    assert_eq!(core.command(&cmd(u64::MAX, 0, 1)), CommandOutcome::Applied);
    // The same sample answered again with a lower seq: a repeat, stale.
    assert_eq!(core.command(&cmd(5, 0, 0)), CommandOutcome::Stale);
    // A newer sample answered (a controller that restarted or recovered):
    // applied, whatever its seq.
    for k in 1..=3 {
        core.tick(k, false);
        assert_eq!(
            core.command(&cmd(k, k, 1)),
            CommandOutcome::Applied,
            "tick {k}"
        );
    }
    assert_eq!(core.stats().commands_stale, 1);
}

#[test]
fn a_lower_seq_for_the_same_sample_is_stale_a_higher_one_applies() {
    let mut core = core();
    core.tick(0, false);
    assert_eq!(core.command(&cmd(7, 0, 1)), CommandOutcome::Applied);
    assert_eq!(core.command(&cmd(6, 0, 0)), CommandOutcome::Stale);
    assert_eq!(core.command(&cmd(7, 0, 0)), CommandOutcome::Stale);
    assert_eq!(core.command(&cmd(8, 0, 0)), CommandOutcome::Applied);
}

#[test]
fn gaps_in_seq_are_counted_as_overwritten_commands() {
    let mut core = core();
    core.tick(0, false);
    assert_eq!(core.command(&cmd(1, 0, 1)), CommandOutcome::Applied);
    assert_eq!(core.command(&cmd(5, 0, 1)), CommandOutcome::Applied);
    assert_eq!(core.stats().commands_overwritten, 3);
    // A restart (seq from 1 again) and a jump no buffer could lose are not.
    core.tick(1, false);
    assert_eq!(core.command(&cmd(1, 1, 1)), CommandOutcome::Applied);
    core.tick(2, false);
    assert_eq!(core.command(&cmd(u64::MAX, 2, 1)), CommandOutcome::Applied);
    assert_eq!(core.stats().commands_overwritten, 3);
}
