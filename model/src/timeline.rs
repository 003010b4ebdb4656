//! A scenario's timeline (`[[scenario.events]]`) as the model sees it: which
//! events are due, and what the physical ones do to the [`Model`] (a new
//! nominal WOB, stepped or ramped; a wall-friction interval; a new bit law;
//! the end of the run).
//!
//! The plant's tick ([`crate::rt::core::PlantCore`]) and the offline runner
//! ([`crate::offline::run_with_timeline`], which gives the run report's
//! no-vibration baseline) both fire events through [`Timeline::fire`], so the
//! two apply the same physics in the same order. What the physics does not
//! see (telemetry, sensor faults, actuator limits, command loss, the
//! launcher's controller events) is the caller's: it rides along as `E` and
//! is handed back when due. Firing allocates nothing.

use surfvib_shared::scenario::{Action, Trigger};
use surfvib_shared::units::kn_to_n;

use super::Model;

/// Most events [`Timeline::fired`] lists for one call (more are applied
/// all the same, but not listed).
pub const MAX_FIRED_PER_CALL: usize = 16;

/// An event's effect on the model, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Physical {
    /// The driller's nominal WOB, N: at once, or linearly over `ramp_s`.
    NominalWob { wob: f64, ramp_s: Option<f64> },
    /// Wall friction coefficients over an MD interval, m.
    Friction {
        from_md: f64,
        to_md: f64,
        mu_static: f64,
        mu_dynamic: f64,
    },
    /// The bit's ROP law (each part `None`: unchanged); `wob_critical` in N.
    RopLaw {
        coefficient: Option<f64>,
        wob_critical: Option<f64>,
        exponent: Option<f64>,
    },
    /// The run ends.
    End,
}

impl Physical {
    /// The physical effect of a scenario action, or `None` when the model
    /// does not see it.
    pub fn of(action: &Action) -> Option<Physical> {
        Some(match action {
            Action::NominalWob {
                nominal_wob_kn,
                ramp_s,
            } => Physical::NominalWob {
                wob: kn_to_n(*nominal_wob_kn),
                ramp_s: *ramp_s,
            },
            Action::Friction {
                from_md_m,
                to_md_m,
                mu_static,
                mu_dynamic,
            } => Physical::Friction {
                from_md: *from_md_m,
                to_md: *to_md_m,
                mu_static: *mu_static,
                mu_dynamic: *mu_dynamic,
            },
            Action::RopLaw {
                rop_coefficient_m_per_s_per_kn,
                wob_critical_kn,
                wob_exponent,
            } => Physical::RopLaw {
                coefficient: *rop_coefficient_m_per_s_per_kn,
                wob_critical: wob_critical_kn.map(kn_to_n),
                exponent: *wob_exponent,
            },
            Action::End {} => Physical::End,
            _ => return None,
        })
    }
}

/// What an event does: to the model, or the caller's own `E`.
#[derive(Debug)]
pub enum Effect<E> {
    Physical(Physical),
    Other(E),
}

#[derive(Debug)]
struct Entry<E> {
    trigger: Trigger,
    effect: Effect<E>,
    /// The [`Timeline::fire`] call that fired it (1 is the first call).
    fired_in: Option<u64>,
}

/// A nominal WOB changing linearly in time (N, s).
#[derive(Debug, Clone, Copy)]
struct WobRamp {
    from: f64,
    to: f64,
    start: f64,
    duration: f64,
}

/// The events of a scenario and the ramp they have set running.
#[derive(Debug)]
pub struct Timeline<E> {
    entries: Vec<Entry<E>>,
    wob_ramp: Option<WobRamp>,
    ended: bool,
    calls: u64,
    fired: [u32; MAX_FIRED_PER_CALL],
    fired_len: usize,
}

impl<E> Default for Timeline<E> {
    fn default() -> Timeline<E> {
        Timeline::new(Vec::new())
    }
}

impl<E> Timeline<E> {
    /// The events in file order (their index is their place here).
    pub fn new(events: Vec<(Trigger, Effect<E>)>) -> Timeline<E> {
        Timeline {
            entries: events
                .into_iter()
                .map(|(trigger, effect)| Entry {
                    trigger,
                    effect,
                    fired_in: None,
                })
                .collect(),
            wob_ramp: None,
            ended: false,
            calls: 0,
            fired: [0; MAX_FIRED_PER_CALL],
            fired_len: 0,
        }
    }

    /// How many friction intervals the events may set (for
    /// [`Model::reserve_friction_intervals`]).
    pub fn friction_events(&self) -> usize {
        self.entries
            .iter()
            .filter(|e| matches!(e.effect, Effect::Physical(Physical::Friction { .. })))
            .count()
    }

    /// The start of a step or tick at time `t`, s: moves a running WOB ramp
    /// to `t`, then fires, in file order, every event not fired yet whose
    /// trigger is reached (time `t >= at - early`, s; or the bit at or
    /// below its depth). A physical event is applied to `model`; the others
    /// go to `other(index, effect)`.
    pub fn fire(
        &mut self,
        model: &mut Model,
        t: f64,
        early: f64,
        mut other: impl FnMut(usize, &mut E),
    ) {
        self.calls += 1;
        self.fired_len = 0;
        self.ramp_nominal_wob(model, t);
        if self.entries.iter().all(|e| e.fired_in.is_some()) {
            return;
        }
        let depth = model.outputs().bit_depth;
        for i in 0..self.entries.len() {
            let e = &mut self.entries[i];
            if e.fired_in.is_some() {
                continue;
            }
            if !e.trigger.is_reached(t, early, depth) {
                continue;
            }
            e.fired_in = Some(self.calls);
            match &mut e.effect {
                Effect::Physical(p) => {
                    let p = *p;
                    self.apply(model, p, t);
                }
                Effect::Other(x) => other(i, x),
            }
            if self.fired_len < MAX_FIRED_PER_CALL {
                self.fired[self.fired_len] = i as u32;
                self.fired_len += 1;
            }
        }
    }

