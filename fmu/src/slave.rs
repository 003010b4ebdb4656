//! One FMU instance in plain Rust: the FMI 3.0 co-simulation states, the
//! inputs held over a communication step, the outputs read from the model,
//! and the step itself. Every refusal is an [`FmuError`] whose message
//! names the variable, the value and what is allowed; [`crate::ffi`] turns
//! it into `fmi3Error` and a logged message.

use surfvib_model::{Model, ModelSpec};
use surfvib_shared::config::{Config, Excitation};
use surfvib_shared::grade::Grade;
use surfvib_shared::units::{kn_to_n, m_per_s_to_m_per_h, n_to_kn, STANDARD_GRAVITY};

use crate::variables::{by_vr, vr, Causality, Type};

/// A refusal: the FMI call fails with this message.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuError(pub String);

impl std::fmt::Display for FmuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

pub type FmuResult<T> = Result<T, FmuError>;

fn err<T>(msg: impl Into<String>) -> FmuResult<T> {
    Err(FmuError(msg.into()))
}

/// Where the instance is in FMI 3.0's co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Instantiated,
    Initialization,
    Step,
    Terminated,
}

/// The inputs as the importer set them (SI inside: N, Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Inputs {
    enable: bool,
    amplitude_n: f64,
    frequency_hz: f64,
    nominal_wob_n: f64,
}

/// What the config allows the inputs to be.
#[derive(Debug, Clone, Copy)]
struct Ranges {
    max_amplitude_kn: f64,
    min_frequency_hz: f64,
    max_frequency_hz: f64,
}

/// Relative tolerance for a communication step to count as a whole number
/// of solver steps (and for the importer's time to match ours).
pub const STEP_TOLERANCE: f64 = 1e-9;

/// Largest nominal WOB accepted, kN (as the config schema).
const MAX_NOMINAL_WOB_KN: f64 = 10_000.0;

/// One instance.
#[derive(Debug, Clone)]
pub struct Slave {
    spec: ModelSpec,
    /// Built when initialization ends, with the solver step then in force.
    model: Option<Model>,
    state: State,
    inputs: Inputs,
    /// What the model runs with now (it is told only of changes, so a run
    /// that keeps the config's setting is the config's run to the bit).
    applied: Inputs,
    ranges: Ranges,
    solver_step_s: f64,
    /// The default solver step (the config's `numerics.dt_s`, else the
    /// scheme's choice below the stability limit) and that limit.
    default_step_s: f64,
    stability_limit_s: f64,
    start_time_s: f64,
}

impl Slave {
    /// An instance of the well in `config_toml` (and its survey CSV).
    pub fn new(config_toml: &str, survey_csv: Option<&str>, origin: &str) -> FmuResult<Slave> {
        let config =
            Config::from_toml_str(config_toml, origin).map_err(|e| FmuError(e.to_string()))?;
        Slave::of_config(&config, survey_csv)
    }

    /// An instance of `config`.
    pub fn of_config(config: &Config, survey_csv: Option<&str>) -> FmuResult<Slave> {
        config.validate().map_err(|e| FmuError(e.to_string()))?;
        let op = &config.operation;
        if op.excitation != Excitation::Force {
            return err(
                "operation.excitation is \"displacement\": the FMU drives a force vibrator (amplitude in kN); use excitation = \"force\"",
            );
        }
        let survey = match (survey_csv, &config.well.survey) {
            (Some(csv), _) => Some(
                surfvib_model::trajectory::Trajectory::from_survey_csv(csv)
                    .map_err(|e| FmuError(format!("resources/{}: {e}", crate::SURVEY_FILE)))?,
            ),
            (None, Some(name)) => {
                return err(format!(
                    "the config names the survey {name:?}, but the FMU's resources hold no {}",
                    crate::SURVEY_FILE
                ))
            }
            (None, None) => None,
        };
        let spec = ModelSpec::from_config(config, survey).map_err(|e| FmuError(e.to_string()))?;
        let model = Model::new(&spec).map_err(|e| FmuError(e.to_string()))?;
        let inputs = Inputs {
            enable: spec.amplitude > 0.0,
            amplitude_n: spec.amplitude,
            frequency_hz: spec.frequency,
            nominal_wob_n: spec.nominal_wob,
        };
        let v = &config.vibrator;
        Ok(Slave {
            default_step_s: model.dt(),
            stability_limit_s: model.stability_limit(),
            solver_step_s: model.dt(),
            spec,
            model: None,
            state: State::Instantiated,
            inputs,
            applied: inputs,
            ranges: Ranges {
                max_amplitude_kn: v.max_amplitude_kn,
                min_frequency_hz: v.min_frequency_hz,
                max_frequency_hz: v.max_frequency_hz,
            },
            start_time_s: 0.0,
        })
    }

