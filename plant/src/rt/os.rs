//! Real-time privileges: memory locking, SCHED_FIFO, CPU affinity and a
//! bound on the CPUs' wake-up latency (PM QoS).
//!
//! Each is asked for and the outcome reported in plain words; none is
//! required (a container or an unprivileged user gets a working, noisier
//! plant, and says so).

/// Stack size of the plant's own threads (tick loop, recorder), bytes.
/// `mlockall` faults in and locks every page of a thread's stack mapping, so
/// Rust's default of 2 MiB per thread is 2 MiB of resident memory each;
/// neither thread recurses or keeps large values on its stack (the model,
/// the queues and zstd's contexts live on the heap).
pub const THREAD_STACK_BYTES: usize = 1 << 20;

/// The tick thread's timer slack, ns (the kernel's default is 50 us).
pub const TIMER_SLACK_NS: libc::c_ulong = 1_000;

/// The kernel's PM QoS interface for the CPUs' wake-up latency: while a
/// process holds it open with a bound written to it, no idle CPU enters a
/// state slower to leave than the bound (the lowest bound held wins).
pub const WAKE_LATENCY_DEVICE: &str = "/dev/cpu_dma_latency";

/// Where the kernel names its cpuidle driver. The PM QoS bound is read
/// only by a cpuidle governor choosing an idle state: a kernel with no
/// driver (`none`; many VM guests) halts an idle CPU whatever the bound.
pub const CPUIDLE_DRIVER_FILE: &str = "/sys/devices/system/cpu/cpuidle/current_driver";

/// The kernel's cpuidle driver (`acpi_idle`, `intel_idle`, `haltpoll`,
/// ...), `None` when it has none or does not say.
pub fn cpuidle_driver() -> Option<String> {
    cpuidle_driver_in(std::path::Path::new(CPUIDLE_DRIVER_FILE))
}

fn cpuidle_driver_in(file: &std::path::Path) -> Option<String> {
    let name = std::fs::read_to_string(file).ok()?;
    let name = name.trim();
    (!name.is_empty() && name != "none").then(|| name.to_string())
}

/// Largest wake-up latency bound the plant asks for, us (the kernel's own
/// default, no bound, is 2000 s).
pub const MAX_WAKE_LATENCY_US: u32 = 1_000_000;

/// What was asked and what the OS granted.
#[derive(Debug, Default)]
pub struct RtSetup {
    /// One line per request: what was asked and whether it was granted.
    pub lines: Vec<String>,
    pub mlockall: bool,
    pub fifo_priority: Option<i32>,
    pub cpu: Option<usize>,
    /// The CPU wake-up latency bound held (us), until
    /// [`RtSetup::release_wake_latency`]; it stays here for the report.
    pub wake_latency_us: Option<u32>,
    /// The kernel's cpuidle driver, read when a bound was asked for
    /// (`None`: not asked, or the kernel has none and the bound changes
    /// nothing).
    pub cpu_idle_driver: Option<String>,
    wake_latency: Option<WakeLatencyHold>,
}

impl RtSetup {
    /// Nothing asked for, and why, in one line.
    pub fn none(why: impl Into<String>) -> RtSetup {
        RtSetup {
            lines: vec![why.into()],
            ..RtSetup::default()
        }
    }

    /// Ends the wake-up latency request (idle CPUs may halt again); the
    /// process's exit ends it too.
    pub fn release_wake_latency(&mut self) {
        self.wake_latency = None;
    }
}

/// A held PM QoS request: the kernel drops it when the file is closed
/// (also when the process dies).
#[derive(Debug)]
pub struct WakeLatencyHold {
    _device: std::fs::File,
}

/// Asks the kernel, through `device` ([`WAKE_LATENCY_DEVICE`]), that no CPU
/// take longer than `us` to wake while the returned hold lives. The error
/// says why not, in words.
pub fn hold_wake_latency(device: &std::path::Path, us: u32) -> Result<WakeLatencyHold, String> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(device)
        .map_err(|e| format!("{}: {e}", device.display()))?;
    // The device takes the bound as one native-endian s32, in us.
    let bound = i32::try_from(us).map_err(|_| format!("{us} us is more than the kernel takes"))?;
    f.write_all(&bound.to_ne_bytes())
        .map_err(|e| format!("{}: {e}", device.display()))?;
    Ok(WakeLatencyHold { _device: f })
}

