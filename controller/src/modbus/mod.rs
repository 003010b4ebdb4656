//! The Modbus TCP device: a PLC (or anything that speaks Modbus TCP) is
//! the controller. `surfvib-controller --law modbus --modbus-listen ADDR`
//! serves the plant's sensor values as input registers and takes the
//! vibrator setpoint and a heartbeat in holding registers ([`map`]); at
//! each control step it commands what the PLC last wrote.
//!
//! Unlike the built-in laws this "law" does I/O and follows the wall
//! clock, so it runs in real time only (a lockstep plant would wait on a
//! PLC that does not know it is being waited for). The safety rules:
//!
//! - before the first heartbeat (no PLC yet) it commands no vibration;
//! - once a heartbeat came, a heartbeat older than the timeout stops the
//!   commands, so the plant's watchdog puts the vibrator in its safe state
//!   and counts the trip, as for any controller that dies; a fresh
//!   heartbeat resumes them;
//! - a setpoint out of range or NaN is refused with exception 3 and the
//!   previous one stays (see [`map::Bank`] for the other exceptions).

pub mod map;
pub mod server;

use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

use hdrhistogram::Histogram;
use surfvib_shared::report::controller::ModbusReport;
use surfvib_shared::units::{kn_to_n, n_to_kn};
use surfvib_shared::wire::PlantSettings;

use crate::ipc::monotonic_ns;
use crate::law::{ControlLaw, Observation, Setpoint};
use crate::runner::percentiles_us;
use map::{status, Bank, Limits, Sensors, WordOrder};
use server::{lock, SharedBank};

/// What the device counts beside the bank's refusals.
#[derive(Debug, Clone)]
struct Counts {
    steps_before_first_heartbeat: u64,
    steps_heartbeat_stale: u64,
    heartbeat_losses: u64,
    /// A setpoint register write to the command that carries it.
    write_to_command_ns: Histogram<u64>,
    /// A setpoint register write to the plant's first sample that says it
    /// applied the command carrying it (the plant sends that sample right
    /// after the tick that applied it).
    write_to_applied_ns: Histogram<u64>,
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 100_000_000_000, 3).expect("constant histogram bounds are valid")
}

/// The device: its server and what it counted, shared with its law.
pub struct Device {
    bank: SharedBank,
    server: server::Running,
    counts: Arc<Mutex<Counts>>,
    order: WordOrder,
    heartbeat_timeout_s: f64,
}

/// The control-law side of the device, run by the [`crate::runner::Runner`].
pub struct ModbusLaw {
    bank: SharedBank,
    counts: Arc<Mutex<Counts>>,
    last_write_ns: Arc<std::sync::atomic::AtomicU64>,
    heartbeat_timeout_ns: u64,
    beat_version: u64,
    last_beat_ns: Option<u64>,
    stale: bool,
    setpoint_version: u64,
    /// Commands answered so far: the runner numbers them the same way.
    answers: u64,
    /// The newest write's command not yet seen applied: (its seq, the
    /// write's time, ns).
    pending: Option<(u64, u64)>,
}

impl Device {
    /// Binds `listen` and starts serving, with the setpoint limits of the
    /// plant's settings.
    pub fn start(
        listen: SocketAddr,
        order: WordOrder,
        heartbeat_timeout_s: f64,
        plant: &PlantSettings,
    ) -> std::io::Result<(Device, ModbusLaw)> {
        let limits = Limits {
            max_amplitude_kn: n_to_kn(plant.max_amplitude_n),
            min_frequency_hz: plant.min_frequency_hz,
            max_frequency_hz: plant.max_frequency_hz,
        };
        let bank: SharedBank = Arc::new(Mutex::new(Bank::new(order, limits)));
        let server = server::start(listen, bank.clone())?;
        let counts = Arc::new(Mutex::new(Counts {
            steps_before_first_heartbeat: 0,
            steps_heartbeat_stale: 0,
            heartbeat_losses: 0,
            write_to_command_ns: histogram(),
            write_to_applied_ns: histogram(),
        }));
        let law = ModbusLaw {
            bank: bank.clone(),
            counts: counts.clone(),
            last_write_ns: server.last_write_ns.clone(),
            heartbeat_timeout_ns: (heartbeat_timeout_s * 1e9) as u64,
            beat_version: 0,
            last_beat_ns: None,
            stale: false,
            setpoint_version: 0,
            answers: 0,
            pending: None,
        };
        Ok((
            Device {
                bank,
                server,
                counts,
                order,
                heartbeat_timeout_s,
            },
            law,
        ))
    }

