//! The four channels' encodings (CDR with a `ros2msg` schema, which the
//! recorder writes; JSON with a JSON Schema, which older recordings hold
//! and the reader still takes) and CSV columns, all from one field table
//! per payload (so they cannot disagree).

use std::fmt::Write as _;

use serde_json::{Map, Value};
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::cdr::{CdrIn, CdrOut};
use super::event::{Event, EventKind};

/// JSON type of a field, for its schema.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Kind {
    Integer,
    Number,
    Numbers3,
    Enum(&'static [EventKind]),
}

/// One field of a payload.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Field {
    pub name: &'static str,
    pub kind: Kind,
    /// Its type in the `ros2msg` schema.
    pub cdr_type: &'static str,
    pub description: &'static str,
}

/// A field value: how it is written (JSON, CSV) and read back.
pub(crate) trait FieldValue: Sized {
    const KIND: Kind;
    const CDR_TYPE: &'static str;
    fn put_cdr(&self, out: &mut CdrOut<'_>);
    fn get_cdr(r: &mut CdrIn<'_>) -> Result<Self, String>;
    fn put_json(&self, out: &mut Vec<u8>);
    fn put_csv(&self, out: &mut String);
    fn get_json(v: &Value) -> Option<Self>;
    /// Reads the value straight from the JSON parser (the fast path of
    /// [`ChannelMessage::from_json_bytes`]): what [`FieldValue::get_json`]
    /// accepts, to the same value, or an error.
    fn de_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error>;
}

/// A field value as the fast path reads it.
struct De<T>(T);

impl<'de, T: FieldValue> serde::Deserialize<'de> for De<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        T::de_json(d).map(De)
    }
}

impl FieldValue for u32 {
    const KIND: Kind = Kind::Integer;
    const CDR_TYPE: &'static str = "uint32";
    fn put_cdr(&self, out: &mut CdrOut<'_>) {
        out.u32(*self);
    }
    fn get_cdr(r: &mut CdrIn<'_>) -> Result<u32, String> {
        r.u32()
    }
    fn put_json(&self, out: &mut Vec<u8>) {
        let _ = std::io::Write::write_fmt(out, format_args!("{self}"));
    }
    fn put_csv(&self, out: &mut String) {
        let _ = write!(out, "{self}");
    }
    fn get_json(v: &Value) -> Option<u32> {
        v.as_u64().and_then(|x| u32::try_from(x).ok())
    }
    fn de_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
        serde::Deserialize::deserialize(d)
    }
}

impl FieldValue for u64 {
    const KIND: Kind = Kind::Integer;
    const CDR_TYPE: &'static str = "uint64";
    fn put_cdr(&self, out: &mut CdrOut<'_>) {
        out.u64(*self);
    }
    fn get_cdr(r: &mut CdrIn<'_>) -> Result<u64, String> {
        r.u64()
    }
    fn put_json(&self, out: &mut Vec<u8>) {
        let _ = std::io::Write::write_fmt(out, format_args!("{self}"));
    }
    fn put_csv(&self, out: &mut String) {
        let _ = write!(out, "{self}");
    }
    fn get_json(v: &Value) -> Option<u64> {
        v.as_u64()
    }
    fn de_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        serde::Deserialize::deserialize(d)
    }
}

impl FieldValue for f64 {
    const KIND: Kind = Kind::Number;
    const CDR_TYPE: &'static str = "float64";
    fn put_cdr(&self, out: &mut CdrOut<'_>) {
        out.f64(*self);
    }
    fn get_cdr(r: &mut CdrIn<'_>) -> Result<f64, String> {
        r.f64()
    }
    /// Shortest representation that parses back to the same bits; `null`
    /// for a non-finite value (JSON has no NaN).
    fn put_json(&self, out: &mut Vec<u8>) {
        // Writing into a Vec cannot fail.
        let _ = serde_json::to_writer(&mut *out, self);
    }
    fn put_csv(&self, out: &mut String) {
        // Display is also the shortest round-trip form (NaN, inf spelled out).
        let _ = write!(out, "{self}");
    }
    fn get_json(v: &Value) -> Option<f64> {
        match v {
            Value::Null => Some(f64::NAN),
            v => v.as_f64(),
        }
    }
    fn de_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let v: Option<f64> = serde::Deserialize::deserialize(d)?;
        Ok(v.unwrap_or(f64::NAN))
    }
}

