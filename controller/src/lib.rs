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
pub mod law;
