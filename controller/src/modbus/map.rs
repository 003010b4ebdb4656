//! The Modbus register map and the register bank behind it, free of
//! sockets: the plant's sensor values as input registers, the vibrator
//! setpoint and a heartbeat as holding registers, every request answered or
//! refused with the standard exception here (the TCP server in
//! [`super::server`] only moves frames).
//!
//! Numbers are IEEE 754 32-bit floats in two registers; which register
//! holds the high half is the [`WordOrder`] (bytes inside a register are
//! big-endian, as Modbus defines). Units are the rig's: kN, Hz, m/s2, s.

use std::fmt::Write as _;

use tokio_modbus::{ExceptionCode, Request, Response};

/// Which of a float's two registers comes first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WordOrder {
    /// High word first (ABCD), the Modbus convention.
    Big,
    /// Low word first (CDAB), as many PLCs store a REAL.
    Little,
}

impl WordOrder {
    pub fn name(self) -> &'static str {
        match self {
            WordOrder::Big => "big",
            WordOrder::Little => "little",
        }
    }

    /// The two registers of `x`.
    pub fn split(self, x: f32) -> [u16; 2] {
        let b = x.to_bits();
        let (hi, lo) = ((b >> 16) as u16, b as u16);
        match self {
            WordOrder::Big => [hi, lo],
            WordOrder::Little => [lo, hi],
        }
    }

    /// The float in two registers.
    pub fn join(self, w: [u16; 2]) -> f32 {
        let (hi, lo) = match self {
            WordOrder::Big => (w[0], w[1]),
            WordOrder::Little => (w[1], w[0]),
        };
        f32::from_bits((u32::from(hi) << 16) | u32::from(lo))
    }
}

/// How a register (or register pair) reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 32-bit float, two registers.
    Float,
    /// Unsigned 16-bit, one register.
    Word,
}

impl Kind {
    pub fn registers(self) -> u16 {
        match self {
            Kind::Float => 2,
            Kind::Word => 1,
        }
    }
}

/// One entry of the map.
#[derive(Debug, Clone, Copy)]
pub struct Register {
    pub address: u16,
    pub name: &'static str,
    pub kind: Kind,
    pub unit: &'static str,
    pub description: &'static str,
}

/// Input registers (function code 4, read only): what the plant's sensors
/// and telemetry deliver, refreshed every plant tick.
pub mod input {
    pub const SIM_TIME: u16 = 0;
    pub const HOOK_LOAD: u16 = 2;
    pub const SURFACE_ACCELERATION: u16 = 4;
    pub const SURFACE_RMS: u16 = 6;
    pub const WOB: u16 = 8;
    pub const WOB_AGE: u16 = 10;
    pub const DOWNHOLE_RMS: u16 = 12;
    pub const DOWNHOLE_RMS_AGE: u16 = 14;
    pub const APPLIED_AMPLITUDE: u16 = 16;
    pub const APPLIED_FREQUENCY: u16 = 18;
    pub const STATUS: u16 = 20;
    pub const HEARTBEAT_ECHO: u16 = 21;
    pub const REJECTED: u16 = 22;
    /// Registers in all.
    pub const COUNT: u16 = 23;
}

/// Holding registers (function codes 3, 6 and 16): the setpoint and the
/// heartbeat a PLC writes.
pub mod holding {
    pub const ENABLE: u16 = 0;
    pub const AMPLITUDE: u16 = 1;
    pub const FREQUENCY: u16 = 3;
    pub const HEARTBEAT: u16 = 5;
    /// Registers in all.
    pub const COUNT: u16 = 6;
}

/// Bits of the input register `status`.
pub mod status {
    /// `wob` holds a delivered value (telemetry is up).
    pub const WOB_VALID: u16 = 1 << 0;
    /// `downhole_rms` holds a delivered value.
    pub const DOWNHOLE_RMS_VALID: u16 = 1 << 1;
    /// The plant's watchdog holds the vibrator in its safe state.
    pub const WATCHDOG: u16 = 1 << 2;
    /// The plant's last sample: the run is over.
    pub const FINAL: u16 = 1 << 3;
    /// The heartbeat is stale: the device sends no commands.
    pub const HEARTBEAT_STALE: u16 = 1 << 4;
}

