//! End-to-end tests of the `surfvib` CLI.
