//! The Modbus TCP row of the latency bench: the bench end is the device
//! exactly as `surfvib-controller --law modbus` runs it (its register bank
//! behind the tokio-modbus server thread), the peer a PLC that busy-polls
//! the input registers and writes the setpoint and heartbeat in one
//! function-16 request.
//!
//! Registers carry no clock, so neither end can stamp a message for the
//! other: exchange `k` travels as `sim_time = k` (exact in a 32-bit float
//! up to 2^24) and heartbeat `k mod 65536`, and each end keeps its own
//! times; the bench joins them by `k` (see [`super::Transport::carries_clocks`]).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use surfvib_controller::modbus::map::{self, holding, input, status, Bank, Limits, WordOrder};
use surfvib_controller::modbus::server::{self, lock, SharedBank};
use surfvib_plant::rt::clock::now_ns;
use surfvib_shared::wire::{Command, PlantSample, FLAG_FINAL, PROTOCOL_VERSION};
use tokio_modbus::client::sync::{self as modbus_sync, Reader, Writer};

use super::transport::{ControllerEnd, PlantEnd, PEER_TIMEOUT};

const ORDER: WordOrder = WordOrder::Big;
/// What the bench's commands stay inside (its samples ask 20 kN at 10 Hz).
const LIMITS: Limits = Limits {
    max_amplitude_kn: 50.0,
    min_frequency_hz: 0.5,
    max_frequency_hz: 40.0,
};

/// The device end, in the bench process.
pub struct Device {
    bank: SharedBank,
    server: server::Running,
    /// The server's clock of the last accepted setpoint write, ns.
    last_write_ns: Arc<AtomicU64>,
    seen_write_ns: u64,
    /// The last sample sent: its exchange number and send time.
    last: (u64, u64),
}

impl Device {
    /// Serves the bank on a loopback port the OS picks.
    pub fn open() -> Result<Device, String> {
        let mut registers = Bank::new(ORDER, LIMITS);
        // Not sample 0 before it is sent: the peer waits for sim_time 0.
        registers.set_sensors(&map::Sensors {
            sim_time_s: -1.0,
            ..map::Sensors::default()
        });
        let bank: SharedBank = Arc::new(Mutex::new(registers));
        let server = server::start(SocketAddr::from(([127, 0, 0, 1], 0)), bank.clone())
            .map_err(|e| format!("modbus server: {e}"))?;
        Ok(Device {
            bank,
            last_write_ns: server.last_write_ns.clone(),
            server,
            seen_write_ns: 0,
            last: (0, 0),
        })
    }

    pub fn port(&self) -> u16 {
        self.server.addr.port()
    }
}

impl PlantEnd for Device {
    fn send(&mut self, s: &PlantSample) -> Result<(), String> {
        self.last = (s.tick, s.send_time_ns);
        let final_bit = if s.flags & FLAG_FINAL != 0 {
            status::FINAL
        } else {
            0
        };
        lock(&self.bank).set_sensors(&map::Sensors {
            sim_time_s: s.tick as f64,
            applied_amplitude_kn: s.applied_amplitude_n / 1e3,
            applied_frequency_hz: s.applied_frequency_hz,
            status: final_bit,
            ..map::Sensors::default()
        });
        Ok(())
    }