pub const INPUTS: &[Register] = &[
    Register {
        address: input::SIM_TIME,
        name: "sim_time",
        kind: Kind::Float,
        unit: "s",
        description: "plant's simulated time",
    },
    Register {
        address: input::HOOK_LOAD,
        name: "hook_load",
        kind: Kind::Float,
        unit: "kN",
        description: "hook load",
    },
    Register {
        address: input::SURFACE_ACCELERATION,
        name: "surface_acceleration",
        kind: Kind::Float,
        unit: "m/s2",
        description: "axial acceleration at the top",
    },
    Register {
        address: input::SURFACE_RMS,
        name: "surface_rms",
        kind: Kind::Float,
        unit: "m/s2",
        description: "its running RMS",
    },
    Register {
        address: input::WOB,
        name: "wob",
        kind: Kind::Float,
        unit: "kN",
        description: "downhole WOB as the telemetry delivered it",
    },
    Register {
        address: input::WOB_AGE,
        name: "wob_age",
        kind: Kind::Float,
        unit: "s",
        description: "age of that WOB",
    },
    Register {
        address: input::DOWNHOLE_RMS,
        name: "downhole_rms",
        kind: Kind::Float,
        unit: "m/s2",
        description: "near-bit running RMS as delivered",
    },
    Register {
        address: input::DOWNHOLE_RMS_AGE,
        name: "downhole_rms_age",
        kind: Kind::Float,
        unit: "s",
        description: "age of that RMS",
    },
    Register {
        address: input::APPLIED_AMPLITUDE,
        name: "applied_amplitude",
        kind: Kind::Float,
        unit: "kN",
        description: "amplitude the vibrator applies now",
    },
    Register {
        address: input::APPLIED_FREQUENCY,
        name: "applied_frequency",
        kind: Kind::Float,
        unit: "Hz",
        description: "frequency the vibrator applies now",
    },
    Register {
        address: input::STATUS,
        name: "status",
        kind: Kind::Word,
        unit: "bits",
        description:
            "1 wob valid, 2 downhole_rms valid, 4 watchdog tripped, 8 run over, 16 heartbeat stale",
    },
    Register {
        address: input::HEARTBEAT_ECHO,
        name: "heartbeat_echo",
        kind: Kind::Word,
        unit: "",
        description: "the last heartbeat the device took",
    },
    Register {
        address: input::REJECTED,
        name: "rejected_writes",
        kind: Kind::Word,
        unit: "",
        description: "setpoint writes refused so far (wraps at 65536)",
    },
];

pub const HOLDINGS: &[Register] = &[
    Register {
        address: holding::ENABLE,
        name: "enable",
        kind: Kind::Word,
        unit: "",
        description: "1 vibrate, 0 no vibration (other values refused)",
    },
    Register {
        address: holding::AMPLITUDE,
        name: "amplitude",
        kind: Kind::Float,
        unit: "kN",
        description: "force amplitude, 0 to the plant's maximum",
    },
    Register {
        address: holding::FREQUENCY,
        name: "frequency",
        kind: Kind::Float,
        unit: "Hz",
        description: "frequency, the plant's minimum to maximum",
    },
    Register {
        address: holding::HEARTBEAT,
        name: "heartbeat",
        kind: Kind::Word,
        unit: "",
        description: "change it at least once per heartbeat timeout",
    },
];

/// The map as a Markdown table (`surfvib modbus-map`, docs/modbus.md).
pub fn markdown(order: WordOrder) -> String {
    let mut s = format!(
        "Floats: IEEE 754 32-bit, two registers, word order {} ({}).\n\n",
        order.name(),
        match order {
            WordOrder::Big => "high word first",
            WordOrder::Little => "low word first",
        }
    );
    for (title, table) in [
        ("Input registers (function code 4)", INPUTS),
        ("Holding registers (function codes 3, 6, 16)", HOLDINGS),
    ] {
        let _ = writeln!(s, "{title}:\n");
        s.push_str("| address | name | type | unit | what |\n|--:|---|---|---|---|\n");
        for r in table {
            let addr = match r.kind {
                Kind::Float => format!("{}-{}", r.address, r.address + 1),
                Kind::Word => r.address.to_string(),
            };
            let ty = match r.kind {
                Kind::Float => "float32",
                Kind::Word => "uint16",
            };
            let _ = writeln!(
                s,
                "| {addr} | `{}` | {ty} | {} | {} |",
                r.name, r.unit, r.description
            );
        }
        s.push('\n');
    }
    s
}

