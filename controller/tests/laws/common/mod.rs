//! The closed loop in-process: the paper's plant (a [`PlantCore`] built by
//! [`PlantSetup`], 1 ms ticks, the test's telemetry channel) and a control
//! law behind the controller's [`Runner`], every 100 ms, in the lockstep
//! loop of [`surfvib_plant::rt::lockstep`] (the schedule of `surfvib run
//! --lockstep`). Ground truth (the largest running RMS anywhere along the
//! string, the true WOB) comes from the plant every tick.
//!
//! This is the loop the plant and controller processes run over iceoryx2,
//! minus the processes: deterministic and fast enough for tests.

#![allow(dead_code)] // each test file uses part of it

use std::sync::{Arc, Mutex};

use surfvib_controller::law::{self, ControlLaw, Observation, Setpoint};
use surfvib_controller::runner::Runner;
use surfvib_plant::model::telemetry::{TelemetryChannel, TelemetryConfig};
use surfvib_plant::rt::lockstep::{Controller, Lockstep};
use surfvib_plant::setup::{Loaded, PlantOptions, PlantSetup};
use surfvib_shared::config::Config;
use surfvib_shared::grade;
use surfvib_shared::scenario::Event;
use surfvib_shared::units::m_per_s2_to_g;
use surfvib_shared::wire::{Command, GroundTruth, PlantSample, FLAG_WOB_VALID};

/// Plant tick, ms.
pub const TICK_MS: f64 = 1.0;
/// Control period, ms.
pub const CONTROL_PERIOD_MS: f64 = 100.0;
/// WOB with no vibration on the paper case, N.
pub const BASELINE_WOB_N: f64 = 60e3;
/// The best safe fixed setting on the paper case under the default
/// (elastoplastic) wall friction: 50 kN at 4 Hz, mean WOB 173.7 kN over a
/// 60 s lockstep run (`surfvib bench control --scenarios
/// configs/scenarios/01-paper-baseline.toml --laws fixed --amplitudes 45,50
/// --frequencies 3,4,5`), N.
pub const PAPER_ORACLE_WOB_N: f64 = 173.7e3;
/// What the adaptive law must deliver in the last 30 s of a closed-loop
/// run on the paper case: 95% of [`PAPER_ORACLE_WOB_N`] (the bar of
/// `surfvib bench control`), N.
pub const ADAPTIVE_MIN_WOB_N: f64 = 0.95 * PAPER_ORACLE_WOB_N;

/// One control period of a run, at its boundary sample.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub t: f64,
    /// The law's latest setpoint (this boundary's, unless it was not asked).
    pub setpoint: Setpoint,
    /// What the plant's vibrator applied in the boundary tick.
    pub applied: Setpoint,
    pub surface_rms_g: f64,
    pub max_rms_g: f64,
    /// True WOB, mean over the control period, N.
    pub wob_n: f64,
    /// The WOB the telemetry delivered in the boundary sample.
    pub delivered_wob: law::Delivered,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct Report {
    pub law: &'static str,
    pub mode: String,
    pub duration_s: f64,
    /// Mean true WOB over the last `tail_s` seconds, N.
    pub tail_mean_wob_n: f64,
    pub tail_s: f64,
    /// Fraction of ticks at each grade (ground truth: the largest running
    /// RMS along the string).
    pub grade_fraction: [f64; grade::COUNT],
    /// Largest running RMS anywhere along the string during the run, g.
    pub max_rms_g: f64,
    pub final_setpoint: Setpoint,
    pub final_applied: Setpoint,
    /// Times the plant's command watchdog tripped.
    pub watchdog_trips: u64,
    pub rows: Vec<Row>,
}

impl Report {
    pub fn worst_grade(&self) -> u8 {
        self.grade_fraction
            .iter()
            .rposition(|&f| f > 0.0)
            .unwrap_or(0) as u8
    }

    pub fn time_at_or_above(&self, grade: usize) -> f64 {
        self.grade_fraction[grade..].iter().sum()
    }

    pub fn summary(&self) -> String {
        let g: Vec<String> = self
            .grade_fraction
            .iter()
            .enumerate()
            .filter(|(_, &f)| f > 0.0)
            .map(|(i, f)| format!("g{i} {:.1}%", 100.0 * f))
            .collect();
        format!(
            "{:<8} {:<9} {:>5.0} s: mean WOB last {:.0} s {:6.1} kN; max RMS {:.2} g; time {}; final {:.1} kN @ {:.2} Hz",
            self.law,
            self.mode,
            self.duration_s,
            self.tail_s,
            self.tail_mean_wob_n / 1e3,
            self.max_rms_g,
            g.join(", "),
            self.final_applied.amplitude_n / 1e3,
            self.final_applied.frequency_hz,
        )
    }
}

/// The law, shared between the runner (which owns a boxed law) and the
/// test (which reads the law's state after the run), with its last setpoint.
struct Shared<L>(Arc<Mutex<(L, Setpoint)>>);

impl<L: ControlLaw> ControlLaw for Shared<L> {
    fn name(&self) -> &'static str {
        self.0.lock().unwrap().0.name()
    }

    fn update(&mut self, obs: &Observation) -> Setpoint {
        let mut g = self.0.lock().unwrap();
        g.1 = g.0.update(obs);
        g.1
    }
}

/// An applied setting as a setpoint (on while it vibrates).
pub fn setting(amplitude_n: f64, frequency_hz: f64) -> Setpoint {
    Setpoint {
        amplitude_n,
        frequency_hz,
        enable: amplitude_n > 0.0,
    }
}

