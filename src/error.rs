//! The CLI's two kinds of failure and their exit codes.

use std::process::ExitCode;
use surfvib_shared::errln;

/// A failed command: `Usage` is the user's input (exit 2), `Failed` is the
/// run itself (exit 1).
#[derive(Debug)]
pub enum CliError {
    Usage(String),
    Failed(String),
}

impl CliError {
    pub fn usage(msg: impl std::fmt::Display) -> CliError {
        CliError::Usage(msg.to_string())
    }

    pub fn failed(msg: impl std::fmt::Display) -> CliError {
        CliError::Failed(msg.to_string())
    }

    /// Prints the message once, to stderr, and gives the exit code.
    pub fn report(self) -> ExitCode {
        match self {
            CliError::Usage(m) => {
                errln!("surfvib: error: {m}");
                ExitCode::from(2)
            }
            CliError::Failed(m) => {
                errln!("surfvib: failed: {m}");
                ExitCode::from(1)
            }
        }
    }
}

/// The plant's setup checks the user's input: a problem there is a usage error.
impl From<surfvib_plant::setup::SetupError> for CliError {
    fn from(e: surfvib_plant::setup::SetupError) -> CliError {
        CliError::Usage(e.0)
    }
}

pub type CliResult = Result<std::process::ExitCode, CliError>;