/// What the plant's sample says, in the map's units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sensors {
    pub sim_time_s: f64,
    pub hook_load_kn: f64,
    pub surface_acceleration: f64,
    pub surface_rms: f64,
    pub wob_kn: f64,
    pub wob_age_s: f64,
    pub downhole_rms: f64,
    pub downhole_rms_age_s: f64,
    pub applied_amplitude_kn: f64,
    pub applied_frequency_hz: f64,
    pub status: u16,
}

/// The setpoint as the PLC last wrote it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Written {
    pub enable: bool,
    pub amplitude_kn: f32,
    pub frequency_hz: f32,
    pub heartbeat: u16,
    /// Bumped by every accepted write of enable, amplitude or frequency.
    pub setpoint_version: u64,
    /// Bumped by every accepted write that changes the heartbeat.
    pub heartbeat_version: u64,
}

/// What a setpoint may be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub max_amplitude_kn: f64,
    pub min_frequency_hz: f64,
    pub max_frequency_hz: f64,
}

/// Counters of refused requests, by why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Refusals {
    /// Setpoints out of range, NaN or an enable other than 0/1 (exception 3).
    pub bad_values: u64,
    /// Addresses outside the map or splitting a float (exception 2).
    pub bad_addresses: u64,
    /// Function codes the device does not serve (exception 1).
    pub bad_functions: u64,
    /// Writes from a second client while another holds the write (exception 6).
    pub busy: u64,
}

/// The registers, shared by the server's connections and the controller.
#[derive(Debug, Clone)]
pub struct Bank {
    order: WordOrder,
    limits: Limits,
    inputs: [u16; input::COUNT as usize],
    holdings: [u16; holding::COUNT as usize],
    written: Written,
    pub refusals: Refusals,
    /// The connection that holds the write (the first to write; released
    /// when it disconnects).
    writer: Option<u64>,
}

/// A request's answer: a response or a standard exception.
pub type Answer = Result<Response, ExceptionCode>;

impl Bank {
    /// Setpoint at start: disabled, 0 kN, the lowest frequency.
    pub fn new(order: WordOrder, limits: Limits) -> Bank {
        let mut b = Bank {
            order,
            limits,
            inputs: [0; input::COUNT as usize],
            holdings: [0; holding::COUNT as usize],
            written: Written {
                enable: false,
                amplitude_kn: 0.0,
                frequency_hz: limits.min_frequency_hz as f32,
                heartbeat: 0,
                setpoint_version: 0,
                heartbeat_version: 0,
            },
            refusals: Refusals::default(),
            writer: None,
        };
        b.store_holdings();
        b
    }

    pub fn written(&self) -> Written {
        self.written
    }

    fn store_holdings(&mut self) {
        let w = self.written;
        let o = self.order;
        self.holdings[holding::ENABLE as usize] = u16::from(w.enable);
        let [a, b] = o.split(w.amplitude_kn);
        self.holdings[holding::AMPLITUDE as usize] = a;
        self.holdings[holding::AMPLITUDE as usize + 1] = b;
        let [a, b] = o.split(w.frequency_hz);
        self.holdings[holding::FREQUENCY as usize] = a;
        self.holdings[holding::FREQUENCY as usize + 1] = b;
        self.holdings[holding::HEARTBEAT as usize] = w.heartbeat;
    }