impl FieldValue for [f64; 3] {
    const KIND: Kind = Kind::Numbers3;
    const CDR_TYPE: &'static str = "float64[3]";
    fn put_cdr(&self, out: &mut CdrOut<'_>) {
        for x in self {
            out.f64(*x);
        }
    }
    fn get_cdr(r: &mut CdrIn<'_>) -> Result<[f64; 3], String> {
        Ok([r.f64()?, r.f64()?, r.f64()?])
    }
    fn put_json(&self, out: &mut Vec<u8>) {
        out.push(b'[');
        for (i, x) in self.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            x.put_json(out);
        }
        out.push(b']');
    }
    fn put_csv(&self, out: &mut String) {
        for (i, x) in self.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            x.put_csv(out);
        }
    }
    fn get_json(v: &Value) -> Option<[f64; 3]> {
        let a = v.as_array()?;
        if a.len() != 3 {
            return None;
        }
        Some([
            f64::get_json(&a[0])?,
            f64::get_json(&a[1])?,
            f64::get_json(&a[2])?,
        ])
    }
    fn de_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        let [a, b, c]: [De<f64>; 3] = serde::Deserialize::deserialize(d)?;
        Ok([a.0, b.0, c.0])
    }
}

impl FieldValue for EventKind {
    const KIND: Kind = Kind::Enum(EventKind::ALL);
    const CDR_TYPE: &'static str = "string";
    fn put_cdr(&self, out: &mut CdrOut<'_>) {
        out.string(self.name());
    }
    fn get_cdr(r: &mut CdrIn<'_>) -> Result<EventKind, String> {
        let name = r.string()?;
        EventKind::from_name(name).ok_or_else(|| format!("unknown event kind {name:?}"))
    }
    fn put_json(&self, out: &mut Vec<u8>) {
        // Names are plain snake_case: no escaping needed.
        out.push(b'"');
        out.extend_from_slice(self.name().as_bytes());
        out.push(b'"');
    }
    fn put_csv(&self, out: &mut String) {
        out.push_str(self.name());
    }
    fn get_json(v: &Value) -> Option<EventKind> {
        EventKind::from_name(v.as_str()?)
    }
    fn de_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<EventKind, D::Error> {
        let name: std::borrow::Cow<'de, str> = serde::Deserialize::deserialize(d)?;
        EventKind::from_name(&name)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown event kind {name:?}")))
    }
}

/// A payload recorded on one channel.
pub(crate) trait ChannelMessage: Sized {
    const TOPIC: &'static str;
    /// The JSON Schema's title; the `ros2msg` schema is named
    /// [`ChannelMessage::ros2msg_name`].
    const SCHEMA_NAME: &'static str;
    const DESCRIPTION: &'static str;
    /// The CSV file `surfvib export` writes the channel into.
    const CSV_FILE: &'static str;
    const FIELDS: &'static [Field];
    /// Appends the CDR payload (header, fields in table order).
    fn write_cdr(&self, out: &mut Vec<u8>);
    /// The payload from its CDR bytes; the error names the field.
    fn from_cdr_bytes(bytes: &[u8]) -> Result<Self, String>;
    /// Appends the JSON object (fields in table order, no whitespace).
    fn write_json(&self, out: &mut Vec<u8>);
    /// Appends the CSV values (no log time, no newline).
    fn write_csv(&self, out: &mut String);
    fn from_json(o: &Map<String, Value>) -> Result<Self, String>;
    /// The payload read straight from its JSON bytes, without building a
    /// [`Value`] tree (most of the time of reading a recording): `None` for
    /// anything [`ChannelMessage::from_json`] would not take as it is, whose
    /// caller then goes that way for the message naming the field. Same
    /// fields, same values, same last-key-wins: the same struct.
    fn from_json_bytes(bytes: &[u8]) -> Option<Self>;

    /// `surfvib/msg/PlantSample` for `surfvib.PlantSample`: a ROS 2 type
    /// name, which Foxglove and `mcap-ros2-support` expect.
    fn ros2msg_name() -> String {
        Self::SCHEMA_NAME.replacen('.', "/msg/", 1)
    }

    /// The channel's `ros2msg` schema: the fields in CDR order, each after
    /// its description as a comment.
    fn ros2msg_schema() -> String {
        let mut text = format!("# {}\n", Self::DESCRIPTION);
        for f in Self::FIELDS {
            let _ = writeln!(text, "\n# {}", f.description);
            if let Kind::Enum(all) = f.kind {
                let names: Vec<&str> = all.iter().map(|k| k.name()).collect();
                let _ = writeln!(text, "# One of: {}.", names.join(", "));
            }
            let _ = writeln!(text, "{} {}", f.cdr_type, f.name);
        }
        text
    }

