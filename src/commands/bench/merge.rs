//! `surfvib bench merge`: not built yet (issue 5).

use crate::error::{CliError, CliResult};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(_args: Args) -> CliResult {
    Err(CliError::failed("bench merge is not built yet (issue 5)"))
}