    /// New sensor values (every plant sample).
    pub fn set_sensors(&mut self, s: &Sensors) {
        let floats = [
            (input::SIM_TIME, s.sim_time_s),
            (input::HOOK_LOAD, s.hook_load_kn),
            (input::SURFACE_ACCELERATION, s.surface_acceleration),
            (input::SURFACE_RMS, s.surface_rms),
            (input::WOB, s.wob_kn),
            (input::WOB_AGE, s.wob_age_s),
            (input::DOWNHOLE_RMS, s.downhole_rms),
            (input::DOWNHOLE_RMS_AGE, s.downhole_rms_age_s),
            (input::APPLIED_AMPLITUDE, s.applied_amplitude_kn),
            (input::APPLIED_FREQUENCY, s.applied_frequency_hz),
        ];
        for (addr, x) in floats {
            let [a, b] = self.order.split(x as f32);
            self.inputs[addr as usize] = a;
            self.inputs[addr as usize + 1] = b;
        }
        self.inputs[input::STATUS as usize] = s.status;
        self.inputs[input::HEARTBEAT_ECHO as usize] = self.written.heartbeat;
        self.inputs[input::REJECTED as usize] = self.refusals.bad_values as u16;
    }

    /// A connection closed: it no longer holds the write.
    pub fn disconnected(&mut self, conn: u64) {
        if self.writer == Some(conn) {
            self.writer = None;
        }
    }

    /// Answers one request from connection `conn`.
    pub fn handle(&mut self, conn: u64, req: &Request<'_>) -> Answer {
        let answer = match req {
            Request::ReadInputRegisters(addr, qty) => {
                read(&self.inputs, *addr, *qty).map(Response::ReadInputRegisters)
            }
            Request::ReadHoldingRegisters(addr, qty) => {
                read(&self.holdings, *addr, *qty).map(Response::ReadHoldingRegisters)
            }
            Request::WriteSingleRegister(addr, word) => self
                .write(conn, *addr, &[*word])
                .map(|()| Response::WriteSingleRegister(*addr, *word)),
            Request::WriteMultipleRegisters(addr, words) => self
                .write(conn, *addr, words)
                .map(|()| Response::WriteMultipleRegisters(*addr, words.len() as u16)),
            _ => Err(ExceptionCode::IllegalFunction),
        };
        if let Err(e) = answer {
            match e {
                ExceptionCode::IllegalFunction => self.refusals.bad_functions += 1,
                ExceptionCode::IllegalDataAddress => self.refusals.bad_addresses += 1,
                ExceptionCode::IllegalDataValue => self.refusals.bad_values += 1,
                ExceptionCode::ServerDeviceBusy => self.refusals.busy += 1,
                _ => {}
            }
            self.inputs[input::REJECTED as usize] = self.refusals.bad_values as u16;
        }
        answer
    }

    /// Writes holding registers from `addr`: all or nothing, a float only
    /// whole, every value checked before any is taken.
    fn write(&mut self, conn: u64, addr: u16, words: &[u16]) -> Result<(), ExceptionCode> {
        let end = usize::from(addr) + words.len();
        if words.is_empty() || end > usize::from(holding::COUNT) {
            return Err(ExceptionCode::IllegalDataAddress);
        }
        let splits = |reg: u16| {
            (addr > reg && addr < reg + 2) || (end > usize::from(reg) && end < usize::from(reg) + 2)
        };
        if splits(holding::AMPLITUDE) || splits(holding::FREQUENCY) {
            return Err(ExceptionCode::IllegalDataAddress);
        }
        match self.writer {
            Some(w) if w != conn => return Err(ExceptionCode::ServerDeviceBusy),
            _ => {}
        }
        let mut regs = self.holdings;
        regs[usize::from(addr)..end].copy_from_slice(words);
        let touches = |reg: u16| usize::from(addr) <= usize::from(reg) && usize::from(reg) < end;
        let o = self.order;
        let enable = match regs[holding::ENABLE as usize] {
            0 => false,
            1 => true,
            _ => return Err(ExceptionCode::IllegalDataValue),
        };
        let pair = |r: u16| [regs[r as usize], regs[r as usize + 1]];
        let amplitude = o.join(pair(holding::AMPLITUDE));
        let frequency = o.join(pair(holding::FREQUENCY));
        let l = self.limits;
        let a_ok =
            amplitude.is_finite() && (0.0..=l.max_amplitude_kn).contains(&f64::from(amplitude));
        let f_ok = frequency.is_finite()
            && (l.min_frequency_hz..=l.max_frequency_hz).contains(&f64::from(frequency));
        if (touches(holding::AMPLITUDE) && !a_ok) || (touches(holding::FREQUENCY) && !f_ok) {
            return Err(ExceptionCode::IllegalDataValue);
        }
        self.writer = Some(conn);
        self.holdings = regs;
        let w = &mut self.written;
        if touches(holding::ENABLE) || touches(holding::AMPLITUDE) || touches(holding::FREQUENCY) {
            w.enable = enable;
            w.amplitude_kn = amplitude;
            w.frequency_hz = frequency;
            w.setpoint_version += 1;
        }
        let beat = regs[holding::HEARTBEAT as usize];
        if touches(holding::HEARTBEAT) && beat != w.heartbeat {
            w.heartbeat = beat;
            w.heartbeat_version += 1;
        }
        Ok(())
    }
}

