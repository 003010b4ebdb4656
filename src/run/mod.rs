//! `surfvib run`: the launcher of a real-time (or lockstep) run.
//!
//! - [`supervise`]: starts the plant and the controller, forwards their logs,
//!   stops them on Ctrl-C, reports a child that died, always reaps;
//! - [`monitor`]: a std thread subscribed to the plant's samples and ground
//!   truth, feeding the live status line;
//! - [`logging`]: `tracing` on stderr, sharing it with the status line;
//! - [`report`]: the merged run report (JSON and text) with the
//!   no-vibration baseline.
//!
//! The command itself (flags, files, baseline) is `commands::run`.

pub mod logging;
pub mod monitor;
pub mod report;
pub mod supervise;

use iceoryx2::prelude::*;
use surfvib_shared::ipc::Instance;

/// After a run: removes what dead nodes of the instance left and, once no
/// node of the instance is alive, the instance's files in /dev/shm (iceoryx2
/// leaves a small `*.global_mgmt` file per prefix). Returns the number of
/// files removed.
pub fn release_shared_memory(instance: &Instance) -> usize {
    instance.remove_stale();
    let mut alive = 0;
    let _ = Node::<ipc::Service>::list(&instance.config(), |state| {
        if let NodeState::<ipc::Service>::Alive(_) = state {
            alive += 1;
        }
        CallbackProgression::Continue
    });
    if alive > 0 {
        return 0;
    }
    let prefix = format!("surfvib_{}_", instance.id());
    let Ok(dir) = std::fs::read_dir("/dev/shm") else {
        return 0;
    };
    let mut removed = 0;
    for entry in dir.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&prefix)) else {
            continue;
        };
        // iceoryx2 puts a 40-hex-digit hash right after the prefix; checking
        // it keeps instance "a" from matching the files of instance "a_b".
        let hashed = rest.len() > 41
            && rest.as_bytes()[..40].iter().all(u8::is_ascii_hexdigit)
            && rest.as_bytes()[40] == b'_';
        if hashed && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}
