//! Pure physics: no I/O, no clocks, no processes.

pub mod trajectory;
