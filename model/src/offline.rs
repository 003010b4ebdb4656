//! Offline runs: step a [`Model`] as fast as it goes and gather what a user
//! asks of a simulation (decimated time series, statistics after a settle
//! time, the acceleration profile along the string). No I/O: the caller
//! writes files and measures wall time.

use crate::solver::Divergence;
use surfvib_shared::grade::Grade;
use surfvib_shared::units::{m_per_s2_to_g, STANDARD_GRAVITY};

use crate::timeline::Timeline;
use crate::vibrator::{VibratorSaturation, VibratorSpec};
use crate::{Model, Outputs, ProbeReading};

/// Near-bit sensors are taken as the nodes within this distance of the bit, m.
pub const NEAR_BIT_SPAN: f64 = 30.0;

/// What to run and what to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Simulated time to run, s.
    pub duration: f64,
    /// Statistics start after this time, s.
    pub settle: f64,
    /// Time-series sampling interval, s (0: no time series).
    pub sample_interval: f64,
}

/// Decimated time series at the surface and the bit, plus the model's
/// probed nodes (see `Model::set_probes`) at the same instants.
#[derive(Debug, Clone, Default)]
pub struct TimeSeries {
    pub samples: Vec<Outputs>,
    /// Probes per sample.
    pub probe_count: usize,
    /// `probe_count` readings per sample, sample after sample.
    pub probes: Vec<ProbeReading>,
}

impl TimeSeries {
    fn record(&mut self, model: &Model) {
        self.samples.push(model.outputs());
        self.probes.extend(model.probes());
    }

    /// The probe readings of sample `i`.
    pub fn probes_at(&self, i: usize) -> &[ProbeReading] {
        &self.probes[i * self.probe_count..(i + 1) * self.probe_count]
    }
}

/// Acceleration along the string after the settle time.
#[derive(Debug, Clone)]
pub struct Profile {
    /// Node MD, m.
    pub md: Vec<f64>,
    /// Largest running (windowed) RMS, m/s^2.
    pub rms_window_peak: Vec<f64>,
    /// RMS over the whole statistics period, m/s^2.
    pub rms_overall: Vec<f64>,
    /// Peak |a|, m/s^2.
    pub max_abs: Vec<f64>,
}

impl Profile {
    /// Grade of each node from its largest running RMS (the conservative reading).
    pub fn grades(&self) -> Vec<Grade> {
        self.rms_window_peak
            .iter()
            .map(|&a| Grade::from_rms_g(m_per_s2_to_g(a)))
            .collect()
    }

    /// Contiguous depth intervals of equal grade: (from MD, to MD, grade), the
    /// paper's Table 2 layout.
    pub fn grade_intervals(&self) -> Vec<(f64, f64, Grade)> {
        let grades = self.grades();
        let mut out: Vec<(f64, f64, Grade)> = Vec::new();
        for (i, &g) in grades.iter().enumerate() {
            let md = self.md[i];
            match out.last_mut() {
                Some(last) if last.2 == g => last.1 = md,
                Some(last) => {
                    // The boundary lies halfway between the two nodes.
                    let mid = 0.5 * (last.1 + md);
                    last.1 = mid;
                    out.push((mid, md, g));
                }
                None => out.push((md, md, g)),
            }
        }
        out
    }

    /// Largest running RMS anywhere along the string, g.
    pub fn rms_max_g(&self) -> f64 {
        m_per_s2_to_g(self.rms_window_peak.iter().copied().fold(0.0, f64::max))
    }

    /// Largest running RMS within [`NEAR_BIT_SPAN`] of the bit, g.
    pub fn rms_near_bit_g(&self) -> f64 {
        let bit_md = *self.md.last().unwrap_or(&0.0);
        let peak = self
            .md
            .iter()
            .zip(&self.rms_window_peak)
            .filter(|(&md, _)| md >= bit_md - NEAR_BIT_SPAN)
            .map(|(_, &a)| a)
            .fold(0.0, f64::max);
        peak / STANDARD_GRAVITY
    }
}