    pub fn state(&self) -> State {
        self.state
    }

    /// The start values for `modelDescription.xml`, by value reference.
    pub fn start_value(&self, r: u32) -> Option<String> {
        let i = &self.inputs;
        Some(match r {
            vr::ENABLE => i.enable.to_string(),
            vr::AMPLITUDE => shortest(n_to_kn(i.amplitude_n)),
            vr::FREQUENCY => shortest(i.frequency_hz),
            vr::NOMINAL_WOB => shortest(n_to_kn(i.nominal_wob_n)),
            vr::SOLVER_STEP => shortest(self.default_step_s),
            _ => return None,
        })
    }

    /// The range an input accepts (in the XML's units), for its `min` and
    /// `max` in `modelDescription.xml`.
    pub fn input_range(&self, r: u32) -> Option<(f64, f64)> {
        let g = &self.ranges;
        match r {
            vr::AMPLITUDE => Some((0.0, g.max_amplitude_kn)),
            vr::FREQUENCY => Some((g.min_frequency_hz, g.max_frequency_hz)),
            vr::NOMINAL_WOB => Some((0.0, MAX_NOMINAL_WOB_KN)),
            _ => None,
        }
    }

    /// The solver step the FMU uses by default, s.
    pub fn default_step_s(&self) -> f64 {
        self.default_step_s
    }

    /// `fmi3EnterInitializationMode`.
    pub fn enter_initialization(&mut self, start_time_s: f64) -> FmuResult<()> {
        self.expect(&[State::Instantiated], "fmi3EnterInitializationMode")?;
        if !start_time_s.is_finite() {
            return err(format!(
                "startTime {start_time_s} is not allowed: use a finite time"
            ));
        }
        self.start_time_s = start_time_s;
        self.state = State::Initialization;
        Ok(())
    }

    /// `fmi3ExitInitializationMode`: the model is built with the solver
    /// step in force, then told of the inputs that differ from the config.
    pub fn exit_initialization(&mut self) -> FmuResult<()> {
        self.expect(&[State::Initialization], "fmi3ExitInitializationMode")?;
        self.model = Some(self.build()?);
        self.apply_inputs();
        self.state = State::Step;
        Ok(())
    }

    fn build(&self) -> FmuResult<Model> {
        let mut spec = self.spec.clone();
        spec.dt = Some(self.solver_step_s);
        let mut model = Model::new(&spec).map_err(|e| FmuError(e.to_string()))?;
        model.arm_sensors();
        Ok(model)
    }

    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> FmuResult<()> {
        self.expect(&[State::Step], "fmi3Terminate")?;
        self.state = State::Terminated;
        Ok(())
    }

    /// `fmi3Reset`: back to just instantiated, with the config's inputs.
    pub fn reset(&mut self) {
        self.model = None;
        self.state = State::Instantiated;
        self.inputs = Inputs {
            enable: self.spec.amplitude > 0.0,
            amplitude_n: self.spec.amplitude,
            frequency_hz: self.spec.frequency,
            nominal_wob_n: self.spec.nominal_wob,
        };
        self.applied = self.inputs;
        self.solver_step_s = self.default_step_s;
        self.start_time_s = 0.0;
    }

    fn expect(&self, allowed: &[State], call: &str) -> FmuResult<()> {
        if allowed.contains(&self.state) {
            Ok(())
        } else {
            err(format!("{call} is not allowed in state {:?}", self.state))
        }
    }

    /// Simulated time, s: whole solver steps from the start time.
    pub fn time_s(&self) -> f64 {
        match &self.model {
            Some(m) => self.start_time_s + m.time(),
            None => self.start_time_s,
        }
    }

