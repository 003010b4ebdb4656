//! `surfvib modbus-map`: the register map of the Modbus TCP device
//! (`surfvib run --controller modbus`), as docs/modbus.md shows it.

use std::process::ExitCode;

use surfvib_controller::modbus::map::{self, WordOrder};

use super::run::WordOrderArg;
use crate::error::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Word order of the 32-bit floats, as given to --modbus-word-order.
    #[arg(long, value_enum, default_value_t = WordOrderArg::Big)]
    pub word_order: WordOrderArg,
}

pub fn run(args: Args) -> CliResult {
    let order = match args.word_order {
        WordOrderArg::Big => WordOrder::Big,
        WordOrderArg::Little => WordOrder::Little,
    };
    print!("{}", map::markdown(order));
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/modbus.md shows the map the device serves, word for word.
    #[test]
    fn the_docs_show_the_map_the_device_serves() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/modbus.md");
        let doc = std::fs::read_to_string(path).expect("docs/modbus.md is readable");
        let table = map::markdown(WordOrder::Big);
        assert!(
            doc.contains(&table),
            "docs/modbus.md does not show `surfvib modbus-map`'s output; paste it again:\n{table}"
        );
    }
}
