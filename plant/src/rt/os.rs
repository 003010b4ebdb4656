//! Real-time privileges: memory locking, SCHED_FIFO and CPU affinity.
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

/// What was asked and what the OS granted.
#[derive(Debug, Clone, Default)]
pub struct RtSetup {
    /// One line per request: what was asked and whether it was granted.
    pub lines: Vec<String>,
    pub mlockall: bool,
    pub fifo_priority: Option<i32>,
    pub cpu: Option<usize>,
}

/// Locks memory and, for the calling thread, sets a 1 us timer slack,
/// SCHED_FIFO at `fifo` and pins it to `cpu` (each when `Some`).
pub fn request(lock_memory: bool, fifo: Option<i32>, cpu: Option<usize>) -> RtSetup {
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
    s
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
