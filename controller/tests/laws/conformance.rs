//! What every control law must do, written once and run for each law
//! (generic over [`ControlLaw`], one test module per law, the way
//! iceoryx2 instantiates its tests per service type).
//!
//! No plant here: a toy plant (RMS and WOB as smooth functions of the
//! setting, WOB delivered through an ideal or a sparse, delayed channel)
//! and hostile observations.

use surfvib_controller::law::{
    adaptive, fixed, scan, ActuatorLimits, Adaptive, ControlLaw, Delivered, Envelope, Fixed,
    Observation, Scan, Setpoint,
};

const PERIOD: f64 = 0.1;
const G: f64 = 9.80665;

/// Steady-state response of a string-like plant: RMS grows with amplitude
/// and frequency (0.67 g at 20 kN / 10 Hz), WOB grows and saturates.
fn toy_rms(sp: &Setpoint) -> f64 {
    let a = if sp.enable { sp.amplitude_n } else { 0.0 };
    0.67 * G * (a / 20e3) * (sp.frequency_hz / 10.0).powf(1.3)
}

fn toy_wob(sp: &Setpoint) -> f64 {
    let a = if sp.enable { sp.amplitude_n } else { 0.0 };
    60e3 + 150e3 * (1.0 - (-a * sp.frequency_hz.sqrt() / 40e3).exp())
}

/// A closed loop with the toy plant: the law's setpoint is applied within
/// the limits; the WOB arrives every `refresh_s`, `latency_s` old.
struct Toy {
    applied: Setpoint,
    limits: ActuatorLimits,
    refresh_s: f64,
    latency_s: f64,
    wob: Delivered,
    last_sample_t: f64,
    tick: u64,
    /// The envelope the plant publishes (None: an ideal force source).
    envelope: Option<Envelope>,
}

impl Toy {
    fn new(refresh_s: f64, latency_s: f64) -> Toy {
        Toy {
            applied: Setpoint {
                amplitude_n: 0.0,
                frequency_hz: 10.0,
                enable: false,
            },
            limits: ActuatorLimits::default(),
            refresh_s,
            latency_s,
            wob: Delivered::default(),
            last_sample_t: f64::NEG_INFINITY,
            tick: 0,
            envelope: None,
        }
    }

    fn observation(&mut self, watchdog: bool) -> Observation {
        let t = self.tick as f64 * PERIOD;
        if t - self.last_sample_t >= self.refresh_s - 1e-9 && t >= self.latency_s {
            self.last_sample_t = t;
            self.wob = Delivered {
                value: toy_wob(&self.applied),
                age_s: self.latency_s,
                valid: true,
            };
        } else if self.wob.valid {
            self.wob.age_s += PERIOD;
        }
        let rms = toy_rms(&self.applied);
        Observation {
            tick: self.tick * 100,
            time_s: t,
            hook_load_n: 1.0e6,
            surface_accel_m_s2: rms,
            surface_rms_m_s2: rms,
            wob: self.wob,
            downhole_rms: Delivered {
                value: 0.2 * rms,
                ..self.wob
            },
            applied_amplitude_n: self.applied.amplitude_n,
            applied_frequency_hz: self.applied.frequency_hz,
            watchdog_tripped: watchdog,
            rejected_commands: 0,
            envelope: self.envelope,
            last_command_seq: self.tick,
            sent_ns: 0,
        }
    }

    fn apply(&mut self, sp: Setpoint, watchdog: bool) {
        self.applied = if watchdog {
            Setpoint {
                amplitude_n: 0.0,
                enable: false,
                ..self.applied
            }
        } else {
            self.limits.slew(self.applied, sp, PERIOD)
        };
        self.tick += 1;
    }

    /// Runs `steps` control periods; `watchdog(step)` says when it is tripped.
    fn run(
        &mut self,
        law: &mut dyn ControlLaw,
        steps: u64,
        watchdog: impl Fn(u64) -> bool,
    ) -> Vec<(Observation, Setpoint)> {
        (0..steps)
            .map(|k| {
                let w = watchdog(k);
                let obs = self.observation(w);
                let sp = law.update(&obs);
                self.apply(sp, w);
                (obs, sp)
            })
            .collect()
    }
}

