//! # surfvib-controller
//!
//! Surface-vibrator control laws and the controller process that runs them
//! against the plant over iceoryx2.
//!
//! - [`law`]: the [`law::ControlLaw`] trait and the built-in laws (`fixed`,
//!   `scan`, `adaptive`). Laws see only an [`law::Observation`] (what the
//!   surface sensors and the downhole telemetry delivered, with ages) and
//!   return a [`law::Setpoint`]; they do no I/O and keep no clock, so the same
//!   law runs in the controller process, in offline replay and in tests.
//!   [`law::by_name`] builds one from its name (`--law NAME`), the one factory.
//! - [`runner`]: the per-sample logic of the process (observation, control
//!   schedule in simulated time, commands, counters, latency histogram), free
//!   of iceoryx2 so it is tested in-process.
//! - [`ipc`]: the process's iceoryx2 side: open the plant's services, wait for
//!   samples (busy-poll or event-driven), publish commands, notice a dead plant.
//! - [`modbus`]: the Modbus TCP device (`--law modbus`): a PLC as the
//!   controller, the register map, the server and the heartbeat rules.
pub mod ipc;
pub mod law;
pub mod modbus;
pub mod runner;