    /// Polls the server's write clock (an atomic: the connection thread
    /// never waits for the bench), then reads the setpoint. Each poll
    /// yields: the server thread often shares this thread's CPU (with
    /// `--rt` it is pinned there, under the same SCHED_FIFO priority), and a
    /// thread spinning without yielding kept it off that CPU. With `--rt`
    /// the write never came and the bench failed after 10 s; under the
    /// normal scheduler the server waited for the spinner's time slice
    /// (round trips of 3-7 ms from p90 on, against 0.1 ms yielding).
    fn receive(&mut self) -> Result<Command, String> {
        let deadline = now_ns() + PEER_TIMEOUT.as_nanos() as u64;
        loop {
            let at = self.last_write_ns.load(Ordering::Acquire);
            if at != self.seen_write_ns {
                self.seen_write_ns = at;
                break;
            }
            if now_ns() > deadline {
                return Err(format!(
                    "no setpoint write within {PEER_TIMEOUT:?} of sample {}",
                    self.last.0
                ));
            }
            std::thread::yield_now();
        }
        let w = lock(&self.bank).written();
        let (k, sent) = self.last;
        // The heartbeat is k mod 65536: the exchange it answers is the
        // newest one with those low bits.
        let behind = (k as u16).wrapping_sub(w.heartbeat);
        Ok(Command {
            protocol_version: PROTOCOL_VERSION,
            enable: u32::from(w.enable),
            seq: k + 1,
            answers_tick: k.wrapping_sub(u64::from(behind)),
            amplitude_n: f64::from(w.amplitude_kn) * 1e3,
            frequency_hz: f64::from(w.frequency_hz),
            send_time_ns: 0,
            sample_send_time_ns: sent,
        })
    }
}

/// The PLC end, in the peer process.
pub struct Plc {
    ctx: modbus_sync::Context,
    next: u64,
}

impl Plc {
    pub fn connect(port: &str) -> Result<Plc, String> {
        let port: u16 = port
            .parse()
            .map_err(|_| format!("modbus: {port:?} is not a port"))?;
        let addr = SocketAddr::from(([127, 0, 0, 1], port));
        let ctx = modbus_sync::tcp::connect_with_timeout(addr, Some(PEER_TIMEOUT))
            .map_err(|e| format!("modbus connect to {addr}: {e}"))?;
        Ok(Plc { ctx, next: 0 })
    }
}

impl ControllerEnd for Plc {
    /// Polls the input registers until sample `next` is there; the sample
    /// it returns carries no send time (the bench has it).
    fn receive(&mut self) -> Result<PlantSample, String> {
        let deadline = now_ns() + PEER_TIMEOUT.as_nanos() as u64;
        loop {
            let regs = self
                .ctx
                .read_input_registers(0, input::COUNT)
                .map_err(|e| format!("modbus read: {e}"))?
                .map_err(|e| format!("modbus read refused: {e:?}"))?;
            let word = |a: u16| regs[usize::from(a)];
            let pair = |a: u16| [word(a), word(a + 1)];
            let k = ORDER.join(pair(input::SIM_TIME));
            if k == self.next as f32 {
                let tick = self.next;
                self.next += 1;
                let last = word(input::STATUS) & status::FINAL != 0;
                return Ok(PlantSample {
                    protocol_version: PROTOCOL_VERSION,
                    flags: if last { FLAG_FINAL } else { 0 },
                    tick,
                    applied_amplitude_n: f64::from(ORDER.join(pair(input::APPLIED_AMPLITUDE)))
                        * 1e3,
                    applied_frequency_hz: f64::from(ORDER.join(pair(input::APPLIED_FREQUENCY))),
                    ..PlantSample::default()
                });
            }
            if now_ns() > deadline {
                return Err(format!(
                    "sample {} not in the registers within {PEER_TIMEOUT:?}",
                    self.next
                ));
            }
        }
    }

    /// Enable, amplitude, frequency and heartbeat in one request.
    fn send(&mut self, c: &Command) -> Result<(), String> {
        let mut words = [0u16; holding::COUNT as usize];
        words[usize::from(holding::ENABLE)] = c.enable as u16;
        let a = ORDER.split((c.amplitude_n / 1e3) as f32);
        let f = ORDER.split(c.frequency_hz as f32);
        words[usize::from(holding::AMPLITUDE)..][..2].copy_from_slice(&a);
        words[usize::from(holding::FREQUENCY)..][..2].copy_from_slice(&f);
        words[usize::from(holding::HEARTBEAT)] = c.answers_tick as u16;
        self.ctx
            .write_multiple_registers(0, &words)
            .map_err(|e| format!("modbus write: {e}"))?
            .map_err(|e| format!("modbus write refused: {e:?}"))
    }
}