/// Deterministic pseudo-random numbers (xorshift64*), no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A number that is often hostile.
    fn hostile(&mut self, typical: f64) -> f64 {
        match self.next() % 10 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => -typical * self.unit(),
            4 => 1e300,
            5 => 0.0,
            6 => -0.0,
            _ => typical * 2.0 * self.unit(),
        }
    }

    fn delivered(&mut self, typical: f64) -> Delivered {
        Delivered {
            value: self.hostile(typical),
            age_s: self.hostile(30.0),
            valid: self.next() % 3 != 0,
        }
    }
}

/// Checks one output against the limits, and against the previous one
/// for the slew rates (`dt`: the time between them, when it is known).
fn assert_within(limits: &ActuatorLimits, prev: Option<Setpoint>, sp: Setpoint, dt: Option<f64>) {
    assert!(
        sp.amplitude_n.is_finite() && sp.frequency_hz.is_finite(),
        "{sp:?}"
    );
    assert!(
        (0.0..=limits.max_amplitude_n).contains(&sp.amplitude_n),
        "amplitude out of range: {sp:?}"
    );
    assert!(
        (limits.min_frequency_hz..=limits.max_frequency_hz).contains(&sp.frequency_hz),
        "frequency out of range: {sp:?}"
    );
    assert_eq!(
        sp.enable,
        sp.amplitude_n > 0.0,
        "enable iff amplitude > 0: {sp:?}"
    );
    let (Some(prev), Some(dt)) = (prev, dt) else {
        return;
    };
    let prev_a = if prev.enable { prev.amplitude_n } else { 0.0 };
    if sp.enable {
        let da = sp.amplitude_n - prev_a;
        assert!(
            da.abs() <= limits.amplitude_rate_n_per_s * dt + 1e-6,
            "amplitude slew {da} N in {dt} s: {prev:?} -> {sp:?}"
        );
        if prev_a > 0.0 {
            let df = sp.frequency_hz - prev.frequency_hz;
            assert!(
                df.abs() <= limits.frequency_rate_hz_per_s * dt + 1e-9,
                "frequency slew {df} Hz in {dt} s: {prev:?} -> {sp:?}"
            );
        }
    }
}

// ---- the properties, generic over the law ----

/// The same observations give the same setpoints, on a closed loop with
/// dense and with sparse, delayed WOB, and on hostile input.
fn deterministic<L: ControlLaw>(make: impl Fn() -> L) {
    for (refresh, latency) in [(PERIOD, 0.0), (30.5, 27.5)] {
        let mut a = make();
        let mut b = make();
        let trace_a = Toy::new(refresh, latency).run(&mut a, 3000, |k| (1000..1020).contains(&k));
        let trace_b = Toy::new(refresh, latency).run(&mut b, 3000, |k| (1000..1020).contains(&k));
        let sp = |t: &Vec<(Observation, Setpoint)>| t.iter().map(|x| x.1).collect::<Vec<_>>();
        assert_eq!(sp(&trace_a), sp(&trace_b));
        // Replay: the recorded observations through a fresh law.
        let mut c = make();
        for (obs, sp) in &trace_a {
            assert_eq!(c.update(obs), *sp, "replay diverged at t = {}", obs.time_s);
        }
    }
    let hostile = hostile_observations(7, 2000);
    let run = |obs: &[Observation]| {
        let mut law = make();
        obs.iter().map(|o| law.update(o)).collect::<Vec<_>>()
    };
    // Setpoints have no NaN (checked elsewhere), so == compares them fully.
    assert_eq!(run(&hostile), run(&hostile));
}

