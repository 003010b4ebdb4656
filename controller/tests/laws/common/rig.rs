//! The hand-made closed loop the controller tests used before they ran on
//! the plant's lockstep loop: the model stepped in 1 ms ticks, its own
//! surface running RMS and near-bit reading, the telemetry channel, a law
//! called every 100 ms and applied at once, and a watchdog flag the test
//! sets. Kept for the two tests whose assertions fail on the real plant:
//! - `adaptive_rides_out_a_dropout_and_a_watchdog_trip` wants the vibrator
//!   at 0 from 170.2 s on a trip at 170 s; the plant's watchdog trips only
//!   after 500 ms without a command and then ramps down at the drive's
//!   amplitude rate (10 kN/s);
//! - `scan_ends_holding_the_best_safe_setting` wants more than 130 kN in
//!   the last 30 s; on the plant 30 kN at 5 Hz is unsafe and the scan
//!   holds 25 kN at 5 Hz: 127.7 kN (136.7 kN here).

use surfvib_controller::law::{self, ActuatorLimits, ControlLaw, Observation, Setpoint};
use surfvib_plant::model::telemetry::{self, Telemetry, TelemetryConfig};
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_shared::config::Config;
use surfvib_shared::grade::{self, Grade};
use surfvib_shared::units::{m_per_s2_to_g, STANDARD_GRAVITY};

use super::{Report, Row};

/// Plant tick, s.
pub const TICK_S: f64 = 1e-3;
/// Ticks per control period (0.1 s).
pub const CONTROL_TICKS: u64 = 100;
/// Window of the surface running RMS, s.
pub const SURFACE_WINDOW_S: f64 = 1.0;
/// The near-bit sensor covers the nodes this close to the bit, m.
pub const NEAR_BIT_M: f64 = 30.0;
/// Running RMS about the window mean over the last `n` samples, recomputed
/// from the buffer once per wrap so that no rounding drift builds up.
pub struct RunningRms {
    buf: Vec<f64>,
    pos: usize,
    filled: usize,
    sum: f64,
    sum_sq: f64,
}

impl RunningRms {
    pub fn new(n: usize) -> RunningRms {
        RunningRms {
            buf: vec![0.0; n.max(1)],
            pos: 0,
            filled: 0,
            sum: 0.0,
            sum_sq: 0.0,
        }
    }

    pub fn push(&mut self, x: f64) {
        let old = self.buf[self.pos];
        if self.filled == self.buf.len() {
            self.sum -= old;
            self.sum_sq -= old * old;
        } else {
            self.filled += 1;
        }
        self.buf[self.pos] = x;
        self.sum += x;
        self.sum_sq += x * x;
        self.pos = (self.pos + 1) % self.buf.len();
        if self.pos == 0 {
            self.sum = self.buf.iter().sum();
            self.sum_sq = self.buf.iter().map(|v| v * v).sum();
        }
    }

    pub fn value(&self) -> f64 {
        if self.filled == 0 {
            return 0.0;
        }
        let n = self.filled as f64;
        let mean = self.sum / n;
        (self.sum_sq / n - mean * mean).max(0.0).sqrt()
    }
}

/// The paper's well, a telemetry channel and a vibrator, stepped tick by tick.
pub struct Rig {
    pub model: Model,
    steps_per_tick: u64,
    pub telemetry: Telemetry,
    surface: RunningRms,
    near_bit_from: usize,
    pub limits: ActuatorLimits,
    pub applied: Setpoint,
    pub tick: u64,
    pub watchdog: bool,
}

impl Rig {
    /// The paper case (Dahl friction, 60 kN nominal WOB, no vibration).
    pub fn paper(tcfg: TelemetryConfig) -> Rig {
        Rig::new(&Config::paper_default(), tcfg)
    }

    pub fn new(cfg: &Config, tcfg: TelemetryConfig) -> Rig {
        let spec = ModelSpec::from_config(cfg, None).expect("spec");
        let model = Model::new(&spec).expect("model");
        let steps = TICK_S / model.dt();
        let steps_per_tick = steps.round() as u64;
        assert!(
            (steps - steps_per_tick as f64).abs() < 1e-9 && steps_per_tick > 0,
            "dt {} must divide the 1 ms tick",
            model.dt()
        );
        let md = &model.grid().md;
        let bit_md = md[md.len() - 1];
        let near_bit_from = md.iter().position(|&m| m >= bit_md - NEAR_BIT_M).unwrap();
        Rig {
            steps_per_tick,
            telemetry: Telemetry::new(tcfg).expect("telemetry"),
            surface: RunningRms::new((SURFACE_WINDOW_S / TICK_S).round() as usize),
            near_bit_from,
            limits: ActuatorLimits::default(),
            applied: Setpoint {
                amplitude_n: 0.0,
                frequency_hz: 10.0,
                enable: false,
            },
            tick: 0,
            watchdog: false,
            model,
        }
    }

    pub fn time(&self) -> f64 {
        self.tick as f64 * TICK_S
    }

    /// Largest running RMS along the string now, m/s^2.
    pub fn max_rms(&self) -> f64 {
        self.model
            .sensors()
            .window_rms()
            .iter()
            .fold(0.0, |a: f64, &b| a.max(b))
    }

