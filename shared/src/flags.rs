//! Checks of numeric command-line values shared by every surfvib binary, so
//! that each names the flag, the value and what is allowed in the same words.
//! They live in [`crate::checks`] with the config's checks; this path stays
//! for the binaries that import it.

pub use crate::checks::{at_most, non_negative, positive, shown, DAY_S};
