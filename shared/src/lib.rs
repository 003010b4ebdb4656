//! # surfvib-shared
//!
//! The contract every surfvib process and report agrees on:
//!
//! - [`config`]: the TOML schema of a run (well, string, fluid, friction, bit,
//!   operation, numerics), parsed with unknown keys rejected and validated once,
//!   with errors that name the field, the value and what is allowed;
//! - [`checks`]: the range checks of config keys, scenario events and
//!   command-line flags, and the number spellings their messages use;
//! - [`grade`]: the vibration grade table (the paper's Table 1, after Baker
//!   Hughes INTEQ) used by the plant, the controller and every report;
//! - [`wire`] (feature `ipc`, on by default): the iceoryx2 payloads between plant and controllers
//!   (`#[repr(C)]`, `ZeroCopySend`, versioned type names);
//! - [`report`]: the plant's, the controller's and the run's reports as
//!   typed structs, written and read with serde;
//! - [`scenario`]: the `[scenario]` section of a config: run mode and
//!   duration, controller, a timeline of events triggered by sim time or bit
//!   depth, the expected outcome; inheritance from a base config file;
//! - [`input_file`]: input files read with a size limit (config, survey,
//!   report), so `/dev/zero` given as a config is refused, not read forever;
//! - [`ipc`] (feature `ipc`): iceoryx2 configuration in code, per-run isolation (instance
//!   prefix), service names, stale-resource clean-up;
//! - [`limits`]: the start-up check of RLIMIT_NOFILE and RLIMIT_AS a run's
//!   processes make, naming the limit that is too small;
//! - [`private_fs`]: files (0600) and directories (0700) only the running
//!   user can read, for everything a run writes;
//! - [`stdio`]: `outln!`, `errln!` and friends, printing that cannot panic
//!   on a closed pipe;
//! - [`vibrator`]: the `[vibrator]` section (every key defaulted): its model
//!   (hydraulic or ideal), the stroke, piston speed, force and power envelope
//!   and the drive limits, with their documented defaults;
//! - [`units`]: the few conversions between SI (used everywhere inside) and the
//!   units people read at the edges (kN, m/h, deg, g).
//!
//! ```
//! use surfvib_shared::{config::Config, grade::Grade};
//! let cfg = Config::paper_default();
//! assert_eq!(cfg.operation.nominal_wob_kn, 60.0);
//! assert_eq!(Grade::from_rms_g(1.2).number(), 2);
//! ```

pub mod checks;
pub mod config;
pub mod flags;
pub mod grade;
pub mod input_file;
#[cfg(feature = "ipc")]
pub mod ipc;
pub mod limits;
pub mod private_fs;
pub mod report;
pub mod scenario;
pub mod stdio;
pub mod units;
pub mod vibrator;
#[cfg(feature = "ipc")]
pub mod wire;