/// `qty` registers from `addr`, or the standard exception: 0 or more than
/// 125 registers is an illegal value, past the end an illegal address.
fn read(regs: &[u16], addr: u16, qty: u16) -> Result<Vec<u16>, ExceptionCode> {
    if qty == 0 || qty > 125 {
        return Err(ExceptionCode::IllegalDataValue);
    }
    let end = usize::from(addr) + usize::from(qty);
    if end > regs.len() {
        return Err(ExceptionCode::IllegalDataAddress);
    }
    Ok(regs[usize::from(addr)..end].to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;

    const LIMITS: Limits = Limits {
        max_amplitude_kn: 50.0,
        min_frequency_hz: 0.5,
        max_frequency_hz: 40.0,
    };

    fn floats(order: WordOrder, xs: &[f32]) -> Vec<u16> {
        xs.iter().flat_map(|&x| order.split(x)).collect()
    }

    #[test]
    fn word_orders_round_trip_and_differ() {
        for o in [WordOrder::Big, WordOrder::Little] {
            for x in [0.0f32, -1.5, 20.0, f32::MAX, 1e-30] {
                assert_eq!(o.join(o.split(x)).to_bits(), x.to_bits());
            }
        }
        assert_eq!(WordOrder::Big.split(1.0), [0x3f80, 0x0000]);
        assert_eq!(WordOrder::Little.split(1.0), [0x0000, 0x3f80]);
    }

    #[test]
    fn the_map_tables_cover_the_registers_without_overlap() {
        for (table, count) in [(INPUTS, input::COUNT), (HOLDINGS, holding::COUNT)] {
            let mut next = 0;
            for r in table {
                assert_eq!(r.address, next, "{} starts where the last ended", r.name);
                next += r.kind.registers();
            }
            assert_eq!(next, count);
        }
        let md = markdown(WordOrder::Big);
        assert!(md.contains("| 1-2 | `amplitude` | float32 | kN |"), "{md}");
    }

    #[test]
    fn a_setpoint_write_is_taken_whole_and_read_back() {
        let mut b = Bank::new(WordOrder::Little, LIMITS);
        let mut words = vec![1];
        words.extend(floats(WordOrder::Little, &[20.0, 10.0]));
        words.push(7);
        let req = Request::WriteMultipleRegisters(0, Cow::Owned(words.clone()));
        assert_eq!(
            b.handle(1, &req),
            Ok(Response::WriteMultipleRegisters(0, 6))
        );
        let w = b.written();
        assert!(w.enable && w.amplitude_kn == 20.0 && w.frequency_hz == 10.0 && w.heartbeat == 7);
        assert_eq!((w.setpoint_version, w.heartbeat_version), (1, 1));
        let read = b.handle(2, &Request::ReadHoldingRegisters(0, 6));
        assert_eq!(read, Ok(Response::ReadHoldingRegisters(words)));
        // The same heartbeat again is not a beat.
        b.handle(1, &Request::WriteSingleRegister(holding::HEARTBEAT, 7))
            .unwrap();
        assert_eq!(b.written().heartbeat_version, 1);
    }

    #[test]
    fn bad_values_addresses_and_functions_get_the_standard_exceptions() {
        let mut b = Bank::new(WordOrder::Big, LIMITS);
        let before = b.written();
        let w = |addr, xs: &[f32]| {
            Request::WriteMultipleRegisters(addr, Cow::Owned(floats(WordOrder::Big, xs)))
        };
        for (req, code) in [
            (
                w(holding::AMPLITUDE, &[f32::NAN]),
                ExceptionCode::IllegalDataValue,
            ),
            (
                w(holding::AMPLITUDE, &[51.0]),
                ExceptionCode::IllegalDataValue,
            ),
            (
                w(holding::AMPLITUDE, &[-1.0]),
                ExceptionCode::IllegalDataValue,
            ),
            (
                w(holding::FREQUENCY, &[0.1]),
                ExceptionCode::IllegalDataValue,
            ),
            (
                w(holding::FREQUENCY, &[f32::INFINITY]),
                ExceptionCode::IllegalDataValue,
            ),
            (
                Request::WriteSingleRegister(holding::ENABLE, 2),
                ExceptionCode::IllegalDataValue,
            ),
            (
                Request::WriteSingleRegister(holding::AMPLITUDE, 0),
                ExceptionCode::IllegalDataAddress,
            ),
            (
                Request::WriteSingleRegister(holding::FREQUENCY + 1, 0),
                ExceptionCode::IllegalDataAddress,
            ),
            (
                Request::WriteSingleRegister(holding::COUNT, 0),
                ExceptionCode::IllegalDataAddress,
            ),
            (
                Request::ReadInputRegisters(input::COUNT - 1, 2),
                ExceptionCode::IllegalDataAddress,
            ),
            (
                Request::ReadHoldingRegisters(0, 0),
                ExceptionCode::IllegalDataValue,
            ),
            (Request::ReadCoils(0, 1), ExceptionCode::IllegalFunction),
            (
                Request::WriteSingleCoil(0, true),
                ExceptionCode::IllegalFunction,
            ),
        ] {
            assert_eq!(b.handle(1, &req), Err(code), "{req:?}");
        }
        assert_eq!(b.written(), before, "a refused write changes nothing");
        assert_eq!(
            b.refusals,
            Refusals {
                bad_values: 7,
                bad_addresses: 4,
                bad_functions: 2,
                busy: 0
            }
        );
        b.set_sensors(&Sensors::default());
        let r = b.handle(1, &Request::ReadInputRegisters(input::REJECTED, 1));
        assert_eq!(r, Ok(Response::ReadInputRegisters(vec![7])));
    }

    #[test]
    fn one_client_writes_others_read_until_it_disconnects() {
        let mut b = Bank::new(WordOrder::Big, LIMITS);
        b.handle(1, &Request::WriteSingleRegister(holding::HEARTBEAT, 1))
            .unwrap();
        let second = Request::WriteSingleRegister(holding::HEARTBEAT, 2);
        assert_eq!(b.handle(2, &second), Err(ExceptionCode::ServerDeviceBusy));
        assert!(b.handle(2, &Request::ReadHoldingRegisters(0, 6)).is_ok());
        b.disconnected(1);
        assert!(b.handle(2, &second).is_ok());
        assert_eq!(b.refusals.busy, 1);
    }

    #[test]
    fn sensors_read_as_floats_in_the_word_order() {
        let mut b = Bank::new(WordOrder::Little, LIMITS);
        b.set_sensors(&Sensors {
            wob_kn: 85.25,
            status: status::WOB_VALID,
            ..Sensors::default()
        });
        let Ok(Response::ReadInputRegisters(r)) =
            b.handle(1, &Request::ReadInputRegisters(input::WOB, 2))
        else {
            panic!("read refused");
        };
        assert_eq!(WordOrder::Little.join([r[0], r[1]]), 85.25);
        let s = b.handle(1, &Request::ReadInputRegisters(input::STATUS, 1));
        assert_eq!(s, Ok(Response::ReadInputRegisters(vec![status::WOB_VALID])));
    }
}