/// The runner as the loop's controller, gathering what the report needs.
struct Gather<L> {
    runner: Runner,
    law: Arc<Mutex<(L, Setpoint)>>,
    control_ticks: u64,
    tail_from: u64,
    tail_sum: f64,
    tail_n: u64,
    period_wob: f64,
    period_n: u64,
    rows: Vec<Row>,
}

impl<L: ControlLaw> Controller for Gather<L> {
    fn on_tick(&mut self, s: &PlantSample, truth: &GroundTruth) {
        if s.tick > 0 {
            self.period_wob += truth.wob_n;
            self.period_n += 1;
        }
        if s.tick > self.tail_from {
            self.tail_sum += truth.wob_n;
            self.tail_n += 1;
        }
        if s.tick > 0 && s.tick % self.control_ticks == 0 {
            self.rows.push(Row {
                t: s.sim_time_s,
                setpoint: self.law.lock().unwrap().1,
                applied: setting(s.applied_amplitude_n, s.applied_frequency_hz),
                surface_rms_g: m_per_s2_to_g(s.surface_rms_m_s2),
                max_rms_g: m_per_s2_to_g(truth.rms_max_m_s2),
                wob_n: self.period_wob / self.period_n.max(1) as f64,
                delivered_wob: law::Delivered {
                    value: s.wob_n,
                    age_s: s.wob_age_s,
                    valid: s.flags & FLAG_WOB_VALID != 0,
                },
            });
            (self.period_wob, self.period_n) = (0.0, 0);
        }
    }

    fn answer(&mut self, s: &PlantSample) -> Result<Option<Command>, String> {
        let step = self.runner.on_sample(s, 0).map_err(|e| e.to_string())?;
        if let Some(row) = self.rows.last_mut().filter(|r| r.t == s.sim_time_s) {
            row.setpoint = self.law.lock().unwrap().1;
        }
        Ok(step.command)
    }
}

/// The paper's plant with a telemetry channel, ready to run a law.
pub struct Rig {
    loaded: Loaded,
    tcfg: TelemetryConfig,
    events: Vec<Event>,
}

impl Rig {
    /// The paper case (60 kN nominal WOB, no vibration).
    pub fn paper(tcfg: TelemetryConfig) -> Rig {
        Rig::new(Config::paper_default(), tcfg)
    }

    pub fn new(config: Config, tcfg: TelemetryConfig) -> Rig {
        Rig {
            loaded: Loaded {
                config,
                origin: "controller tests".into(),
                survey: None,
                survey_csv: None,
            },
            tcfg,
            events: Vec::new(),
        }
    }

    /// With a scenario timeline: the plant's events (dropouts, faults, ...)
    /// and the launcher's (`controller_hang`, `controller_kill`), as a
    /// scenario file's `[[scenario.events]]` would give them.
    pub fn with_events(mut self, events: Vec<Event>) -> Rig {
        self.events = events;
        self
    }

    /// Runs `law` for `duration_s` in lockstep with the plant, the law
    /// answering every control period from the first sample on.
    /// `tail_s`: the span the mean WOB is taken over. Gives the law back.
    pub fn run<L: ControlLaw + 'static>(
        &self,
        law: L,
        duration_s: f64,
        tail_s: f64,
    ) -> (Report, L) {
        let options = PlantOptions {
            duration: duration_s,
            tick_ms: TICK_MS,
            control_period_ms: CONTROL_PERIOD_MS,
            lockstep: true,
            ..PlantOptions::default()
        };
        let mut setup = PlantSetup::new(&self.loaded, &options).expect("plant setup");
        setup.telemetry = TelemetryChannel::new(self.tcfg).expect("telemetry");
        setup.events.extend(self.events.iter().cloned());
        let (ticks, control_ticks) = (setup.settings.ticks, setup.settings.control_ticks);
        let name = law.name();
        let shared = Arc::new(Mutex::new((law, Setpoint::default())));
        let mut g = Gather {
            runner: Runner::new(Box::new(Shared(shared.clone())), CONTROL_PERIOD_MS * 1e-3),
            law: shared,
            control_ticks,
            tail_from: ticks - (tail_s / (TICK_MS * 1e-3)).round() as u64,
            tail_sum: 0.0,
            tail_n: 0,
            period_wob: 0.0,
            period_n: 0,
            rows: Vec::new(),
        };
        let mut lockstep = Lockstep::new(setup).expect("plant core");
        lockstep.run(&mut g).expect("closed loop");
        let core = lockstep.core();
        let stats = core.stats();
        let total: f64 = stats.time_in_grade_s.iter().sum();
        let (amplitude, frequency) = core.actuator().applied();
        let Gather {
            runner, law, rows, ..
        } = g;
        drop(runner);
        let (law, final_setpoint) = Arc::try_unwrap(law)
            .ok()
            .expect("the runner is gone")
            .into_inner()
            .unwrap();
        let report = Report {
            law: name,
            mode: format!("{:?}", core.telemetry().config().mode),
            duration_s,
            tail_mean_wob_n: g.tail_sum / g.tail_n.max(1) as f64,
            tail_s,
            grade_fraction: stats
                .time_in_grade_s
                .map(|s| if total > 0.0 { s / total } else { 0.0 }),
            max_rms_g: m_per_s2_to_g(stats.rms_max_m_s2),
            final_setpoint,
            final_applied: setting(amplitude, frequency),
            watchdog_trips: core.watchdog().trips,
            rows,
        };
        (report, law)
    }
}
