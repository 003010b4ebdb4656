//! One module per subcommand.

pub mod bench;
pub mod check;
pub mod export;
pub mod fmu;
pub mod friction;
pub mod modbus_map;
pub mod replay;
pub mod run;
pub mod simulate;
pub mod sweep;
pub mod validate;