/// Locks memory and, for the calling thread, sets a 1 us timer slack,
/// SCHED_FIFO at `fifo` and pins it to `cpu`, and holds a bound of
/// `wake_latency_us` on every CPU's wake-up latency (each when `Some`).
pub fn request(
    lock_memory: bool,
    fifo: Option<i32>,
    cpu: Option<usize>,
    wake_latency_us: Option<u32>,
) -> RtSetup {
    let mut s = RtSetup::default();
    if lock_memory {
        // SAFETY: plain syscall with flag arguments.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        s.mlockall = rc == 0;
        s.lines.push(if rc == 0 {
            "mlockall: memory locked (no page faults on the tick path)".into()
        } else {
            format!(
                "mlockall refused ({}): pages may fault on the tick path",
                last_error()
            )
        });
    }
    if let Some(prio) = fifo {
        let param = libc::sched_param {
            sched_priority: prio,
        };
        // SAFETY: `param` is valid; pthread_self() is the calling thread.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            s.fifo_priority = Some(prio);
            s.lines.push(format!("SCHED_FIFO priority {prio}: granted"));
        } else {
            s.lines.push(format!(
                "SCHED_FIFO priority {prio} refused ({}): running under the normal scheduler",
                std::io::Error::from_raw_os_error(rc)
            ));
        }
    }
    // The kernel lets a normal thread's timed sleeps end up to 50 us late
    // (timer slack) to batch wake-ups; the tick thread's sleeps are its
    // deadlines and, in lockstep, its 20 us naps while it waits for an
    // answer, so 50 us of slack was most of each wait. SCHED_FIFO threads
    // have none; this is for the runs that do not get it.
    // SAFETY: prctl with PR_SET_TIMERSLACK takes a plain integer.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, TIMER_SLACK_NS, 0, 0, 0) };
    s.lines.push(if rc == 0 {
        format!("timer slack: {TIMER_SLACK_NS} ns")
    } else {
        format!(
            "timer slack refused ({}): sleeps may end up to 50 us late",
            last_error()
        )
    });
    if let Some(c) = cpu {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET stays in bounds for c < 1024.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if c < 1024 {
                libc::CPU_SET(c, &mut set);
            }
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc == 0 {
            s.cpu = Some(c);
            s.lines.push(format!("CPU affinity: pinned to CPU {c}"));
        } else {
            s.lines.push(format!(
                "CPU affinity to CPU {c} refused ({})",
                last_error()
            ));
        }
    }
    if let Some(us) = wake_latency_us {
        // A vCPU (or core) that halts between ticks is woken by the next
        // deadline's timer with its caches taken by whatever ran there
        // meanwhile: on this project's 2-vCPU VM every stage of a real-time
        // tick ran 2-10x slower than in lockstep (tick compute p50 7.9 us
        // against 2.3 us, `surfvib bench tick`); with a bound of 0 the idle
        // CPUs poll instead of halting and the same run's p50 was 3.1 us.
        // Only a cpuidle governor reads the bound: a kernel without a
        // cpuidle driver halts idle CPUs all the same, and the line says so.
        // What cyclictest and most real-time set-ups do; it keeps every
        // idle CPU of the machine busy-polling while the run lasts.
        s.cpu_idle_driver = cpuidle_driver();
        match hold_wake_latency(std::path::Path::new(WAKE_LATENCY_DEVICE), us) {
            Ok(hold) => {
                s.wake_latency_us = Some(us);
                s.wake_latency = Some(hold);
                s.lines.push(held_line(us, s.cpu_idle_driver.as_deref()));
            }
            Err(e) => s.lines.push(format!(
                "CPU wake-up latency bound of {us} us refused ({e}): an idle CPU may halt, and a tick after a halt runs with cold caches"
            )),
        }
    }
    s
}