fn hostile_observations(seed: u64, n: usize) -> Vec<Observation> {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    (0..n)
        .map(|k| Observation {
            tick: rng.next(),
            time_s: if rng.next() % 4 == 0 {
                rng.hostile(100.0)
            } else {
                k as f64 * PERIOD
            },
            hook_load_n: rng.hostile(1e6),
            surface_accel_m_s2: rng.hostile(10.0),
            surface_rms_m_s2: rng.hostile(8.0),
            wob: rng.delivered(200e3),
            downhole_rms: rng.delivered(3.0),
            applied_amplitude_n: rng.hostile(30e3),
            applied_frequency_hz: rng.hostile(20.0),
            watchdog_tripped: rng.next() % 50 == 0,
            rejected_commands: rng.next() % 4,
            envelope: None,
            last_command_seq: rng.next(),
            sent_ns: rng.next(),
        })
        .collect()
}

/// NaN, infinities, negatives anywhere in the observations: the setpoints
/// stay finite and within the limits, and where time is well-formed the
/// slew rates hold.
fn garbage_in_limits_out<L: ControlLaw>(make: impl Fn() -> L) {
    let limits = ActuatorLimits::default();
    for seed in 1..=5 {
        let mut law = make();
        let mut prev: Option<(f64, Setpoint)> = None;
        for obs in hostile_observations(seed, 3000) {
            let sp = law.update(&obs);
            let dt = prev.and_then(|(t, _)| {
                let dt = obs.time_s - t;
                (obs.time_s.is_finite() && t.is_finite() && dt > 0.0 && dt <= PERIOD + 1e-9)
                    .then_some(dt)
            });
            assert_within(&limits, prev.map(|p| p.1), sp, dt);
            prev = Some((obs.time_s, sp));
        }
    }
    // Only the downhole values hostile, the rest a healthy loop.
    let mut law = make();
    let mut toy = Toy::new(PERIOD, 0.0);
    let mut rng = Rng(99);
    let mut prev = None;
    for _ in 0..3000 {
        let mut obs = toy.observation(false);
        obs.wob = rng.delivered(200e3);
        obs.downhole_rms = rng.delivered(3.0);
        let sp = law.update(&obs);
        assert_within(&limits, prev, sp, Some(PERIOD));
        toy.apply(sp, false);
        prev = Some(sp);
    }
}

/// On a healthy closed loop every output respects range and slew rates,
/// the law starts from standstill, and it ends up vibrating.
fn healthy_loop_within_limits<L: ControlLaw>(make: impl Fn() -> L) {
    let limits = ActuatorLimits::default();
    for (refresh, latency) in [(PERIOD, 0.0), (0.1, 0.05), (30.5, 27.5)] {
        let mut law = make();
        let trace = Toy::new(refresh, latency).run(&mut law, 6000, |_| false);
        let mut prev: Option<Setpoint> = Some(Setpoint::default());
        for (_, sp) in &trace {
            assert_within(&limits, prev, *sp, Some(PERIOD));
            prev = Some(*sp);
        }
        let last = trace.last().unwrap().1;
        assert!(
            last.enable && last.amplitude_n > 0.0,
            "{}: {last:?}",
            law.name()
        );
        // Toy RMS must stay out of grade 2 for the closed-loop laws.
        let worst = trace
            .iter()
            .map(|(o, _)| o.surface_rms_m_s2)
            .fold(0.0, f64::max);
        if law.name() != "fixed" {
            assert!(worst < G, "{}: toy RMS reached {} g", law.name(), worst / G);
        }
    }
}

/// While the watchdog holds the vibrator, a law commands nothing; after
/// it lets go the law starts again from 0 within the slew rate.
fn watchdog_trip_is_a_soft_restart<L: ControlLaw>(make: impl Fn() -> L) {
    let limits = ActuatorLimits::default();
    let mut law = make();
    let mut toy = Toy::new(PERIOD, 0.0);
    let trip = 1500..1600u64;
    let trace = toy.run(&mut law, 3000, |k| trip.contains(&k));
    let before = trace[trip.start as usize - 1].1;
    assert!(
        before.amplitude_n > 0.0,
        "{}: vibrating before the trip",
        law.name()
    );
    for k in trip.clone() {
        let sp = trace[k as usize].1;
        assert!(
            !sp.enable && sp.amplitude_n == 0.0,
            "{}: {sp:?} while tripped",
            law.name()
        );
    }
    let after = trace[trip.end as usize].1;
    assert!(
        after.amplitude_n <= limits.amplitude_rate_n_per_s * PERIOD + 1e-6,
        "{}: restart from 0, got {after:?}",
        law.name()
    );
    let end = trace.last().unwrap().1;
    assert!(end.amplitude_n > 0.0, "{}: vibrating again", law.name());
}

