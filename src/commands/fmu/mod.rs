//! `surfvib fmu [CONFIG] --out FILE.fmu`: the plant model of a config as an
//! FMI 3.0 co-simulation FMU (see the `surfvib-fmu` crate): its
//! `modelDescription.xml`, the FMU library as
//! `binaries/x86_64-linux/surfvib.so`, and the config (and survey) as
//! `resources/`, so the FMU runs the same well as `surfvib simulate CONFIG`.
//!
//! The library is built on its own, so that cargo's feature unification
//! with the rest of the workspace cannot link iceoryx2 into it:
//! `cargo build --release -p surfvib-fmu --target-dir target/fmu` (what
//! .ci/run does) makes `target/fmu/release/libsurfvib_fmu.so`, which is
//! where this command looks first. A library that holds iceoryx2 is refused.

mod zip;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use surfvib_shared::outln;

use crate::error::{CliError, CliResult};
use crate::input::Source;
use zip::Entry;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: Source,
    /// The FMU to write (a `.fmu` file; an existing one is replaced).
    #[arg(long, value_name = "FILE.fmu")]
    pub out: PathBuf,
    /// The FMU's shared library (default: `target/fmu/release/libsurfvib_fmu.so`
    /// of this program's build, as `cargo build --release -p surfvib-fmu
    /// --target-dir target/fmu` makes it, else `libsurfvib_fmu.so` beside
    /// this program).
    #[arg(long, value_name = "SO")]
    pub library: Option<PathBuf>,
}

/// Platform directory of the binary inside the FMU.
const PLATFORM: &str = "x86_64-linux";
/// File name cargo gives the FMU library.
const LIBRARY_FILE: &str = "libsurfvib_fmu.so";

/// How to build the library on its own.
const BUILD_HINT: &str =
    "build it with `cargo build --release -p surfvib-fmu --target-dir target/fmu`";

/// `target/fmu/release/libsurfvib_fmu.so` of the build this program comes
/// from (`target/release/surfvib`), else the library beside it.
fn default_library() -> Option<PathBuf> {
    let dir = std::env::current_exe().ok()?.parent()?.to_path_buf();
    let own = dir.parent()?.join("fmu").join("release").join(LIBRARY_FILE);
    Some(if own.exists() {
        own
    } else {
        dir.join(LIBRARY_FILE)
    })
}

/// The library's bytes, refused if iceoryx2 is linked into it (built
/// together with the workspace, whose features cargo unifies).
fn read_library(path: &Path) -> Result<Vec<u8>, CliError> {
    let so = std::fs::read(path).map_err(|e| {
        CliError::failed(format!(
            "cannot read the FMU library {}: {e} ({BUILD_HINT}, or give --library)",
            path.display()
        ))
    })?;
    if so.windows(8).any(|w| w == b"iceoryx2") {
        return Err(CliError::failed(format!(
            "the FMU library {} links iceoryx2 (it was built together with the workspace): {BUILD_HINT}",
            path.display()
        )));
    }
    Ok(so)
}

pub fn run(args: Args) -> CliResult {
    if args.out.extension().is_none_or(|e| e != "fmu") {
        return Err(CliError::usage(format!(
            "--out {} is not allowed: use a file name ending in .fmu",
            args.out.display()
        )));
    }
    let mut loaded = args.source.load()?;
    // The FMU reads its survey from resources/ under a fixed name.
    if loaded.survey_csv.is_some() {
        loaded.config.well.survey = Some(surfvib_fmu::SURVEY_FILE.into());
    }
    let config = loaded.config_toml();
    let survey = loaded.survey_csv.clone();
    let xml =
        surfvib_fmu::description::model_description(&config, survey.as_deref(), &loaded.origin)
            .map_err(|e| CliError::usage(format!("{}: {e}", loaded.origin)))?;
    let library = match args.library.clone().or_else(default_library) {
        Some(p) => p,
        None => {
            return Err(CliError::failed(
                "cannot find this program's directory: give --library",
            ))
        }
    };
    let so = read_library(&library)?;
    let mut entries = vec![
        Entry {
            name: "modelDescription.xml".into(),
            data: xml.into_bytes(),
        },
        Entry {
            name: format!("binaries/{PLATFORM}/{}.so", surfvib_fmu::MODEL_IDENTIFIER),
            data: so,
        },
        Entry {
            name: format!("resources/{}", surfvib_fmu::CONFIG_FILE),
            data: config.into_bytes(),
        },
    ];
    if let Some(csv) = survey {
        entries.push(Entry {
            name: format!("resources/{}", surfvib_fmu::SURVEY_FILE),
            data: csv.into_bytes(),
        });
    }
    write_atomically(&args.out, &zip::archive(&entries))?;
    outln!(
        "wrote {} (FMI 3.0 co-simulation, well of {}; binaries/{PLATFORM}/{}.so from {})",
        args.out.display(),
        loaded.origin,
        surfvib_fmu::MODEL_IDENTIFIER,
        library.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over
/// `path`: a reader never sees half an FMU.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let tmp = path.with_extension("fmu.tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            CliError::failed(format!("cannot write {}: {e}", path.display()))
        })
}
