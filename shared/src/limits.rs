//! Start-up checks of the resource limits a run needs (RLIMIT_NOFILE,
//! RLIMIT_AS), so a process started under `ulimit -n 20` or `ulimit -v
//! 30000` says which limit is too small instead of failing deep inside
//! iceoryx2 (`UnableToCreatePortTag`, a liveness check that cannot open the
//! plant's node files and calls a live plant gone) or aborting on a failed
//! allocation (which Rust cannot catch).
//!
//! The needs are floors with headroom over what was measured on the paper's
//! well (1 ms tick, 2 s runs, `surfvib run --lockstep --duration 1
//! --controller fixed` under `ulimit -n N` / `ulimit -v K` in steps, and
//! `ls /proc/PID/fd | wc -l` during a real-time run):
//!
//! - open files: the plant holds 27 descriptors, the controller 19, the
//!   launcher 17; the smallest `ulimit -n` a run passed at was 28 (at 24 the
//!   controller could not open the plant's node files and called it gone, at
//!   20 the plant failed with `UnableToCreatePortTag`). Need: 64.
//! - address space: the smallest `ulimit -v` a run passed at was 39000 KiB
//!   (the plant; at 37000-38000 it aborted on a failed allocation, at 36000
//!   its tick thread could not be spawned); the controller runs in 8 MiB, the
//!   launcher's own peak (VmPeak) was 16 MiB. Need: 96 MiB, room for larger
//!   models than the paper's. Below about 14 MiB the kernel cannot even
//!   map the executable (SIGSEGV or the loader's error before any code of
//!   ours runs); the launcher, a 13 MB executable, needs about 17 MiB
//!   before its first line runs (below that Rust's runtime aborts on an
//!   allocation, 2026-12-23), which `surfvib run` then checks before it
//!   parses its flags.

/// Descriptors a run's process needs open at once, with headroom.
pub const OPEN_FILES_NEEDED: u64 = 64;
/// Address space a run's process needs, bytes, with headroom.
pub const ADDRESS_SPACE_NEEDED: u64 = 96 << 20;

/// Checks both limits for `program` (its name in the message); raises a
/// soft RLIMIT_NOFILE below the need up to it when the hard limit allows.
pub fn check_run_limits(program: &str) -> Result<(), String> {
    check_open_files(program, OPEN_FILES_NEEDED)?;
    check_address_space(program, ADDRESS_SPACE_NEEDED)
}

fn get(resource: libc::__rlimit_resource_t) -> Option<libc::rlimit> {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes into the struct we own.
    (unsafe { libc::getrlimit(resource, &mut r) } == 0).then_some(r)
}

fn limited(v: libc::rlim_t) -> Option<u64> {
    (v != libc::RLIM_INFINITY).then_some(v)
}

/// Under an address-space limit, has every thread of this process allocate
/// from glibc's one main heap. Otherwise each thread that allocates gets an
/// arena of its own, reserved as 64 MiB of address space whatever it holds,
/// and a launcher's need under `ulimit -v` depended on how many of its
/// post-run threads (plots, the report's copy, the series) first allocated
/// at once: 7 of 20 `surfvib run --lockstep --duration 1` under `ulimit -v
/// 98304` aborted on an allocation, none with one heap. Without a limit the
/// per-thread arenas stay: no lock shared between threads. Call it before
/// any thread is spawned.
pub fn one_heap_under_an_address_space_limit() {
    if get(libc::RLIMIT_AS)
        .and_then(|r| limited(r.rlim_cur))
        .is_some()
    {
        // SAFETY: mallopt only sets an allocator parameter.
        unsafe { libc::mallopt(libc::M_ARENA_MAX, 1) };
    }
}

/// RLIMIT_NOFILE at least `need` (soft raised if the hard limit allows).
pub fn check_open_files(program: &str, need: u64) -> Result<(), String> {
    let Some(r) = get(libc::RLIMIT_NOFILE) else {
        return Ok(()); // cannot tell: let the run say what fails
    };
    let Some(soft) = limited(r.rlim_cur).filter(|&s| s < need) else {
        return Ok(());
    };
    if limited(r.rlim_max).is_none_or(|h| h >= need) {
        let raised = libc::rlimit {
            rlim_cur: need,
            rlim_max: r.rlim_max,
        };
        // SAFETY: setrlimit reads the struct we own.
        if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &raised) } == 0 {
            return Ok(());
        }
    }
    Err(format!(
        "too few open files allowed: RLIMIT_NOFILE (ulimit -n) is {soft} (hard limit {}), \
         {program} needs at least {need} (a run holds about 30 descriptors per process: \
         shared-memory segments, iceoryx2 node files, pipes); raise it with ulimit -n {need}",
        limited(r.rlim_max).map_or("unlimited".to_string(), |h| h.to_string())
    ))
}

/// RLIMIT_AS at least `need` bytes.
pub fn check_address_space(program: &str, need: u64) -> Result<(), String> {
    let Some(soft) = get(libc::RLIMIT_AS).and_then(|r| limited(r.rlim_cur)) else {
        return Ok(());
    };
    if soft >= need {
        return Ok(());
    }
    Err(format!(
        "too little address space allowed: RLIMIT_AS (ulimit -v) is {} KiB, {program} needs \
         at least {} KiB (the model, the recorder's queue, iceoryx2's shared-memory segments \
         and the thread stacks are mapped into it); raise it with ulimit -v {}",
        soft / 1024,
        need / 1024,
        need / 1024
    ))
}