    /// Near-bit running RMS now, m/s^2.
    pub fn near_bit_rms(&self) -> f64 {
        self.model.sensors().window_rms()[self.near_bit_from..]
            .iter()
            .fold(0.0, |a: f64, &b| a.max(b))
    }

    pub fn surface_rms(&self) -> f64 {
        self.surface.value()
    }

    /// Sets the vibrator directly (phase-continuous).
    pub fn set(&mut self, sp: Setpoint) {
        self.applied = self.limits.clamp(sp);
        let a = if self.applied.enable {
            self.applied.amplitude_n
        } else {
            0.0
        };
        self.model.set_excitation(a, self.applied.frequency_hz);
    }

    /// One tick: the solver steps, the surface RMS and the telemetry see it.
    pub fn step_tick(&mut self) {
        self.model.run_steps(self.steps_per_tick);
        self.tick += 1;
        let out = self.model.outputs();
        self.surface.push(out.surface_acceleration);
        let t = self.time();
        let rms = self.near_bit_rms();
        self.telemetry.tick(t, out.wob, rms);
    }

    pub fn observation(&self) -> Observation {
        let t = self.time();
        let out = self.model.outputs();
        let conv = |d: telemetry::Delivered| law::Delivered {
            value: d.value,
            age_s: d.age_s,
            valid: d.valid,
        };
        Observation {
            tick: self.tick,
            time_s: t,
            hook_load_n: out.hook_load,
            surface_accel_m_s2: out.surface_acceleration,
            surface_rms_m_s2: self.surface_rms(),
            wob: conv(self.telemetry.wob(t)),
            downhole_rms: conv(self.telemetry.downhole_rms(t)),
            applied_amplitude_n: self.applied.amplitude_n,
            applied_frequency_hz: self.applied.frequency_hz,
            watchdog_tripped: self.watchdog,
            rejected_commands: 0,
            envelope: None,
        }
    }

    /// Runs `law` for `duration_s` from where the rig is, calling it every
    /// control period (first at the start) and applying its setpoint within
    /// the actuator limits. `tail_s`: the span the mean WOB is taken over.
    pub fn run(&mut self, law: &mut dyn ControlLaw, duration_s: f64, tail_s: f64) -> Report {
        self.run_with(law, duration_s, tail_s, |_, _| {})
    }

    /// Like [`Rig::run`], with `events(rig, t)` called before each control
    /// step (t: seconds since the run started) to stage dropouts, watchdog
    /// trips and the like. While `watchdog` is set the vibrator is held off
    /// whatever the law says, as the plant's watchdog would.
    pub fn run_with(
        &mut self,
        law: &mut dyn ControlLaw,
        duration_s: f64,
        tail_s: f64,
        mut events: impl FnMut(&mut Rig, f64),
    ) -> Report {
        let start = self.tick;
        let ticks = (duration_s / TICK_S).round() as u64;
        let tail_from = start + ticks - (tail_s / TICK_S).round() as u64;
        let mut grade_ticks = [0u64; grade::COUNT];
        let mut max_rms: f64 = 0.0;
        let mut tail_sum = 0.0;
        let mut tail_n = 0u64;
        let mut rows = Vec::with_capacity((ticks / CONTROL_TICKS) as usize + 1);
        let mut period_wob = 0.0;
        let mut period_n = 0u64;
        let mut setpoint = Setpoint::default();
        for k in 0..ticks {
            if k % CONTROL_TICKS == 0 {
                events(self, k as f64 * TICK_S);
                let obs = self.observation();
                setpoint = law.update(&obs);
                let dt = CONTROL_TICKS as f64 * TICK_S;
                let next = if self.watchdog {
                    Setpoint {
                        amplitude_n: 0.0,
                        enable: false,
                        ..self.applied
                    }
                } else {
                    self.limits.slew(self.applied, setpoint, dt)
                };
                self.set(next);
                if k > 0 {
                    rows.push(Row {
                        t: self.time(),
                        setpoint,
                        applied: self.applied,
                        surface_rms_g: m_per_s2_to_g(self.surface_rms()),
                        max_rms_g: m_per_s2_to_g(self.max_rms()),
                        wob_n: period_wob / period_n.max(1) as f64,
                        delivered_wob: obs.wob,
                    });
                }
                period_wob = 0.0;
                period_n = 0;
            }
            self.step_tick();
            let wob = self.model.outputs().wob;
            period_wob += wob;
            period_n += 1;
            if self.tick > tail_from {
                tail_sum += wob;
                tail_n += 1;
            }
            let m = self.max_rms();
            max_rms = max_rms.max(m);
            grade_ticks[Grade::from_rms_g(m / STANDARD_GRAVITY).index()] += 1;
        }
        let total = grade_ticks.iter().sum::<u64>().max(1) as f64;
        Report {
            law: law.name(),
            mode: format!("{:?}", self.telemetry.config().mode),
            duration_s,
            tail_mean_wob_n: tail_sum / tail_n.max(1) as f64,
            tail_s,
            grade_fraction: grade_ticks.map(|n| n as f64 / total),
            max_rms_g: m_per_s2_to_g(max_rms),
            final_setpoint: setpoint,
            final_applied: self.applied,
            rows,
        }
    }
}
