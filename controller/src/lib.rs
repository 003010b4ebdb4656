//! # surfvib-controller
//!
//! Surface-vibrator control laws and, later, the controller process that runs
//! them against the plant over iceoryx2. This crate is deliberately thin until
//! the real-time work (issue 3) lands: it holds nothing that is not used.
