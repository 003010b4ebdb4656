//! The laws against the paper case in-process: the plant (its core, as
//! `surfvib-plant` builds it) in 1 ms ticks, the telemetry channel, a law
//! every 100 ms in lockstep, ground truth (the largest running RMS anywhere
//! along the string) graded every tick.
//!
//! Run in release mode (`cargo test --release -p surfvib-controller --test
//! laws closed_loop`); a run simulates 60-600 s at a few hundred times real
//! time. Each test prints its summary (`-- --nocapture`).

use crate::common::*;
use surfvib_controller::law::scan::Verdict;
use surfvib_controller::law::{adaptive, fixed, scan, Adaptive, Fixed, Scan};
use surfvib_plant::model::telemetry::TelemetryConfig;
use surfvib_plant::rt::actuator::DriveLimits;
use surfvib_shared::scenario::{Action, Event, Trigger};

/// The controller hang of the watchdog test, s of sim time.
const HANG_FROM_S: f64 = 170.0;
const HANG_TO_S: f64 = 178.0;

/// The bar for the closed-loop laws: never grade 3 anywhere along the
/// string, under 1% of the time at grade 2, and far more WOB than sliding
/// without vibration.
fn assert_safe_and_better(r: &Report, min_wob_n: f64) {
    assert!(
        r.worst_grade() < 3,
        "reached grade {}: {}",
        r.worst_grade(),
        r.summary()
    );
    assert!(r.time_at_or_above(2) < 0.01, "{}", r.summary());
    assert!(r.tail_mean_wob_n > BASELINE_WOB_N, "{}", r.summary());
    assert!(r.tail_mean_wob_n > min_wob_n, "{}", r.summary());
}

fn adaptive_run(tcfg: TelemetryConfig, duration_s: f64) -> (Report, Adaptive) {
    let (r, law) =
        Rig::paper(tcfg).run(Adaptive::new(adaptive::Params::default()), duration_s, 30.0);
    println!("{}", r.summary());
    (r, law)
}

/// Frequencies the law settled on (changes of the applied frequency).
fn frequency_moves(r: &Report) -> usize {
    r.rows
        .windows(2)
        .filter(|w| w[0].applied.frequency_hz == w[1].applied.frequency_hz)
        .map(|w| w[0].applied.frequency_hz)
        .collect::<Vec<_>>()
        .windows(2)
        .filter(|w| w[0] != w[1])
        .count()
}

#[test]
fn adaptive_ideal_telemetry() {
    let (r, _) = adaptive_run(TelemetryConfig::ideal(), 120.0);
    assert_safe_and_better(&r, ADAPTIVE_MIN_WOB_N);
    assert!(
        frequency_moves(&r) >= 2,
        "the search moved: {}",
        r.summary()
    );
}

#[test]
fn adaptive_wired_telemetry() {
    let (r, _) = adaptive_run(TelemetryConfig::wired(), 120.0);
    assert_safe_and_better(&r, ADAPTIVE_MIN_WOB_N);
    assert!(
        frequency_moves(&r) >= 2,
        "the search moved: {}",
        r.summary()
    );
}

#[test]
fn adaptive_mud_pulse_telemetry() {
    let (r, law) = adaptive_run(TelemetryConfig::mud_pulse(), 120.0);
    assert_safe_and_better(&r, ADAPTIVE_MIN_WOB_N);
    // The first evaluation needs a WOB sample measured after the governor
    // settled; with 30.5 s frames and 27.5 s of age it arrives after ~60 s.
    // It is made at the initial frequency (the drive slews there from its
    // idle frequency first).
    let f0 = adaptive::Params::default().initial_frequency_hz;
    let (score, f) = law.last_score().expect("one evaluation in 120 s");
    assert!(score > ADAPTIVE_MIN_WOB_N && f == f0, "{score} N at {f} Hz");
    let reached = r
        .rows
        .iter()
        .position(|row| row.applied.frequency_hz == f0)
        .expect("the drive reaches the initial frequency");
    let first_move = r.rows[reached..]
        .iter()
        .find(|row| row.applied.frequency_hz != f0)
        .unwrap();
    assert!(
        first_move.t > 60.0,
        "no move before fresh data: {}",
        first_move.t
    );
}

#[test]
fn adaptive_mud_pulse_keeps_climbing_over_ten_minutes() {
    let (r, law) = adaptive_run(TelemetryConfig::mud_pulse(), 600.0);
    assert_safe_and_better(&r, ADAPTIVE_MIN_WOB_N);
    assert!(frequency_moves(&r) >= 4, "{}", r.summary());
    println!("  last score {:?}", law.last_score());
}

