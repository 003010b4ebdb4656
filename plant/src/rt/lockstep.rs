//! A plant and its controller in one thread, tick by tick, on the schedule
//! a `surfvib run --lockstep` keeps between the two processes:
//!
//! - the plant publishes a sample every tick; at each control boundary
//!   (every `period / tick` ticks) the controller answers that sample and
//!   the plant waits for the answer, which it applies at the start of the
//!   next tick (the command arrives after the boundary tick);
//! - the plant is a [`PlantCore`] from a [`PlantSetup`], as `surfvib-plant`
//!   builds it; the controller is anything that answers samples
//!   ([`Controller`]; this crate cannot see the controller crate's runner).
//!
//! With no controller events this gives the same samples, commands and
//! statistics as the two processes, to the bit. The launcher's controller
//! events (`controller_kill`, `controller_hang`) are modelled on simulated
//! time: a killed controller answers nothing from the first boundary at or
//! after the trigger (a restarted one starts afresh), a hung one answers
//! nothing until the hang ends. The launcher acts when its monitor sees
//! the trigger, a few control periods later in a real run, so those two
//! scenarios are close to, not identical with, a process run.
//!
//! The loop keeps the core's per-stage times ([`Lockstep::stages`]), with
//! the controller's time at each boundary (its events and answer) as the `wait` stage (what the
//! process plant waits for), and each tick's core compute time
//! ([`Lockstep::compute`]).

use surfvib_shared::scenario::{ControllerAction, ControllerEvents};
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::clock::now_ns;
use super::core::PlantCore;
use super::metrics::Latency;
use super::stages::{Stage, StageHistograms};
use crate::setup::{PlantSetup, SetupError};

/// What answers the plant's samples.
pub trait Controller {
    /// Every tick's sample and ground truth, before any answer to it.
    fn on_tick(&mut self, _sample: &PlantSample, _truth: &GroundTruth) {}

    /// The answer to the sample of a control boundary, if any; an error
    /// ends the run with it.
    fn answer(&mut self, sample: &PlantSample) -> Result<Option<Command>, String>;

    /// The launcher killed the controller: it answers nothing until
    /// [`Controller::restart`].
    fn kill(&mut self) {}

    /// The launcher started a new controller: it starts afresh.
    fn restart(&mut self) -> Result<(), String> {
        Ok(())
    }
}

/// A plant ready to run in lockstep with a controller.
pub struct Lockstep {
    core: PlantCore,
    ticks: u64,
    control_ticks: u64,
    tick_ns: u64,
    /// The launcher's events not yet fired.
    pending: ControllerEvents,
    /// The last tick run.
    last_tick: u64,
    stages: StageHistograms,
    compute: Latency,
}

impl Lockstep {
    /// The plant of `setup` with the launcher's events of its timeline.
    pub fn new(setup: PlantSetup) -> Result<Lockstep, SetupError> {
        let s = &setup.settings;
        let (ticks, control_ticks, tick_ns) = (s.ticks, s.control_ticks, s.tick_ns);
        // Read before the plant takes the timeline.
        let pending = ControllerEvents::of(&setup.events);
        Ok(Lockstep {
            core: setup.into_core()?,
            ticks,
            control_ticks,
            tick_ns,
            pending,
            last_tick: 0,
            stages: StageHistograms::default(),
            compute: Latency::default(),
        })
    }

    /// The plant now.
    pub fn core(&self) -> &PlantCore {
        &self.core
    }

    /// Time per stage so far: the core's every tick, the controller's
    /// events and answer as `wait` at each boundary.
    pub fn stages(&self) -> &StageHistograms {
        &self.stages
    }

    /// The core's compute time per tick so far (the sum of its stages), ns.
    pub fn compute(&self) -> &Latency {
        &self.compute
    }

    /// The last tick run (the run's length is this many ticks).
    pub fn last_tick(&self) -> u64 {
        self.last_tick
    }

    /// Runs the plant to its end (the last tick, an `end` event) with `ctl`
    /// answering; the error is a diverged model or the controller's.
    pub fn run(&mut self, ctl: &mut impl Controller) -> Result<(), String> {
        let core = &mut self.core;
        let (mut alive, mut hung_until, mut restart_at): (bool, Option<f64>, Option<f64>) =
            (true, None, None);
        let mut k = 0u64;
        loop {
            let last = k == self.ticks;
            let (sample, truth) = core.tick(k, last);
            self.stages.record_core(core.times());
            self.compute.record(core.times().core_ns());
            self.last_tick = k;
            if let Some((tick, d)) = core.diverged() {
                return Err(format!("{d}, tick {tick}"));
            }
            ctl.on_tick(&sample, &truth);
            if last || core.ended() {
                return Ok(());
            }
            if k % self.control_ticks == 0 {
                let from = now_ns();
                let t = sample.sim_time_s;
                if hung_until.is_some_and(|u| t >= u) {
                    hung_until = None;
                }
                if !alive && restart_at.is_some_and(|at| t >= at) {
                    restart_at = None;
                    ctl.restart()?;
                    alive = true;
                }
                while let Some(e) = self.pending.take_due(t, truth.bit_depth_m) {
                    match e.action {
                        ControllerAction::Kill { restart_after_s } if alive => {
                            alive = false;
                            ctl.kill();
                            hung_until = None;
                            restart_at = restart_after_s.map(|d| t + d);
                        }
                        ControllerAction::Hang { duration_s } if alive => {
                            let until = t + duration_s;
                            hung_until = Some(hung_until.map_or(until, |u| u.max(until)));
                        }
                        _ => {}
                    }
                }
                if alive && hung_until.is_none() {
                    if let Some(mut c) = ctl.answer(&sample)? {
                        // A monotonic send time, as the process's clock gives.
                        c.send_time_ns = (k + 1) * self.tick_ns;
                        core.command(&c);
                    }
                }
                self.stages
                    .record(Stage::Wait, now_ns().saturating_sub(from));
            }
            k += 1;
        }
    }
}