    /// The address it listens on (the port the OS chose for `:0`).
    pub fn addr(&self) -> SocketAddr {
        self.server.addr
    }

    /// Stops the server and reports.
    pub fn finish(self) -> ModbusReport {
        let addr = self.server.addr;
        self.server.stop();
        let bank = lock(&self.bank);
        let counts = self.counts.lock().unwrap_or_else(|p| p.into_inner());
        let written = bank.written();
        ModbusReport {
            listen: addr.to_string(),
            word_order: self.order.name().into(),
            heartbeat_timeout_s: self.heartbeat_timeout_s,
            setpoint_writes: written.setpoint_version,
            heartbeats: written.heartbeat_version,
            rejected_values: bank.refusals.bad_values,
            rejected_addresses: bank.refusals.bad_addresses,
            rejected_functions: bank.refusals.bad_functions,
            rejected_busy: bank.refusals.busy,
            steps_before_first_heartbeat: counts.steps_before_first_heartbeat,
            steps_heartbeat_stale: counts.steps_heartbeat_stale,
            heartbeat_losses: counts.heartbeat_losses,
            write_to_command_us: percentiles_us(&counts.write_to_command_ns),
            write_to_applied_us: percentiles_us(&counts.write_to_applied_ns),
        }
    }
}

impl ControlLaw for ModbusLaw {
    fn name(&self) -> &'static str {
        "modbus"
    }

    fn update(&mut self, obs: &Observation) -> Setpoint {
        self.decide(obs).unwrap_or_default()
    }

    fn decide(&mut self, _obs: &Observation) -> Option<Setpoint> {
        let now = monotonic_ns();
        let written = lock(&self.bank).written();
        if written.heartbeat_version != self.beat_version {
            self.beat_version = written.heartbeat_version;
            self.last_beat_ns = Some(now);
        }
        let mut counts = self.counts.lock().unwrap_or_else(|p| p.into_inner());
        let Some(beat) = self.last_beat_ns else {
            counts.steps_before_first_heartbeat += 1;
            self.answers += 1;
            return Some(Setpoint::default());
        };
        if now.saturating_sub(beat) > self.heartbeat_timeout_ns {
            if !self.stale {
                counts.heartbeat_losses += 1;
            }
            self.stale = true;
            counts.steps_heartbeat_stale += 1;
            return None;
        }
        self.stale = false;
        self.answers += 1;
        if written.setpoint_version != self.setpoint_version {
            self.setpoint_version = written.setpoint_version;
            let at = self.last_write_ns.load(Ordering::Acquire);
            counts
                .write_to_command_ns
                .saturating_record(now.saturating_sub(at).max(1));
            self.pending = Some((self.answers, at));
        }
        Some(Setpoint {
            amplitude_n: kn_to_n(f64::from(written.amplitude_kn)),
            frequency_hz: f64::from(written.frequency_hz),
            enable: written.enable,
        })
    }

    fn observe(&mut self, obs: &Observation, last: bool) {
        if let Some((seq, at)) = self.pending {
            if obs.last_command_seq >= seq {
                self.pending = None;
                let mut counts = self.counts.lock().unwrap_or_else(|p| p.into_inner());
                counts
                    .write_to_applied_ns
                    .saturating_record(obs.sent_ns.saturating_sub(at).max(1));
            }
        }
        let mut bits = 0;
        for (on, bit) in [
            (obs.wob.valid, status::WOB_VALID),
            (obs.downhole_rms.valid, status::DOWNHOLE_RMS_VALID),
            (obs.watchdog_tripped, status::WATCHDOG),
            (last, status::FINAL),
            (self.stale, status::HEARTBEAT_STALE),
        ] {
            if on {
                bits |= bit;
            }
        }
        lock(&self.bank).set_sensors(&Sensors {
            sim_time_s: obs.time_s,
            hook_load_kn: n_to_kn(obs.hook_load_n),
            surface_acceleration: obs.surface_accel_m_s2,
            surface_rms: obs.surface_rms_m_s2,
            wob_kn: n_to_kn(obs.wob.value),
            wob_age_s: obs.wob.age_s,
            downhole_rms: obs.downhole_rms.value,
            downhole_rms_age_s: obs.downhole_rms.age_s,
            applied_amplitude_kn: n_to_kn(obs.applied_amplitude_n),
            applied_frequency_hz: obs.applied_frequency_hz,
            status: bits,
        });
    }
}
