//! The launcher's own look at a run, for the live status line: a dedicated
//! std thread subscribes to the plant's `Samples` and `GroundTruth` services
//! (iceoryx2 ports are not `Send`, and iceoryx2 has no async API) and hands
//! the newest values to the tokio side through a `watch` channel.
//!
//! The thread polls at [`POLL`], reading everything queued and keeping the
//! newest: it never competes with the controller for the samples (every
//! subscriber has its own queue) and never slows the plant (safe overflow).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use surfvib_shared::ipc::{Instance, Service};
use surfvib_shared::units::{m_per_s2_to_g, n_to_kn};
use surfvib_shared::wire::{GroundTruth, PlantSample};
use tokio::sync::watch;

/// How often the thread looks at the services.
pub const POLL: Duration = Duration::from_millis(100);
/// How long it waits for the plant's services to appear.
const OPEN_TIMEOUT: Duration = Duration::from_secs(10);

/// What the status line shows.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Status {
    pub sim_time_s: f64,
    /// True WOB (ground truth), kN.
    pub wob_kn: f64,
    /// Largest running RMS along the string, g.
    pub rms_max_g: f64,
    pub grade: u32,
    pub amplitude_kn: f64,
    pub frequency_hz: f64,
    pub watchdog: bool,
    /// True bit depth (ground truth), m MD; 0 until the first ground truth.
    pub bit_depth_m: f64,
}

impl Status {
    /// One line: `t 12.3/30.0 s  WOB 183.2 kN  RMS 0.61 g (grade 1)  20.0 kN @ 10.00 Hz`.
    pub fn line(&self, duration_s: f64) -> String {
        format!(
            "t {:6.1}/{:.1} s  WOB {:7.2} kN  RMS {:5.3} g (grade {})  vibrator {:5.1} kN @ {:5.2} Hz{}",
            self.sim_time_s,
            duration_s,
            self.wob_kn,
            self.rms_max_g,
            self.grade,
            self.amplitude_kn,
            self.frequency_hz,
            if self.watchdog { "  WATCHDOG" } else { "" }
        )
    }
}

/// The monitor thread; stops (and drops its iceoryx2 node) when `stop`
/// is raised or the receiving side is gone.
pub struct Monitor {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Monitor {
    /// Starts the thread, looking every `poll` ([`POLL`] for the status
    /// line; the launcher's controller events need a finer sim clock).
    pub fn start(instance: Instance, tx: watch::Sender<Option<Status>>, poll: Duration) -> Monitor {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("surfvib-monitor".into())
            .spawn(move || {
                if let Err(e) = watch_run(&instance, &tx, &flag, poll) {
                    tracing::debug!("status monitor stopped: {e}");
                }
            })
            .ok();
        Monitor { stop, thread }
    }

    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Monitor {
    fn drop(&mut self) {
        self.stop();
    }
}

fn watch_run(
    instance: &Instance,
    tx: &watch::Sender<Option<Status>>,
    stop: &AtomicBool,
    poll: Duration,
) -> Result<(), String> {
    let node = instance
        .node("monitor")
        .map_err(|e| format!("node: {e:?}"))?;
    let started = Instant::now();
    let (samples, truth) = loop {
        let samples = node
            .service_builder(&instance.service_name(Service::Samples))
            .publish_subscribe::<PlantSample>()
            .open();
        let truth = node
            .service_builder(&instance.service_name(Service::GroundTruth))
            .publish_subscribe::<GroundTruth>()
            .open();
        if let (Ok(s), Ok(t)) = (samples, truth) {
            break (s, t);
        }
        if stop.load(Ordering::Relaxed) || started.elapsed() > OPEN_TIMEOUT {
            return Err("the plant's services did not appear".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let samples = samples
        .subscriber_builder()
        .create()
        .map_err(|e| format!("sample subscriber: {e:?}"))?;
    let truth = truth
        .subscriber_builder()
        .create()
        .map_err(|e| format!("ground-truth subscriber: {e:?}"))?;
    let mut status = Status::default();
    while !stop.load(Ordering::Relaxed) && !tx.is_closed() {
        let mut fresh = false;
        while let Ok(Some(s)) = samples.receive() {
            status.sim_time_s = s.sim_time_s;
            status.amplitude_kn = n_to_kn(s.applied_amplitude_n);
            status.frequency_hz = s.applied_frequency_hz;
            status.watchdog = s.flags & surfvib_shared::wire::FLAG_WATCHDOG != 0;
            fresh = true;
        }
        while let Ok(Some(t)) = truth.receive() {
            status.sim_time_s = status.sim_time_s.max(t.sim_time_s);
            status.wob_kn = n_to_kn(t.wob_n);
            status.rms_max_g = m_per_s2_to_g(t.rms_max_m_s2);
            status.grade = t.grade;
            status.bit_depth_m = t.bit_depth_m;
            fresh = true;
        }
        if fresh {
            tx.send_replace(Some(status));
        }
        std::thread::sleep(poll);
    }
    Ok(())
}