/// A plant that publishes an envelope whose flow allows Z v = 6.9 kN (and
/// whose stroke allows 4.3 kN per Hz): every setpoint stays within
/// `Envelope::max_amplitude_n` at its frequency, and the law still vibrates.
fn the_envelope_caps_the_amplitude<L: ControlLaw>(make: impl Fn() -> L) {
    let e = Envelope {
        stroke_m: 0.005,
        max_speed_m_s: 0.05,
        max_force_n: 60e3,
        max_power_w: 30e3,
        impedance_n_s_m: 138e3,
    };
    let mut toy = Toy::new(PERIOD, 0.0);
    toy.envelope = Some(e);
    let mut law = make();
    let trace = toy.run(&mut law, 3000, |_| false);
    let mut peak: f64 = 0.0;
    for (_, sp) in &trace {
        let cap = e.max_amplitude_n(sp.frequency_hz);
        assert!(cap <= 6.9e3 + 1e-6);
        assert!(
            sp.amplitude_n <= cap + 1e-6,
            "{}: {sp:?} above the envelope's {cap} N",
            law.name()
        );
        peak = peak.max(sp.amplitude_n);
    }
    assert!(peak > 1e3, "{}: still vibrates ({peak} N)", law.name());
}

/// Parameters with NaN and nonsense still give a law that only commands
/// what the default actuator can do.
fn broken_limits_are_sanitized<L: ControlLaw>(make: impl Fn(ActuatorLimits) -> L) {
    let broken = ActuatorLimits {
        max_amplitude_n: f64::NAN,
        min_frequency_hz: f64::INFINITY,
        max_frequency_hz: -3.0,
        amplitude_rate_n_per_s: f64::NAN,
        frequency_rate_hz_per_s: -1.0,
        envelope: None,
    };
    let mut law = make(broken);
    let trace = Toy::new(PERIOD, 0.0).run(&mut law, 1000, |_| false);
    let mut prev = Some(Setpoint::default());
    for (_, sp) in trace {
        assert_within(&ActuatorLimits::default(), prev, sp, Some(PERIOD));
        prev = Some(sp);
    }
}

macro_rules! conformance {
    ($name:ident, $make:expr, $with_limits:expr) => {
        mod $name {
            use super::*;

            #[test]
            fn deterministic() {
                super::deterministic($make);
            }

            #[test]
            fn garbage_in_limits_out() {
                super::garbage_in_limits_out($make);
            }

            #[test]
            fn healthy_loop_within_limits() {
                super::healthy_loop_within_limits($make);
            }

            #[test]
            fn watchdog_trip_is_a_soft_restart() {
                super::watchdog_trip_is_a_soft_restart($make);
            }

            #[test]
            fn the_envelope_caps_the_amplitude() {
                super::the_envelope_caps_the_amplitude($make);
            }

            #[test]
            fn broken_limits_are_sanitized() {
                super::broken_limits_are_sanitized($with_limits);
            }
        }
    };
}

conformance!(
    fixed_law,
    || Fixed::new(fixed::Params::default()),
    |limits| Fixed::new(fixed::Params {
        limits,
        ..fixed::Params::default()
    })
);
conformance!(scan_law, || Scan::new(scan::Params::default()), |limits| {
    Scan::new(scan::Params {
        limits,
        ..scan::Params::default()
    })
});
conformance!(
    adaptive_law,
    || Adaptive::new(adaptive::Params::default()),
    |limits| Adaptive::new(adaptive::Params {
        limits,
        ..adaptive::Params::default()
    })
);

#[test]
fn every_law_has_a_distinct_name() {
    let names = [
        Fixed::new(fixed::Params::default()).name(),
        Scan::new(scan::Params::default()).name(),
        Adaptive::new(adaptive::Params::default()).name(),
    ];
    assert_eq!(names, ["fixed", "scan", "adaptive"]);
}
