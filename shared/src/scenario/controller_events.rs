//! The timeline's events that happen to the controller process
//! (`controller_kill`, `controller_hang`): the launcher applies them to a
//! real process, the lockstep loop to an in-process controller. Both take
//! them from here, so both fire the same events at the same trigger.

use super::schema::{Action, Event, Trigger};

/// What happens to the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControllerAction {
    /// Killed; with `restart_after_s`, a new controller (same arguments)
    /// starts that much sim time later.
    Kill { restart_after_s: Option<f64> },
    /// Stopped, and resumed `duration_s` of sim time later.
    Hang { duration_s: f64 },
}

impl ControllerAction {
    /// The action of a timeline event, if it happens to the controller.
    pub fn of(action: &Action) -> Option<ControllerAction> {
        match *action {
            Action::ControllerKill { restart_after_s } => {
                Some(ControllerAction::Kill { restart_after_s })
            }
            Action::ControllerHang { duration_s } => Some(ControllerAction::Hang { duration_s }),
            _ => None,
        }
    }

    /// The scenario's `kind`.
    pub fn kind(self) -> &'static str {
        match self {
            ControllerAction::Kill { .. } => "controller_kill",
            ControllerAction::Hang { .. } => "controller_hang",
        }
    }
}

/// A controller event of the timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerEvent {
    /// Sim time (the samples' clock) or true bit depth (the ground truth).
    pub trigger: Trigger,
    pub action: ControllerAction,
}

/// The controller events of a timeline not fired yet, in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ControllerEvents(Vec<ControllerEvent>);

impl ControllerEvents {
    /// The controller events among `events`.
    pub fn of(events: &[Event]) -> ControllerEvents {
        ControllerEvents(
            events
                .iter()
                .filter_map(|e| {
                    Some(ControllerEvent {
                        trigger: e.trigger,
                        action: ControllerAction::of(&e.action)?,
                    })
                })
                .collect(),
        )
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Takes out the first event, in file order, whose trigger is reached
    /// at sim time `t` (s) with the bit at `bit_depth` (m MD). Call it until
    /// it gives `None` to fire everything due.
    pub fn take_due(&mut self, t: f64, bit_depth: f64) -> Option<ControllerEvent> {
        let i = self
            .0
            .iter()
            .position(|e| e.trigger.is_reached(t, 0.0, bit_depth))?;
        Some(self.0.remove(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_controller_events_are_taken_in_file_order_when_due() {
        let events = [
            Event {
                trigger: Trigger::Time(5.0),
                action: Action::ControllerHang { duration_s: 2.0 },
            },
            Event {
                trigger: Trigger::Time(1.0),
                action: Action::End {},
            },
            Event {
                trigger: Trigger::BitDepth(100.0),
                action: Action::ControllerKill {
                    restart_after_s: None,
                },
            },
        ];
        let mut pending = ControllerEvents::of(&events);
        assert_eq!(
            pending.take_due(4.9, 100.0).map(|e| e.action.kind()),
            Some("controller_kill")
        );
        assert_eq!(pending.take_due(4.9, 100.0), None);
        assert_eq!(
            pending.take_due(5.0, 0.0).map(|e| e.action),
            Some(ControllerAction::Hang { duration_s: 2.0 })
        );
        assert!(pending.is_empty());
    }
}