    /// The channel's JSON Schema.
    fn json_schema() -> String {
        let mut props = Map::new();
        for f in Self::FIELDS {
            let mut p = match f.kind {
                Kind::Integer => serde_json::json!({"type": "integer", "minimum": 0}),
                Kind::Number => serde_json::json!({"type": "number"}),
                Kind::Numbers3 => serde_json::json!({
                    "type": "array", "items": {"type": "number"},
                    "minItems": 3, "maxItems": 3
                }),
                Kind::Enum(all) => serde_json::json!({
                    "type": "string",
                    "enum": all.iter().map(|k| k.name()).collect::<Vec<_>>()
                }),
            };
            p["description"] = Value::from(f.description);
            props.insert(f.name.to_string(), p);
        }
        let schema = serde_json::json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": Self::SCHEMA_NAME,
            "description": Self::DESCRIPTION,
            "type": "object",
            "properties": props,
            "required": Self::FIELDS.iter().map(|f| f.name).collect::<Vec<_>>(),
        });
        serde_json::to_string_pretty(&schema).expect("a JSON value serializes")
    }

    /// The CSV header: `log_time_ns`, then the fields (an array field as
    /// `name_0,name_1,name_2`).
    fn csv_header() -> String {
        let mut h = String::from("log_time_ns");
        for f in Self::FIELDS {
            match f.kind {
                Kind::Numbers3 => {
                    for i in 0..3 {
                        let _ = write!(h, ",{}_{i}", f.name);
                    }
                }
                _ => {
                    h.push(',');
                    h.push_str(f.name);
                }
            }
        }
        h
    }
}

fn get<T: FieldValue>(o: &Map<String, Value>, name: &str) -> Result<T, String> {
    let v = o
        .get(name)
        .ok_or_else(|| format!("field {name} is missing"))?;
    T::get_json(v).ok_or_else(|| format!("field {name} has an unexpected value {v}"))
}

/// Implements [`ChannelMessage`] for a struct from its field table. The struct
/// literal in `from_json` names every field, so a field added to the wire
/// struct and not here does not compile.
macro_rules! channel_message {
    (
        $ty:ty, topic: $topic:expr, schema: $schema:literal, csv: $csv:literal,
        description: $desc:literal,
        fields: { $($name:ident: $t:ty = $fdesc:literal,)* }
    ) => {
        impl ChannelMessage for $ty {
            const TOPIC: &'static str = $topic;
            const SCHEMA_NAME: &'static str = $schema;
            const DESCRIPTION: &'static str = $desc;
            const CSV_FILE: &'static str = $csv;
            const FIELDS: &'static [Field] = &[$(Field {
                name: stringify!($name),
                kind: <$t as FieldValue>::KIND,
                cdr_type: <$t as FieldValue>::CDR_TYPE,
                description: $fdesc,
            },)*];

            fn write_cdr(&self, out: &mut Vec<u8>) {
                let mut cdr = CdrOut::new(out);
                $(<$t as FieldValue>::put_cdr(&self.$name, &mut cdr);)*
            }

            fn from_cdr_bytes(bytes: &[u8]) -> Result<Self, String> {
                let mut cdr = CdrIn::new(bytes)?;
                let v = Self {
                    $($name: <$t as FieldValue>::get_cdr(&mut cdr)
                        .map_err(|e| format!("field {}: {e}", stringify!($name)))?,)*
                };
                cdr.end()?;
                Ok(v)
            }

            fn write_json(&self, out: &mut Vec<u8>) {
                let mut sep = b'{';
                $(
                    out.push(sep);
                    sep = b',';
                    out.extend_from_slice(concat!("\"", stringify!($name), "\":").as_bytes());
                    <$t as FieldValue>::put_json(&self.$name, out);
                )*
                let _ = sep;
                out.push(b'}');
            }

            fn write_csv(&self, out: &mut String) {
                let mut first = true;
                $(
                    if !first {
                        out.push(',');
                    }
                    first = false;
                    <$t as FieldValue>::put_csv(&self.$name, out);
                )*
                let _ = first;
            }

            fn from_json(o: &Map<String, Value>) -> Result<Self, String> {
                Ok(Self { $($name: get::<$t>(o, stringify!($name))?,)* })
            }

            fn from_json_bytes(bytes: &[u8]) -> Option<Self> {
                #[allow(non_camel_case_types)]
                enum Key { $($name,)* Other }
                impl<'de> serde::Deserialize<'de> for Key {
                    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Key, D::Error> {
                        struct KeyVisitor;
                        impl serde::de::Visitor<'_> for KeyVisitor {
                            type Value = Key;
                            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                                f.write_str("a field name")
                            }
                            fn visit_str<E: serde::de::Error>(self, k: &str) -> Result<Key, E> {
                                Ok(match k {
                                    $(stringify!($name) => Key::$name,)*
                                    _ => Key::Other,
                                })
                            }
                        }
                        d.deserialize_identifier(KeyVisitor)
                    }
                }
                // The fields as read (`None`: not there).
                struct Object;
                impl<'de> serde::de::Visitor<'de> for Object {
                    type Value = ($(Option<$t>,)*);
                    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                        f.write_str(concat!("a ", $schema, " object"))
                    }
                    fn visit_map<A: serde::de::MapAccess<'de>>(
                        self,
                        mut map: A,
                    ) -> Result<Self::Value, A::Error> {
                        $(let mut $name: Option<$t> = None;)*
                        while let Some(key) = map.next_key::<Key>()? {
                            match key {
                                $(Key::$name => $name = Some(map.next_value::<De<$t>>()?.0),)*
                                Key::Other => {
                                    map.next_value::<serde::de::IgnoredAny>()?;
                                }
                            }
                        }
                        Ok(($($name,)*))
                    }
                }
                let mut de = serde_json::Deserializer::from_slice(bytes);
                let ($($name,)*) = serde::Deserializer::deserialize_map(&mut de, Object).ok()?;
                de.end().ok()?;
                Some(Self { $($name: $name?,)* })
            }
        }
    };
}