#[test]
fn adaptive_rides_out_a_dropout_and_a_watchdog_trip() {
    // Mud pulse off from 40 to 160 s (longer than stale_after, 91.5 s),
    // then the controller hung from 170 to 178 s: the plant's watchdog
    // trips 500 ms after the last command and ramps the vibrator down at
    // the drive's amplitude rate.
    let events = vec![
        Event {
            trigger: Trigger::Time(40.0),
            action: Action::TelemetryDropout { duration_s: 120.0 },
        },
        Event {
            trigger: Trigger::Time(HANG_FROM_S),
            action: Action::ControllerHang {
                duration_s: HANG_TO_S - HANG_FROM_S,
            },
        },
    ];
    let law = Adaptive::new(adaptive::Params::default());
    let (r, _) = Rig::paper(TelemetryConfig::mud_pulse())
        .with_events(events)
        .run(law, 300.0, 30.0);
    println!("{}", r.summary());
    assert!(
        r.rows
            .iter()
            .any(|row| (135.0..160.0).contains(&row.t) && !row.delivered_wob.valid),
        "the WOB went invalid during the dropout"
    );
    assert_safe_and_better(&r, ADAPTIVE_MIN_WOB_N);
    // No frequency decision without fresh data: constant from 75 s (the
    // last frame that got through was measured before 40 s) to the end of
    // the dropout.
    let during: Vec<f64> = r
        .rows
        .iter()
        .filter(|row| (75.0..160.0).contains(&row.t))
        .map(|row| row.applied.frequency_hz)
        .collect();
    assert!(
        during.windows(2).all(|w| w[0] == w[1]),
        "frequency moved during the dropout"
    );
    // The hang trips the watchdog once; from then the drive only winds
    // down, at its amplitude rate, and is at rest well before the
    // controller is back (0.5 s to trip, ~5 s from ~50 kN at 10 kN/s).
    assert_eq!(r.watchdog_trips, 1, "{}", r.summary());
    let rows = |from: f64, to: f64| r.rows.iter().filter(move |row| (from..to).contains(&row.t));
    let before = rows(HANG_FROM_S - 0.1, HANG_FROM_S).next().unwrap().applied;
    assert!(rows(HANG_FROM_S, HANG_TO_S)
        .collect::<Vec<_>>()
        .windows(2)
        .all(|w| w[1].applied.amplitude_n <= w[0].applied.amplitude_n));
    let rate = DriveLimits::default().amplitude_rate;
    let at_rest = HANG_FROM_S + 0.5 + before.amplitude_n / rate + 0.2;
    assert!(
        at_rest < HANG_TO_S - 1.0,
        "the hang is long enough to see the rest"
    );
    for row in rows(at_rest, HANG_TO_S) {
        assert_eq!(row.applied, setting(0.0, before.frequency_hz), "{row:?}");
    }
    // Then a soft restart: no faster than the law's rise rate.
    let rise = adaptive::Params::default().rise_rate_n_per_s;
    for row in rows(HANG_TO_S, HANG_TO_S + 5.0) {
        assert!(
            row.applied.amplitude_n <= rise * (row.t - HANG_TO_S) + 1e-6,
            "{row:?}"
        );
    }
}

#[test]
fn adaptive_started_at_20_hz_stays_safe() {
    let law = Adaptive::new(adaptive::Params {
        initial_frequency_hz: 20.0,
        ..adaptive::Params::default()
    });
    let (r, _) = Rig::paper(TelemetryConfig::wired()).run(law, 90.0, 30.0);
    println!("{}", r.summary());
    // Safe, and better than sliding, but it stays near 20 Hz: there the
    // lateral's stick-slip spikes the near-bit RMS (0.9-1.0 g) while the
    // surface reads 0.3-0.7 g, so the governor is never steady in its band
    // and the frequency search never starts (measured on the plant: 94.8 kN,
    // 10.8 kN at 20 Hz after 90 s). Under Dahl friction it came down to 170 kN.
    assert_safe_and_better(&r, 85e3);
}