    fn variable(r: u32, ty: Type) -> FmuResult<&'static crate::variables::Variable> {
        match by_vr(r) {
            Some(v) if v.ty == ty => Ok(v),
            Some(v) => err(format!(
                "value reference {r} is {} of type {:?}, not {ty:?}",
                v.name, v.ty
            )),
            None => err(format!("value reference {r} is not a variable of this FMU")),
        }
    }

    /// A Float64 variable's value (outputs in the units the XML declares).
    pub fn get_float64(&self, r: u32) -> FmuResult<f64> {
        Slave::variable(r, Type::Float64)?;
        let i = &self.inputs;
        match r {
            vr::TIME => return Ok(self.time_s()),
            vr::AMPLITUDE => return Ok(n_to_kn(i.amplitude_n)),
            vr::FREQUENCY => return Ok(i.frequency_hz),
            vr::NOMINAL_WOB => return Ok(n_to_kn(i.nominal_wob_n)),
            vr::SOLVER_STEP => return Ok(self.solver_step_s),
            _ => {}
        }
        let Some(m) = &self.model else {
            // Before the model is built (instantiated or initializing):
            // the initial state is the one it will start from.
            return self.build()?.output(r);
        };
        m.output(r)
    }

    pub fn get_int32(&self, r: u32) -> FmuResult<i32> {
        Slave::variable(r, Type::Int32)?;
        let rms = self.get_float64(vr::RMS_MAX)?;
        Ok(i32::from(
            Grade::from_rms_g(rms / STANDARD_GRAVITY).number(),
        ))
    }

    pub fn get_boolean(&self, r: u32) -> FmuResult<bool> {
        Slave::variable(r, Type::Boolean)?;
        Ok(self.inputs.enable)
    }

    /// Sets an input (or, before initialization ends, the solver step);
    /// a value out of range or NaN is refused and changes nothing.
    pub fn set_float64(&mut self, r: u32, value: f64) -> FmuResult<()> {
        let v = Slave::variable(r, Type::Float64)?;
        // An input's value, checked against the range the XML declares.
        let checked = || -> FmuResult<f64> {
            let unit = v.unit.unwrap_or_default();
            let (lo, hi) = self
                .input_range(r)
                .expect("every Float64 input has a range");
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(value)
            } else {
                err(format!(
                    "{} = {value} {unit} is not allowed: use {lo} to {hi} {unit}",
                    v.name
                ))
            }
        };
        match (v.causality, r) {
            (Causality::Input, vr::AMPLITUDE) => self.inputs.amplitude_n = kn_to_n(checked()?),
            (Causality::Input, vr::FREQUENCY) => self.inputs.frequency_hz = checked()?,
            (Causality::Input, vr::NOMINAL_WOB) => self.inputs.nominal_wob_n = kn_to_n(checked()?),
            (Causality::Parameter, vr::SOLVER_STEP) => {
                self.expect(
                    &[State::Instantiated, State::Initialization],
                    "setting solver_step (a fixed parameter) after initialization",
                )?;
                let limit = self.stability_limit_s;
                if !(value.is_finite() && value > 0.0 && value <= limit) {
                    return err(format!(
                        "solver_step = {value} s is not allowed: use more than 0 and at most the stability limit {} s",
                        shortest(limit)
                    ));
                }
                self.solver_step_s = value;
            }
            _ => {
                return err(format!(
                    "{} is {} and cannot be set",
                    v.name,
                    v.causality.name()
                ))
            }
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, r: u32, value: bool) -> FmuResult<()> {
        Slave::variable(r, Type::Boolean)?;
        self.inputs.enable = value;
        Ok(())
    }

    /// Tells the model of the inputs that changed since it last heard.
    fn apply_inputs(&mut self) {
        let Some(m) = &mut self.model else { return };
        let (i, a) = (self.inputs, self.applied);
        let amplitude = |x: &Inputs| if x.enable { x.amplitude_n } else { 0.0 };
        if amplitude(&i) != amplitude(&a) || i.frequency_hz != a.frequency_hz {
            m.set_excitation(amplitude(&i), i.frequency_hz);
        }
        if i.nominal_wob_n != a.nominal_wob_n {
            m.set_nominal_wob(i.nominal_wob_n);
        }
        self.applied = i;
    }

    /// `fmi3DoStep` from `current_s` over `step_s`: a whole number of
    /// solver steps with the inputs held.
    pub fn do_step(&mut self, current_s: f64, step_s: f64) -> FmuResult<()> {
        self.expect(&[State::Step], "fmi3DoStep")?;
        let dt = self.solver_step_s;
        let now = self.time_s();
        if !(current_s.is_finite() && (current_s - now).abs() <= STEP_TOLERANCE * now.abs().max(dt))
        {
            return err(format!(
                "currentCommunicationPoint {current_s} s is not the FMU's time {now} s"
            ));
        }
        let n = step_s / dt;
        let whole = n.round();
        if !(step_s.is_finite() && whole >= 1.0 && (n - whole).abs() <= STEP_TOLERANCE * whole) {
            return err(format!(
                "communicationStepSize {step_s} s is not allowed: use a whole number (1 or more) of solver steps of {} s",
                shortest(dt)
            ));
        }
        self.apply_inputs();
        let m = self
            .model
            .as_mut()
            .expect("built when initialization ended");
        m.run_steps(whole as u64);
        if !m.state_is_finite() {
            let why = m
                .divergence()
                .map_or_else(|| "the state is not finite".to_string(), |d| d.to_string());
            self.state = State::Terminated;
            return err(format!("the model diverged: {why}"));
        }
        Ok(())
    }
}