channel_message! {
    PlantSample, topic: super::TOPIC_SAMPLE, schema: "surfvib.PlantSample", csv: "samples.csv",
    description: "What the rig's sensors show the controller, every plant tick (surfvib_shared::wire::PlantSample).",
    fields: {
        protocol_version: u32 = "Wire protocol version of the sender.",
        flags: u32 = "FLAG_* bits: 1 watchdog, 2 wob valid, 4 downhole rms valid, 8 lockstep, 16 final, 32 saturating (an envelope limit bound this tick), 64 envelope present.",
        tick: u64 = "Plant tick.",
        sim_time_s: f64 = "Simulated time, s.",
        send_time_ns: u64 = "CLOCK_MONOTONIC when the plant sent this, ns (wall clock).",
        hook_load_n: f64 = "Hook load, N.",
        surface_accel_m_s2: f64 = "Surface acceleration, m/s^2.",
        surface_rms_m_s2: f64 = "Running RMS of the surface acceleration, m/s^2.",
        wob_n: f64 = "Downhole WOB as the telemetry delivered it, N.",
        wob_age_s: f64 = "Age of wob_n, s.",
        downhole_rms_m_s2: f64 = "Near-bit running RMS acceleration as delivered, m/s^2.",
        downhole_rms_age_s: f64 = "Age of downhole_rms_m_s2, s.",
        applied_amplitude_n: f64 = "Force amplitude being applied, N.",
        applied_frequency_hz: f64 = "Frequency being applied, Hz.",
        applied_phase_rad: f64 = "Exciter phase, rad.",
        last_command_seq: u64 = "Sequence number of the last command applied (0: none yet).",
        rejected_commands: u64 = "Commands rejected so far.",
        stroke_used_m: f64 = "Piston position relative to its mount at the end of the tick, m, downhole positive (0 without an envelope).",
        stroke_peak_m: f64 = "Largest |piston position| over the tick, m (0 without an envelope).",
        vibrator_limits: u32 = "LIMIT_* bits that bound during the tick: 1 stroke, 2 piston speed, 4 force, 8 power, 16 overrun.",
        reserved: u32 = "Reserved, 0.",
        envelope_stroke_m: f64 = "The vibrator envelope's half-stroke, m (0: no envelope).",
        envelope_max_speed_m_s: f64 = "The envelope's peak piston speed, m/s.",
        envelope_max_force_n: f64 = "The envelope's largest dynamic force, N.",
        envelope_max_power_w: f64 = "The envelope's largest hydraulic power, W.",
        top_impedance_n_s_m: f64 = "Characteristic impedance A sqrt(E rho) of the string's top section, N s/m.",
    }
}