#[test]
fn adaptive_closed_loop_is_deterministic() {
    let run = || {
        let law = Adaptive::new(adaptive::Params::default());
        Rig::paper(TelemetryConfig::mud_pulse())
            .run(law, 70.0, 10.0)
            .0
            .rows
            .iter()
            .map(|row| (row.setpoint, row.applied, row.wob_n.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn fixed_20kn_10hz_reproduces_the_paper_case() {
    let law = Fixed::new(fixed::Params::default());
    let (r, _) = Rig::paper(TelemetryConfig::ideal()).run(law, 60.0, 30.0);
    println!("{}", r.summary());
    // `surfvib simulate --amplitude 20 --frequency 10 --duration 60 --settle
    // 30` gives 118.1 kN.
    assert!((r.tail_mean_wob_n - 118.1e3).abs() < 2e3, "{}", r.summary());
    assert_eq!(
        (r.final_applied.amplitude_n, r.final_applied.frequency_hz),
        (20e3, 10.0)
    );
    assert!(r.worst_grade() <= 1, "{}", r.summary());
}

#[test]
fn scan_ends_holding_the_best_safe_setting() {
    let (r, law) =
        Rig::paper(TelemetryConfig::ideal()).run(Scan::new(scan::Params::default()), 450.0, 30.0);
    println!("{}", r.summary());
    for c in law.grid() {
        println!(
            "  {:4.0} kN {:4.0} Hz {:?}",
            c.amplitude_n / 1e3,
            c.frequency_hz,
            c.verdict
        );
    }
    let held = law.held().expect("scan over").expect("a safe setting");
    let last_change = r
        .rows
        .windows(2)
        .rev()
        .find(|w| w[0].applied != w[1].applied)
        .map_or(0.0, |w| w[1].t);
    println!("  holding {held:?} since {last_change:.1} s");
    let best = law
        .grid()
        .iter()
        .filter_map(|c| match c.verdict {
            Verdict::Safe { mean_wob_n } => Some(mean_wob_n),
            _ => None,
        })
        .fold(f64::MIN, f64::max);
    assert_eq!(held.verdict, Verdict::Safe { mean_wob_n: best });
    assert_eq!(
        (r.final_applied.amplitude_n, r.final_applied.frequency_hz),
        (held.amplitude_n, held.frequency_hz)
    );
    // Every setting was tried or skipped for a weaker unsafe one.
    assert!(law.grid().iter().all(|c| c.verdict != Verdict::Untested));
    // Held safely: ground truth below grade 2 over the last 30 s.
    let tail = r.rows.iter().filter(|row| row.t > 420.0);
    assert!(tail.clone().all(|row| row.max_rms_g < 1.0));
    assert!(r.worst_grade() < 3, "{}", r.summary());
    // And it delivers what it scored: on the plant its best on this grid
    // is 25 kN at 5 Hz (127.4 kN scored, 127.7 kN in the last 30 s; 30 kN
    // is unsafe there at every frequency tried).
    let Verdict::Safe { mean_wob_n: scored } = held.verdict else {
        unreachable!()
    };
    assert!(
        (r.tail_mean_wob_n - scored).abs() < 0.02 * scored,
        "scored {scored} N: {}",
        r.summary()
    );
    assert!(r.tail_mean_wob_n > 2.0 * BASELINE_WOB_N, "{}", r.summary());
}

#[test]
fn scan_dwells_for_two_mud_pulse_refreshes() {
    let law = Scan::new(scan::Params {
        amplitudes_n: vec![10e3, 20e3],
        frequencies_hz: vec![10.0, 15.0],
        ..scan::Params::default()
    });
    let (r, law) = Rig::paper(TelemetryConfig::mud_pulse()).run(law, 480.0, 30.0);
    println!("{}", r.summary());
    for c in law.grid() {
        println!(
            "  {:4.0} kN {:4.0} Hz {:?}",
            c.amplitude_n / 1e3,
            c.frequency_hz,
            c.verdict
        );
    }
    let held = law.held().expect("scan over").expect("a safe setting");
    // Time spent at each visited setting: at least two frames (61 s).
    let frame = TelemetryConfig::mud_pulse().refresh_interval_s();
    for c in law
        .grid()
        .iter()
        .filter(|c| matches!(c.verdict, Verdict::Safe { .. }))
    {
        // The first stretch of control periods at the setting (the held
        // one stays on afterwards).
        let at = |row: &&Row| {
            row.applied.amplitude_n == c.amplitude_n && row.applied.frequency_hz == c.frequency_hz
        };
        let from = r.rows.iter().position(|row| at(&row)).unwrap();
        let stretch: Vec<&Row> = r.rows[from..].iter().take_while(at).collect();
        let dwell = stretch.last().unwrap().t - stretch[0].t;
        let held_here = (held.amplitude_n, held.frequency_hz) == (c.amplitude_n, c.frequency_hz);
        let dwell = if held_here {
            // Scored before the hold began: the dwell ended when the last
            // setting was first reached.
            dwell.min(
                r.rows
                    .iter()
                    .find(|row| row.t > stretch[0].t && !at(row))
                    .map_or(dwell, |row| row.t - stretch[0].t),
            )
        } else {
            dwell
        };
        println!(
            "  dwell at {} kN {} Hz: {dwell:.1} s",
            c.amplitude_n / 1e3,
            c.frequency_hz
        );
        assert!(dwell >= 2.0 * frame, "{dwell} s at {c:?}");
    }
    assert!(
        r.worst_grade() < 3 && r.time_at_or_above(2) < 0.01,
        "{}",
        r.summary()
    );
    assert_eq!(r.final_applied.amplitude_n, held.amplitude_n);
}