/// The report's line for a held bound of `us`: what it does with the
/// kernel's cpuidle `driver`, and that it does nothing without one.
fn held_line(us: u32, driver: Option<&str>) -> String {
    let held = format!(
        "CPU wake-up latency: at most {us} us while the plant runs ({WAKE_LATENCY_DEVICE})"
    );
    match driver {
        Some(d) if us == 0 => format!("{held}: idle CPUs poll instead of halting (cpuidle driver {d})"),
        Some(d) => format!("{held} (cpuidle driver {d})"),
        None => format!(
            "{held}, but this kernel has no cpuidle driver ({CPUIDLE_DRIVER_FILE}: none), so idle CPUs halt whatever the bound: it changes nothing here"
        ),
    }
}

/// The calling thread under SCHED_BATCH: never preempts a running thread
/// when it wakes (the recorder's polls landing on the tick thread's core
/// took the tick a slice each time in lockstep, where the tick thread is
/// a normal thread), still gets its fair share. Unprivileged; a refusal
/// leaves the thread as it was.
pub fn batch_priority() {
    let _ = set_policy(libc::SCHED_BATCH);
}

/// The calling thread under SCHED_IDLE: a core running only such threads
/// counts as idle, so the scheduler wakes other threads there. False when
/// refused (the thread is as it was).
pub fn idle_priority() -> bool {
    set_policy(libc::SCHED_IDLE)
}

/// The calling thread's policy, one of the unprivileged ones at priority 0.
fn set_policy(policy: libc::c_int) -> bool {
    // SAFETY: a zeroed sched_param is valid (SCHED_BATCH and SCHED_IDLE
    // take priority 0); pthread_self() is the calling thread.
    unsafe {
        let param: libc::sched_param = std::mem::zeroed();
        libc::pthread_setschedparam(libc::pthread_self(), policy, &param) == 0
    }
}

fn last_error() -> std::io::Error {
    std::io::Error::last_os_error()
}

/// Number of CPUs this process may run on.
pub fn cpus() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;
    use std::path::Path;

    #[test]
    fn a_kernel_without_a_cpuidle_driver_is_said_to_ignore_the_bound() {
        let dir = std::env::temp_dir().join(format!("surfvib-cpuidle-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("current_driver");
        for (content, driver) in [
            ("none\n", None),
            ("", None),
            ("haltpoll\n", Some("haltpoll")),
        ] {
            std::fs::write(&file, content).unwrap();
            assert_eq!(cpuidle_driver_in(&file).as_deref(), driver, "{content:?}");
        }
        assert_eq!(cpuidle_driver_in(&dir.join("missing")), None);
        std::fs::remove_dir_all(&dir).unwrap();
        let none = held_line(0, None);
        assert!(
            none.contains("no cpuidle driver") && !none.contains("poll"),
            "{none}"
        );
        let polls = held_line(0, Some("haltpoll"));
        assert!(
            polls.contains("idle CPUs poll instead of halting (cpuidle driver haltpoll)"),
            "{polls}"
        );
        assert!(held_line(5, Some("acpi_idle")).contains("at most 5 us"));
    }

    #[test]
    fn a_wake_latency_device_that_cannot_be_opened_is_named_in_the_refusal() {
        let e = hold_wake_latency(Path::new("/nonexistent/cpu_dma_latency"), 0).unwrap_err();
        assert!(e.contains("/nonexistent/cpu_dma_latency"), "{e}");
    }

    /// The bound the kernel applies now (the lowest one held), us.
    fn current_bound(device: &Path) -> std::io::Result<i32> {
        let mut b = [0u8; 4];
        std::fs::File::open(device)?.read_exact(&mut b)?;
        Ok(i32::from_ne_bytes(b))
    }

    #[test]
    fn a_held_wake_latency_bound_is_the_kernels_while_it_is_held() {
        let device = Path::new(WAKE_LATENCY_DEVICE);
        let hold = match hold_wake_latency(device, 7) {
            Ok(h) => h,
            // Unprivileged (the device is root's): the refusal path is
            // what such a machine gets, and the test above covers it.
            Err(e) => return eprintln!("skipped: {e}"),
        };
        let held = current_bound(device).expect("a device open for writing reads too");
        assert!(
            (0..=7).contains(&held),
            "bound {held} us while 7 us is held"
        );
        drop(hold);
        let mut setup = request(false, None, None, Some(3));
        assert_eq!(setup.wake_latency_us, Some(3), "{:?}", setup.lines);
        assert!(current_bound(device).unwrap() <= 3);
        setup.release_wake_latency();
        assert!(setup.wake_latency.is_none());
    }
}
