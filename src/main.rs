//! surfvib command-line interface.
fn main() {}