channel_message! {
    Command, topic: super::TOPIC_COMMAND, schema: "surfvib.Command", csv: "commands.csv",
    description: "A controller's command as the plant received it (surfvib_shared::wire::Command).",
    fields: {
        protocol_version: u32 = "Wire protocol version of the sender.",
        enable: u32 = "1: vibrate at this setting; 0: no vibration.",
        seq: u64 = "Sequence number (first is 1).",
        answers_tick: u64 = "Plant tick of the sample this command answers.",
        amplitude_n: f64 = "Force amplitude, N.",
        frequency_hz: f64 = "Frequency, Hz.",
        send_time_ns: u64 = "CLOCK_MONOTONIC when the controller sent this, ns (wall clock).",
        sample_send_time_ns: u64 = "send_time_ns of the sample answered, ns (wall clock).",
    }
}

channel_message! {
    GroundTruth, topic: super::TOPIC_GROUND_TRUTH, schema: "surfvib.GroundTruth", csv: "ground_truth.csv",
    description: "What really happens along the string, every plant tick (surfvib_shared::wire::GroundTruth).",
    fields: {
        protocol_version: u32 = "Wire protocol version of the sender.",
        grade: u32 = "Largest vibration grade along the string (0..=7).",
        tick: u64 = "Plant tick.",
        sim_time_s: f64 = "Simulated time, s.",
        wob_n: f64 = "True weight on bit, N.",
        rop_m_s: f64 = "Rate of penetration, m/s.",
        bit_depth_m: f64 = "Bit depth along the hole, m.",
        rms_max_m_s2: f64 = "Largest running RMS acceleration along the string, m/s^2.",
        rms_max_md_m: f64 = "MD where it occurs, m.",
        section_rms_max_m_s2: [f64; 3] = "Largest running RMS per section (vertical, build, lateral; survey well: upper, middle, lower third), m/s^2.",
    }
}