    fn apply(&mut self, model: &mut Model, p: Physical, t: f64) {
        match p {
            Physical::NominalWob { wob, ramp_s: None } => model.set_nominal_wob(wob),
            Physical::NominalWob {
                wob,
                ramp_s: Some(duration),
            } => {
                self.wob_ramp = Some(WobRamp {
                    from: model.nominal_wob(),
                    to: wob,
                    start: t,
                    duration,
                });
                self.ramp_nominal_wob(model, t);
            }
            Physical::Friction {
                from_md,
                to_md,
                mu_static,
                mu_dynamic,
            } => model.set_friction_interval(from_md, to_md, mu_static, mu_dynamic),
            Physical::RopLaw {
                coefficient,
                wob_critical,
                exponent,
            } => model.set_bit_law(coefficient, wob_critical, exponent),
            Physical::End => self.ended = true,
        }
    }

    /// Moves the nominal WOB along a running ramp to its value at `t`.
    fn ramp_nominal_wob(&mut self, model: &mut Model, t: f64) {
        let Some(r) = self.wob_ramp else {
            return;
        };
        let done = (t - r.start) / r.duration;
        if done >= 1.0 {
            model.set_nominal_wob(r.to);
            self.wob_ramp = None;
        } else {
            model.set_nominal_wob(r.from + done.max(0.0) * (r.to - r.from));
        }
    }

    /// An `end` event has fired.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// The indices of the events fired by the last [`Timeline::fire`], in
    /// the order fired.
    pub fn fired(&self) -> &[u32] {
        &self.fired[..self.fired_len]
    }

    /// The indices of every event fired so far, in the order fired.
    pub fn fired_so_far(&self) -> Vec<usize> {
        let mut fired: Vec<(u64, usize)> = self
            .entries
            .iter()
            .enumerate()
            .filter_map(|(i, e)| e.fired_in.map(|call| (call, i)))
            .collect();
        fired.sort_unstable();
        fired.into_iter().map(|(_, i)| i).collect()
    }
}

impl Timeline<()> {
    /// The physical events of a scenario; the others are kept (so indices
    /// are the file's) but do nothing.
    pub fn physical(events: &[surfvib_shared::scenario::Event]) -> Timeline<()> {
        Timeline::new(
            events
                .iter()
                .map(|e| {
                    let effect =
                        Physical::of(&e.action).map_or(Effect::Other(()), Effect::Physical);
                    (e.trigger, effect)
                })
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ModelSpec;
    use surfvib_shared::config::Config;

    fn model() -> Model {
        Model::new(&ModelSpec::from_config(&Config::paper_default(), None).unwrap()).unwrap()
    }

    #[test]
    fn a_ramp_moves_linearly_and_ends_on_its_value() {
        let mut m = model();
        let start = m.nominal_wob();
        let mut tl: Timeline<()> = Timeline::new(vec![(
            Trigger::Time(1.0),
            Effect::Physical(Physical::NominalWob {
                wob: start + 10e3,
                ramp_s: Some(2.0),
            }),
        )]);
        tl.fire(&mut m, 0.5, 0.0, |_, _| {});
        assert_eq!(m.nominal_wob(), start);
        assert!(tl.fired().is_empty());
        tl.fire(&mut m, 1.0, 0.0, |_, _| {});
        assert_eq!(tl.fired(), &[0]);
        assert_eq!(m.nominal_wob(), start);
        tl.fire(&mut m, 2.0, 0.0, |_, _| {});
        assert!((m.nominal_wob() - (start + 5e3)).abs() < 1e-6);
        tl.fire(&mut m, 3.5, 0.0, |_, _| {});
        assert_eq!(m.nominal_wob(), start + 10e3);
        assert!(tl.fired().is_empty());
    }

    #[test]
    fn others_are_handed_back_in_file_order_and_fire_once() {
        let mut m = model();
        let mut tl = Timeline::new(vec![
            (Trigger::Time(2.0), Effect::Other('b')),
            (Trigger::Time(1.0), Effect::Physical(Physical::End)),
            (Trigger::Time(1.0), Effect::Other('a')),
        ]);
        let mut seen = Vec::new();
        tl.fire(&mut m, 0.999, 0.01, |i, x| seen.push((i, *x)));
        assert!(tl.ended());
        assert_eq!(seen, vec![(2, 'a')]);
        tl.fire(&mut m, 5.0, 0.0, |i, x| seen.push((i, *x)));
        tl.fire(&mut m, 6.0, 0.0, |i, x| seen.push((i, *x)));
        assert_eq!(seen, vec![(2, 'a'), (0, 'b')]);
        assert_eq!(tl.fired_so_far(), vec![1, 2, 0]);
    }
}