/// Outputs of a built model, by value reference.
trait Output {
    fn output(&self, r: u32) -> FmuResult<f64>;
}

impl Output for Model {
    fn output(&self, r: u32) -> FmuResult<f64> {
        let o = self.outputs();
        let rms = self.sensors().window_rms();
        // The unit conversions `surfvib simulate` uses, so the same
        // values come out to the bit.
        Ok(match r {
            vr::HOOK_LOAD => n_to_kn(o.hook_load),
            vr::SURFACE_ACCELERATION => o.surface_acceleration,
            vr::SURFACE_RMS => rms.first().copied().unwrap_or(0.0),
            vr::WOB => n_to_kn(o.wob),
            vr::ROP => m_per_s_to_m_per_h(o.rop),
            vr::BIT_DEPTH => o.bit_depth,
            vr::RMS_MAX => rms.iter().copied().fold(0.0, f64::max),
            other => return err(format!("value reference {other} is not an output")),
        })
    }
}

/// The shortest text that reads back as `x`.
fn shortest(x: f64) -> String {
    format!("{x:?}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_shared::config::PAPER_TOML;

    /// The paper's well (no vibration by default) in step mode.
    fn stepping() -> Slave {
        let mut s = Slave::new(PAPER_TOML, None, "paper").unwrap();
        s.enter_initialization(0.0).unwrap();
        s.exit_initialization().unwrap();
        s
    }

    #[test]
    fn the_fmu_runs_the_configs_well_to_the_bit() {
        let mut s = stepping();
        let dt = s.default_step_s();
        let spec = ModelSpec::from_config(&Config::paper_default(), None).unwrap();
        let mut reference = Model::new(&spec).unwrap();
        for k in 1..=200u64 {
            s.do_step(s.time_s(), 2.0 * dt).unwrap();
            reference.run_steps(2);
            assert_eq!(
                s.get_float64(vr::WOB).unwrap().to_bits(),
                n_to_kn(reference.outputs().wob).to_bits(),
                "step {k}"
            );
        }
        assert_eq!(s.time_s(), reference.time());
    }

    #[test]
    fn a_step_that_is_not_whole_solver_steps_is_refused_and_changes_nothing() {
        let mut s = stepping();
        let dt = s.default_step_s();
        let before = s.get_float64(vr::WOB).unwrap();
        for h in [0.5 * dt, 1.5 * dt, 0.0, -dt, f64::NAN, f64::INFINITY] {
            let e = s.do_step(0.0, h).unwrap_err();
            assert!(e.0.contains("communicationStepSize"), "{e}");
        }
        assert_eq!(s.time_s(), 0.0);
        assert_eq!(s.get_float64(vr::WOB).unwrap(), before);
        // Within the tolerance of a whole number: accepted.
        s.do_step(0.0, 3.0 * dt * (1.0 + 1e-12)).unwrap();
        let e = s.do_step(0.5, dt).unwrap_err();
        assert!(e.0.contains("currentCommunicationPoint"), "{e}");
    }

    #[test]
    fn inputs_out_of_range_or_nan_are_refused_naming_the_variable() {
        let mut s = stepping();
        for (r, v, needle) in [
            (vr::AMPLITUDE, f64::NAN, "amplitude = NaN kN"),
            (vr::AMPLITUDE, -1.0, "use 0 to 50 kN"),
            (vr::AMPLITUDE, 51.0, "use 0 to 50 kN"),
            (vr::FREQUENCY, 0.1, "use 0.5 to 40 Hz"),
            (vr::NOMINAL_WOB, f64::INFINITY, "nominal_wob"),
            (vr::WOB, 1.0, "wob is output and cannot be set"),
            (vr::TIME, 1.0, "time is independent"),
            (vr::SOLVER_STEP, 1e-4, "after initialization"),
            (99, 1.0, "value reference 99"),
            (vr::GRADE, 1.0, "of type Int32"),
        ] {
            let e = s.set_float64(r, v).unwrap_err();
            assert!(e.0.contains(needle), "{e} (wanted {needle})");
        }
        assert_eq!(s.get_float64(vr::AMPLITUDE).unwrap(), 0.0);
        s.set_float64(vr::AMPLITUDE, 20.0).unwrap();
        assert_eq!(s.get_float64(vr::AMPLITUDE).unwrap(), 20.0);
        s.set_boolean(vr::ENABLE, false).unwrap();
        assert!(!s.get_boolean(vr::ENABLE).unwrap());
    }

    #[test]
    fn the_solver_step_is_a_parameter_below_the_stability_limit() {
        let mut s = Slave::new(PAPER_TOML, None, "paper").unwrap();
        let e = s.set_float64(vr::SOLVER_STEP, 1.0).unwrap_err();
        assert!(e.0.contains("stability limit"), "{e}");
        let half = s.default_step_s() / 2.0;
        s.set_float64(vr::SOLVER_STEP, half).unwrap();
        s.enter_initialization(0.0).unwrap();
        s.exit_initialization().unwrap();
        s.do_step(0.0, 2.0 * half).unwrap();
        assert_eq!(s.time_s(), 2.0 * half);
        assert!(s.get_int32(vr::GRADE).unwrap() >= 0);
    }

    #[test]
    fn vibration_raises_the_wob_and_disabling_stops_it() {
        let mut on = stepping();
        let mut off = stepping();
        on.set_boolean(vr::ENABLE, true).unwrap();
        on.set_float64(vr::AMPLITUDE, 20.0).unwrap();
        off.set_float64(vr::AMPLITUDE, 20.0).unwrap();
        off.set_boolean(vr::ENABLE, false).unwrap();
        for _ in 0..2000 {
            on.do_step(on.time_s(), 1e-3).unwrap();
            off.do_step(off.time_s(), 1e-3).unwrap();
        }
        assert!(on.get_float64(vr::SURFACE_RMS).unwrap() > 0.0);
        assert!(on.get_float64(vr::RMS_MAX).unwrap() > off.get_float64(vr::RMS_MAX).unwrap());
    }

    #[test]
    fn calls_out_of_order_are_refused() {
        let mut s = Slave::new(PAPER_TOML, None, "paper").unwrap();
        assert!(s.do_step(0.0, 1e-3).is_err());
        assert!(s.exit_initialization().is_err());
        assert!(s.terminate().is_err());
        s.enter_initialization(0.0).unwrap();
        assert!(s.enter_initialization(0.0).is_err());
        s.exit_initialization().unwrap();
        s.terminate().unwrap();
        assert!(s.do_step(0.0, 1e-3).is_err());
        s.reset();
        assert_eq!(s.state(), State::Instantiated);
    }

    #[test]
    fn a_displacement_config_or_a_missing_survey_is_refused() {
        let disp = PAPER_TOML.replace("excitation = \"force\"", "excitation = \"displacement\"");
        let e = Slave::new(&disp, None, "x").unwrap_err();
        assert!(e.0.contains("force vibrator"), "{e}");
        let mut surveyed = Config::paper_default();
        surveyed.well.survey = Some("s.csv".into());
        let e = Slave::of_config(&surveyed, None).unwrap_err();
        assert!(e.0.contains("no survey.csv"), "{e}");
    }
}
