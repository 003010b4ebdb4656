//! (De)serialization of events: an event table is its trigger (`at_s` or
//! `at_bit_depth_m`), `kind` and the kind's keys, and every message names
//! the event by its index.

use std::fmt;

use serde::de::{self, DeserializeSeed, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{Action, Event, Trigger, EVENT_KINDS};
use crate::checks::shown;

impl Serialize for Event {
    /// The event's table as it is written: the trigger, `kind`, then the
    /// kind's keys.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error as _, SerializeMap as _};
        let table = toml::Table::try_from(&self.action).map_err(S::Error::custom)?;
        let mut m = s.serialize_map(Some(table.len() + 1))?;
        m.serialize_entry(self.trigger.key(), &self.trigger.value())?;
        if let Some(kind) = table.get("kind") {
            m.serialize_entry("kind", kind)?;
        }
        for (k, v) in table.iter().filter(|(k, _)| *k != "kind") {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Event {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Event, D::Error> {
        EventSeed { index: None }.deserialize(d)
    }
}

/// Deserializes one event, knowing its index for messages.
struct EventSeed {
    index: Option<usize>,
}

impl<'de> DeserializeSeed<'de> for EventSeed {
    type Value = Event;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Event, D::Error> {
        let table = toml::Table::deserialize(d)?;
        Event::from_table(self.index, table).map_err(de::Error::custom)
    }
}

pub(super) fn deserialize_events<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Event>, D::Error> {
    struct Events;
    impl<'de> Visitor<'de> for Events {
        type Value = Vec<Event>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an array of event tables ([[scenario.events]])")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<Event>, A::Error> {
            let mut events = Vec::new();
            while let Some(e) = seq.next_element_seed(EventSeed {
                index: Some(events.len()),
            })? {
                events.push(e);
            }
            Ok(events)
        }
    }
    d.deserialize_seq(Events)
}

impl Event {
    /// An event from its table (`at_s` or `at_bit_depth_m`, `kind`, the
    /// kind's keys); the message names the event by index when known.
    fn from_table(index: Option<usize>, mut table: toml::Table) -> Result<Event, String> {
        let name = match index {
            Some(i) => format!("scenario.events[{i}]"),
            None => "event".to_owned(),
        };
        let kind = table
            .get("kind")
            .and_then(toml::Value::as_str)
            .map(str::to_owned);
        let what = match &kind {
            Some(k) => format!("{name} (kind = {k:?})"),
            None => name.clone(),
        };
        let mut number = |key: &str| -> Result<Option<f64>, String> {
            table
                .remove(key)
                .map(|v| f64::deserialize(v).map_err(|e| format!("{name}.{key}: {}", e.message())))
                .transpose()
        };
        let trigger = match (number("at_s")?, number("at_bit_depth_m")?) {
            (Some(t), None) => Trigger::Time(t),
            (None, Some(d)) => Trigger::BitDepth(d),
            (Some(t), Some(d)) => {
                return Err(format!(
                    "{what} has two triggers, at_s = {} and at_bit_depth_m = {}: give exactly one",
                    shown(t),
                    shown(d)
                ))
            }
            (None, None) => {
                return Err(format!(
                    "{what} has no trigger: give exactly one of at_s (sim time, s) or \
                     at_bit_depth_m (bit depth, m MD)"
                ))
            }
        };
        if kind.is_none() {
            return Err(format!(
                "{name} has no kind: give kind = one of {}",
                EVENT_KINDS.join(", ")
            ));
        }
        if kind.as_deref() == Some("telemetry") && !table.contains_key("mode") {
            return Err(format!(
                "{what} needs mode = \"ideal\", \"wired\" or \"mud_pulse\": the event replaces \
                 the channel, and keys not given take that mode's defaults"
            ));
        }
        let action = Action::deserialize(toml::Value::Table(table))
            .map_err(|e| format!("{what}: {}", e.message().trim()))?;
        Ok(Event { trigger, action })
    }
}