/// Statistics after the settle time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    pub wob_mean: f64,
    pub wob_std: f64,
    pub wob_min: f64,
    pub wob_max: f64,
    pub rop_mean: f64,
    pub hook_load_mean: f64,
    /// Mean total wall friction along the string, N (uphole positive).
    pub wall_friction_mean: f64,
    /// Mean power the vibrator puts into the string at the top, W:
    /// `-<(F_hook - F_hook_static) v_top>` (v positive downhole, the hook
    /// pulling uphole), so the static hook load lowering the string at the
    /// drilling speed is not counted. A travelling wave of force amplitude F
    /// carries F^2 / (2 Z).
    pub top_power_mean: f64,
    /// Fraction of the time the bit was off bottom.
    pub off_bottom_fraction: f64,
    /// Bit advance during the statistics period, m.
    pub drilled: f64,
    /// Steps counted.
    pub samples: u64,
    /// Simulated time counted (steps times the step), s.
    pub time: f64,
}

/// The result of an offline run.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub series: TimeSeries,
    pub stats: Stats,
    pub profile: Profile,
    pub steps: u64,
    /// Set when the state stopped being finite: the run ended there.
    pub diverged: Option<Divergence>,
    /// The vibrator's envelope and how it bound over the statistics period
    /// (times and peaks after the settle time); `None` for an ideal force
    /// source.
    pub vibrator: Option<(VibratorSpec, VibratorSaturation)>,
    /// Largest running RMS acceleration along the string over the whole
    /// run, the settle time included, m/s^2: what the plant's report calls
    /// its RMS max (the profile's peaks start at the settle time).
    pub rms_string_max: f64,
}

/// Steps between two checks that the state is finite (one pass over the
/// velocities; at every step it would cost a tenth of the step itself).
const FINITE_CHECK_STEPS: u64 = 100;

/// Running sums for [`Stats`] (Welford for the variance: a 1e7-step run at
/// ~1e5 N would lose digits with a plain sum of squares).
#[derive(Debug, Default)]
struct Accumulator {
    n: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    rop_sum: f64,
    hook_sum: f64,
    friction_sum: f64,
    power_sum: f64,
    off_bottom: u64,
    start_depth: f64,
    end_depth: f64,
}

impl Accumulator {
    /// One step's outputs, its total wall friction (N) and the vibrator's
    /// power into the string (W).
    fn add(&mut self, o: &Outputs, friction: f64, top_power: f64) {
        if self.n == 0 {
            self.min = o.wob;
            self.max = o.wob;
            self.start_depth = o.bit_depth;
        }
        self.n += 1;
        let d = o.wob - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (o.wob - self.mean);
        self.min = self.min.min(o.wob);
        self.max = self.max.max(o.wob);
        self.rop_sum += o.rop;
        self.hook_sum += o.hook_load;
        self.friction_sum += friction;
        self.power_sum += top_power;
        self.off_bottom += u64::from(o.off_bottom);
        self.end_depth = o.bit_depth;
    }

    fn stats(&self, dt: f64) -> Stats {
        let n = self.n.max(1) as f64;
        Stats {
            wob_mean: self.mean,
            wob_std: (self.m2 / n).sqrt(),
            wob_min: self.min,
            wob_max: self.max,
            rop_mean: self.rop_sum / n,
            hook_load_mean: self.hook_sum / n,
            wall_friction_mean: self.friction_sum / n,
            top_power_mean: self.power_sum / n,
            off_bottom_fraction: self.off_bottom as f64 / n,
            drilled: self.end_depth - self.start_depth,
            samples: self.n,
            time: self.n as f64 * dt,
        }
    }
}

/// Runs `model` for `opts.duration` s of simulated time. `progress` is called
/// with the simulated time about a hundred times per run.
pub fn run(model: &mut Model, opts: &RunOptions, progress: &mut dyn FnMut(f64)) -> RunResult {
    run_stepping(model, opts, |_| true, progress)
}

/// [`run`] with a scenario's timeline: at the start of each step its due
/// events are fired (a time trigger counts as reached within half a step,
/// so rounding in the model's clock cannot put an event one step late),
/// their physics applied, and the run stops before the step at which an
/// `end` event fires. The caller's own events (`E`) are left alone.
pub fn run_with_timeline<E>(
    model: &mut Model,
    opts: &RunOptions,
    timeline: &mut Timeline<E>,
    progress: &mut dyn FnMut(f64),
) -> RunResult {
    let early = 0.5 * model.dt();
    let before_step = |m: &mut Model| {
        let t = m.time();
        timeline.fire(m, t, early, |_, _| {});
        !timeline.ended()
    };
    run_stepping(model, opts, before_step, progress)
}