channel_message! {
    Event, topic: super::TOPIC_EVENTS, schema: "surfvib.Event", csv: "events.csv",
    description: "Something that happened in the run (watchdog, controller, rejections, timeouts, end).",
    fields: {
        tick: u64 = "Plant tick when it happened.",
        sim_time_s: f64 = "Simulated time when it happened, s.",
        kind: EventKind = "What happened.",
        value: f64 = "A number that goes with it (see the kind; 0 if none).",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trips_bit_for_bit() {
        let s = PlantSample {
            protocol_version: 1,
            flags: 7,
            tick: 12345,
            sim_time_s: 12.345,
            send_time_ns: 987_654_321_012,
            hook_load_n: 1.0 / 3.0,
            surface_accel_m_s2: -2.5e-300,
            surface_rms_m_s2: f64::MIN_POSITIVE,
            wob_n: 60_000.000_000_000_01,
            wob_age_s: 0.1 + 0.2,
            downhole_rms_m_s2: f64::MAX,
            downhole_rms_age_s: 5e-324,
            applied_amplitude_n: 20e3,
            applied_frequency_hz: 10.0,
            applied_phase_rad: std::f64::consts::PI,
            last_command_seq: u64::MAX,
            rejected_commands: 0,
            stroke_used_m: -0.012,
            stroke_peak_m: 0.03,
            vibrator_limits: 5,
            reserved: 0,
            envelope_stroke_m: 0.03,
            envelope_max_speed_m_s: 0.5,
            envelope_max_force_n: 60e3,
            envelope_max_power_w: 30e3,
            top_impedance_n_s_m: 138e3,
        };
        let mut buf = Vec::new();
        s.write_json(&mut buf);
        let v: Value = serde_json::from_slice(&buf).unwrap();
        let back = PlantSample::from_json(v.as_object().unwrap()).unwrap();
        assert_eq!(back, s);
        for (a, b) in [
            (back.hook_load_n, s.hook_load_n),
            (back.surface_accel_m_s2, s.surface_accel_m_s2),
            (back.downhole_rms_age_s, s.downhole_rms_age_s),
        ] {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn non_finite_is_null_and_reads_back_as_nan() {
        let g = GroundTruth {
            rms_max_m_s2: f64::NAN,
            section_rms_max_m_s2: [1.0, f64::INFINITY, 3.0],
            ..GroundTruth::default()
        };
        let mut buf = Vec::new();
        g.write_json(&mut buf);
        let text = String::from_utf8(buf.clone()).unwrap();
        assert!(text.contains("\"rms_max_m_s2\":null"), "{text}");
        assert!(text.contains("[1.0,null,3.0]"), "{text}");
        let v: Value = serde_json::from_slice(&buf).unwrap();
        let back = GroundTruth::from_json(v.as_object().unwrap()).unwrap();
        assert!(back.rms_max_m_s2.is_nan() && back.section_rms_max_m_s2[1].is_nan());
    }

    /// Non-finite values, -0, a subnormal, the largest integer.
    fn extreme_truth() -> GroundTruth {
        GroundTruth {
            tick: u64::MAX,
            wob_n: -0.0,
            rop_m_s: 5e-324,
            rms_max_m_s2: f64::NAN,
            section_rms_max_m_s2: [f64::MAX, f64::NEG_INFINITY, 0.1 + 0.2],
            ..GroundTruth::default()
        }
    }

    /// The payload both ways: `Some` from the fast path only where the
    /// Value path gives the same fields to the bit, `None` where that path
    /// refuses it.
    fn both_ways<T: ChannelMessage + std::fmt::Debug>(text: &str) -> Option<T> {
        let slow = serde_json::from_str::<Value>(text)
            .ok()
            .and_then(|v| T::from_json(v.as_object()?).ok());
        let fast = T::from_json_bytes(text.as_bytes());
        assert_eq!(
            fast.as_ref().map(|f| format!("{f:?}")),
            slow.as_ref().map(|s| format!("{s:?}")),
            "{text}"
        );
        fast
    }

    #[test]
    fn the_fast_reader_takes_what_the_value_reader_takes_to_the_same_bits() {
        let e = r#"{"tick":3,"sim_time_s":0.1,"kind":"watchdog_tripped","value":1e-310}"#;
        let ev: Event = both_ways(e).unwrap();
        assert_eq!(ev.value.to_bits(), 1e-310f64.to_bits());
        // Any order, unknown keys skipped, the last duplicate wins, integers
        // as numbers, null as NaN, escapes in a key.
        let shuffled = r#"{"value":null,"x":{"a":[1,2]},"kind":"watchdog_tripped","tick":9,"sim_time_s":5,"tick":3}"#;
        let ev: Event = both_ways(shuffled).unwrap();
        assert_eq!((ev.tick, ev.sim_time_s), (3, 5.0));
        assert!(ev.value.is_nan());
        // Refused both ways.
        for bad in [
            r#"{"tick":3,"sim_time_s":0.1,"kind":"watchdog_tripped"}"#,
            r#"{"tick":-3,"sim_time_s":0.1,"kind":"watchdog_tripped","value":0}"#,
            r#"{"tick":3.5,"sim_time_s":0.1,"kind":"watchdog_tripped","value":0}"#,
            r#"{"tick":3,"sim_time_s":"0.1","kind":"watchdog_tripped","value":0}"#,
            r#"{"tick":3,"sim_time_s":0.1,"kind":"no_such_kind","value":0}"#,
            r#"{"tick":3,"sim_time_s":0.1,"kind":"watchdog_tripped","value":0} x"#,
            r#"[3,0.1,"watchdog_tripped",0]"#,
        ] {
            assert!(both_ways::<Event>(bad).is_none(), "{bad}");
        }
        let mut buf = Vec::new();
        Command::default().write_json(&mut buf);
        let text = String::from_utf8(buf).unwrap();
        let wide = text.replacen(
            "\"protocol_version\":0",
            "\"protocol_version\":4294967296",
            1,
        );
        assert_ne!(wide, text);
        assert!(both_ways::<Command>(&wide).is_none(), "{wide}");
        // Every written payload, including non-finite values and extremes.
        let mut buf = Vec::new();
        let g = extreme_truth();
        g.write_json(&mut buf);
        let back: GroundTruth = both_ways(std::str::from_utf8(&buf).unwrap()).unwrap();
        assert_eq!(back.wob_n.to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            back.section_rms_max_m_s2[2].to_bits(),
            (0.1f64 + 0.2).to_bits()
        );
        let mut buf = Vec::new();
        PlantSample::default().write_json(&mut buf);
        both_ways::<PlantSample>(std::str::from_utf8(&buf).unwrap()).unwrap();
        let mut buf = Vec::new();
        Command::default().write_json(&mut buf);
        both_ways::<Command>(std::str::from_utf8(&buf).unwrap()).unwrap();
    }

    #[test]
    fn schemas_list_every_field_and_csv_headers_match_rows() {
        fn check<T: ChannelMessage + Default>() {
            let schema: Value = serde_json::from_str(&T::json_schema()).unwrap();
            let props = schema["properties"].as_object().unwrap();
            assert_eq!(props.len(), T::FIELDS.len());
            let mut buf = Vec::new();
            T::default().write_json(&mut buf);
            let v: Value = serde_json::from_slice(&buf).unwrap();
            for k in v.as_object().unwrap().keys() {
                assert!(
                    props.contains_key(k),
                    "{k} not in the schema of {}",
                    T::TOPIC
                );
            }
            let mut row = String::from("0,");
            T::default().write_csv(&mut row);
            assert_eq!(row.split(',').count(), T::csv_header().split(',').count());
        }
        check::<PlantSample>();
        check::<Command>();
        check::<GroundTruth>();
    }

    /// CDR round trip to the bit (NaN, -0, extremes included), and a
    /// payload cut short or with bytes left over is an error naming where.
    #[test]
    fn cdr_round_trips_bit_for_bit_and_refuses_damage() {
        fn check<T: ChannelMessage + std::fmt::Debug>(v: &T) {
            let mut buf = Vec::new();
            v.write_cdr(&mut buf);
            let back = T::from_cdr_bytes(&buf).unwrap();
            assert_eq!(format!("{back:?}"), format!("{v:?}"));
            let mut again = Vec::new();
            back.write_cdr(&mut again);
            assert_eq!(again, buf, "{v:?}");
            let cut = T::from_cdr_bytes(&buf[..buf.len() - 1]).unwrap_err();
            assert!(cut.starts_with("field "), "{cut}");
            buf.push(0);
            assert!(T::from_cdr_bytes(&buf).is_err());
        }
        check(&extreme_truth());
        check(&PlantSample {
            flags: u32::MAX,
            send_time_ns: u64::MAX - 1,
            hook_load_n: 1.0 / 3.0,
            ..PlantSample::default()
        });
        check(&Command::default());
        for kind in EventKind::ALL {
            check(&Event {
                tick: 3,
                sim_time_s: 0.003,
                kind: *kind,
                value: f64::NAN,
            });
        }
        // A PlantSample: the header, its four u32 in two adjacent pairs and
        // 22 eight-byte fields; no padding (against about 720 bytes of JSON).
        let mut buf = Vec::new();
        PlantSample::default().write_cdr(&mut buf);
        assert_eq!(buf.len(), 4 + 2 * 8 + 22 * 8);
    }

    #[test]
    fn ros2msg_schemas_declare_every_field_in_order() {
        fn fields<T: ChannelMessage>() -> Vec<String> {
            T::ros2msg_schema()
                .lines()
                .filter(|l| !l.is_empty() && !l.starts_with('#'))
                .map(str::to_string)
                .collect()
        }
        fn expect<T: ChannelMessage>() -> Vec<String> {
            T::FIELDS
                .iter()
                .map(|f| format!("{} {}", f.cdr_type, f.name))
                .collect()
        }
        assert_eq!(fields::<PlantSample>(), expect::<PlantSample>());
        assert_eq!(
            fields::<GroundTruth>()[9],
            "float64[3] section_rms_max_m_s2"
        );
        assert_eq!(fields::<Event>()[2], "string kind");
        assert_eq!(fields::<Command>(), expect::<Command>());
        assert_eq!(PlantSample::ros2msg_name(), "surfvib/msg/PlantSample");
        assert!(Event::ros2msg_schema().contains("# One of: "));
    }

    #[test]
    fn events_encode_their_kind_by_name() {
        let e = Event {
            tick: 3,
            sim_time_s: 0.003,
            kind: EventKind::WatchdogTripped,
            value: 0.0,
        };
        let mut buf = Vec::new();
        e.write_json(&mut buf);
        assert_eq!(
            String::from_utf8(buf.clone()).unwrap(),
            r#"{"tick":3,"sim_time_s":0.003,"kind":"watchdog_tripped","value":0.0}"#
        );
        let v: Value = serde_json::from_slice(&buf).unwrap();
        assert_eq!(Event::from_json(v.as_object().unwrap()).unwrap(), e);
    }
}