/// The loop of [`run`]; `before_step(model)` is called before each step and
/// ends the run when it returns false.
fn run_stepping(
    model: &mut Model,
    opts: &RunOptions,
    mut before_step: impl FnMut(&mut Model) -> bool,
    progress: &mut dyn FnMut(f64),
) -> RunResult {
    let dt = model.dt();
    let total_steps = (opts.duration / dt).round() as u64;
    let settle_steps = ((opts.settle / dt).round() as u64).min(total_steps);
    let sample_every = if opts.sample_interval > 0.0 {
        ((opts.sample_interval / dt).round() as u64).max(1)
    } else {
        u64::MAX
    };
    let progress_every = (total_steps / 100).max(1);
    let mut series = TimeSeries {
        probe_count: model.probes().count(),
        ..TimeSeries::default()
    };
    if sample_every != u64::MAX {
        let n = (total_steps / sample_every + 1) as usize;
        series.samples.reserve(n);
        series.probes.reserve(n * series.probe_count);
        series.record(model);
    }
    let mut acc = Accumulator::default();
    let start_step = model.steps();
    if settle_steps == 0 {
        model.arm_sensors();
        model.reset_vibrator_saturation();
    }
    let mut diverged = None;
    let mut rms_string_max = 0.0f64;
    let mut rms_seen = model.sensors().updates();
    for k in 1..=total_steps {
        if !before_step(model) {
            break;
        }
        model.step();
        // The running RMS changes only when a block closes.
        let s = model.sensors();
        if s.updates() != rms_seen {
            rms_seen = s.updates();
            rms_string_max = s
                .window_rms()
                .iter()
                .copied()
                .fold(rms_string_max, f64::max);
        }
        if k % FINITE_CHECK_STEPS == 0 && !model.state_is_finite() {
            diverged = model.divergence();
            break;
        }
        if k == settle_steps {
            model.arm_sensors();
            model.reset_vibrator_saturation();
        }
        if k > settle_steps {
            let o = model.outputs();
            let friction = model.lane_sum(model.applied_friction());
            let top_power = -(o.hook_load - model.hook_static()) * o.surface_velocity;
            acc.add(&o, friction, top_power);
        }
        if k % sample_every == 0 {
            series.record(model);
        }
        if k % progress_every == 0 {
            progress(model.time());
        }
    }
    let s = model.sensors();
    let profile = Profile {
        md: model.grid().md.clone(),
        rms_window_peak: s.peak_window_rms().to_vec(),
        rms_overall: s.overall_rms(),
        max_abs: s.peak_abs().to_vec(),
    };
    RunResult {
        series,
        stats: acc.stats(dt),
        profile,
        steps: model.steps() - start_step,
        diverged,
        vibrator: model.vibrator_spec().zip(model.vibrator_saturation()),
        rms_string_max,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timeline::{Effect, Physical};
    use crate::ModelSpec;
    use surfvib_shared::config::Config;
    use surfvib_shared::scenario::Trigger;

    fn paper() -> Model {
        Model::new(&ModelSpec::from_config(&Config::paper_default(), None).unwrap()).unwrap()
    }

    const OPTS: RunOptions = RunOptions {
        duration: 1.0,
        settle: 0.0,
        sample_interval: 0.0,
    };

    #[test]
    fn an_empty_timeline_changes_nothing() {
        let plain = run(&mut paper(), &OPTS, &mut |_| {});
        let mut none: Timeline<()> = Timeline::default();
        let timed = run_with_timeline(&mut paper(), &OPTS, &mut none, &mut |_| {});
        assert_eq!(plain.steps, timed.steps);
        assert_eq!(
            plain.stats.wob_mean.to_bits(),
            timed.stats.wob_mean.to_bits()
        );
        assert_eq!(plain.stats.wob_std.to_bits(), timed.stats.wob_std.to_bits());
    }

    #[test]
    fn the_run_stops_before_the_step_an_end_event_fires_and_a_new_wob_takes_hold() {
        let mut model = paper();
        let dt = model.dt();
        let before = model.nominal_wob();
        let mut timeline: Timeline<()> = Timeline::new(vec![
            (
                Trigger::Time(0.25),
                Effect::Physical(Physical::NominalWob {
                    wob: before + 20e3,
                    ramp_s: None,
                }),
            ),
            (Trigger::Time(0.5), Effect::Physical(Physical::End)),
        ]);
        let r = run_with_timeline(&mut model, &OPTS, &mut timeline, &mut |_| {});
        assert_eq!(r.steps, (0.5 / dt).round() as u64);
        assert_eq!(model.nominal_wob(), before + 20e3);
        assert_eq!(timeline.fired_so_far(), vec![0, 1]);
    }
}
