//! Supervision of the plant and controller processes on a single-threaded
//! tokio runtime.
//!
//! The order of a run: start the plant and the controller together (the
//! controller waits for the plant's services a little longer than the
//! launcher waits for the plant, [`READY_TIMEOUT`], so its own start-up,
//! process and iceoryx2 node, overlaps the plant's instead of following
//! it: here it is ready ~3 ms after the plant); when the plant says it is
//! ready (its services exist), start the status monitor; then wait for both
//! to exit. The plant ends the run (its last sample tells the controller to
//! stop too). Every line a child writes goes through `tracing`
//! with the child's name as prefix.
//!
//! Why the children are always reaped: each `Child` is waited on in the
//! loop until it has exited, and if the loop is left early (a panic, an
//! error) `kill_on_drop` SIGKILLs whatever is still running and tokio reaps
//! it. Stopping is graceful first: SIGINT (the processes finish the tick,
//! flush and write their report), then SIGKILL after [`STOP_GRACE`].

use std::cell::Cell;
use std::ffi::OsString;
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::{ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use surfvib_shared::ipc::Instance;
use surfvib_shared::scenario::{ControllerAction, ControllerEvents};
use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::process::{Child, Command};
use tokio::signal::unix::{signal, Signal, SignalKind};
use tokio::sync::{oneshot, watch};
use tokio::task::JoinHandle;
use tokio::time::{sleep_until, Instant};

use super::logging::StatusLine;
use super::monitor::{Monitor, Status};

/// SIGINT -> SIGKILL.
pub const STOP_GRACE: Duration = Duration::from_secs(10);
/// How long the controller may outlive the plant before it is asked to stop
/// (it normally exits on the plant's last sample, at once).
pub const CONTROLLER_AFTER_PLANT: Duration = Duration::from_secs(3);
/// How long the plant may take to build its model and open its services.
pub const READY_TIMEOUT: Duration = Duration::from_secs(120);
/// Least time between two redraws of the status line.
const STATUS_EVERY: Duration = Duration::from_millis(200);

/// A process to start.
#[derive(Debug, Clone)]
pub struct Proc {
    /// Log prefix and name in messages: "plant", "controller".
    pub name: &'static str,
    pub exe: PathBuf,
    pub args: Vec<OsString>,
    /// A stderr line containing this means the process is up.
    pub ready_marker: &'static str,
    /// The JSON report it writes before it exits (the controller's says
    /// how it ended: "stopped" by a signal, and at which sample).
    pub report: Option<PathBuf>,
}

/// What to supervise.
#[derive(Debug, Clone)]
pub struct Plan {
    pub instance: Instance,
    pub plant: Proc,
    /// None: an external controller connects by itself.
    pub controller: Option<Proc>,
    /// Simulated duration, for the status line.
    pub duration_s: f64,
    /// The scenario's controller events (kill, hang), in file order; the
    /// launcher applies them on the sim clock the monitor sees. Empty for
    /// an external controller.
    pub controller_events: ControllerEvents,
}

/// How often the monitor looks at the plant when controller events are due:
/// the sim clock the events follow is this coarse (in lockstep, sim time
/// may run many times faster than the wall clock).
const EVENT_POLL: Duration = Duration::from_millis(5);

/// How the processes ended.
#[derive(Debug, Default)]
pub struct Outcome {
    pub plant: Option<ExitStatus>,
    pub controller: Option<ExitStatus>,
    /// Ctrl-C / SIGTERM stopped the run.
    pub interrupted: bool,
    /// What went wrong, one sentence each (empty: nothing).
    pub problems: Vec<String>,
    /// Remarks that do not fail the run.
    pub warnings: Vec<String>,
    /// Controllers killed by a `controller_kill` event.
    pub controller_kills: u32,
    /// Controllers started again after a kill.
    pub controller_restarts: u32,
    /// Controllers stopped (SIGSTOP) by a `controller_hang` event.
    pub controller_hangs: u32,
    /// The controller failed without a scenario asking (one sentence): the
    /// plant held its safe state and ran on; the run fails at the end.
    pub controller_failed: Option<String>,
}

/// "exited with code 3", "was killed by signal 9 (SIGKILL)".
pub fn describe(status: &ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exited with code {c}"),
        (None, Some(s)) => format!("was killed by signal {s} ({})", signal_name(s)),
        _ => format!("ended ({status})"),
    }
}

fn signal_name(s: i32) -> &'static str {
    match s {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGHUP => "SIGHUP",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGTRAP => "SIGTRAP",
        libc::SIGXFSZ => "SIGXFSZ",
        libc::SIGXCPU => "SIGXCPU",
        libc::SIGUSR1 => "SIGUSR1",
        libc::SIGUSR2 => "SIGUSR2",
        _ => "signal",
    }
}

/// Runs the plan to its end on a fresh current-thread runtime.
pub fn supervise(plan: Plan) -> Outcome {
    let rt = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            return Outcome {
                problems: vec![format!("cannot start the tokio runtime: {e}")],
                ..Outcome::default()
            }
        }
    };
    rt.block_on(run(plan))
}

/// A started child with its output forwarders.
struct Running {
    name: &'static str,
    child: Child,
    forwarders: Vec<JoinHandle<()>>,
    ready: Option<oneshot::Receiver<()>>,
    status: Option<ExitStatus>,
    /// The last stderr line saying `error:` or `failed:`, for the reason
    /// given when the process fails.
    last_error: Arc<Mutex<Option<String>>>,
    /// This launcher sent it SIGINT (its own stop, not someone else's).
    asked_to_stop: Cell<bool>,
    report: Option<PathBuf>,
}

impl Running {
    fn start(p: &Proc) -> Result<Running, String> {
        let mut cmd = Command::new(&p.exe);
        cmd.args(&p.args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true);
        let launcher = std::process::id() as libc::pid_t;
        // SAFETY: between fork and exec the closure calls only prctl,
        // getppid and kill, which are async-signal-safe.
        unsafe {
            cmd.pre_exec(move || {
                // A launcher that dies (SIGKILL, a crash) takes its children
                // with it: they get SIGTERM, which they handle as a clean stop
                // (recording closed, reports written), instead of running on
                // as orphans. The runtime is single-threaded, so the thread
                // that forks lives as long as the launcher.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                if libc::getppid() != launcher {
                    // The launcher died before prctl took effect.
                    return Err(std::io::Error::other("the launcher is gone"));
                }
                Ok(())
            });
        }
        let mut child = cmd
            .spawn()
            .map_err(|e| format!("cannot start the {} ({}): {e}", p.name, p.exe.display()))?;
        tracing::debug!("[{}] started pid {:?}: {:?}", p.name, child.id(), p.args);
        let (tx, rx) = oneshot::channel();
        let mut forwarders = Vec::new();
        let last_error = Arc::new(Mutex::new(None));
        if let Some(out) = child.stdout.take() {
            forwarders.push(tokio::spawn(forward(p.name, out, None, None, None)));
        }
        if let Some(err) = child.stderr.take() {
            forwarders.push(tokio::spawn(forward(
                p.name,
                err,
                Some(p.ready_marker),
                Some(tx),
                Some(last_error.clone()),
            )));
        }
        Ok(Running {
            name: p.name,
            child,
            forwarders,
            ready: Some(rx),
            status: None,
            last_error,
            asked_to_stop: Cell::new(false),
            report: p.report.clone(),
        })
    }

    /// How it ended, with its last error line if it wrote one: "exited
    /// with code 1 (surfvib-plant: error: ...)".
    async fn ending(&mut self, st: &ExitStatus) -> String {
        // Its last lines may still be in the pipe.
        self.finish_output().await;
        let said = self.last_error.lock().ok().and_then(|l| l.clone());
        match said {
            Some(l) => format!("{} ({l})", describe(st)),
            None => describe(st),
        }
    }

    fn running(&self) -> bool {
        self.status.is_none()
    }

    /// Sends `sig` if the process has not been reaped yet.
    fn signal(&self, sig: i32) {
        if let (true, Some(pid)) = (self.running(), self.child.id()) {
            // SAFETY: kill(2) on our own unreaped child: the pid cannot have
            // been reused, since we have not waited on it yet.
            unsafe { libc::kill(pid as libc::pid_t, sig) };
            if sig == libc::SIGINT {
                self.asked_to_stop.set(true);
            }
        }
    }

    /// For a clean exit (code 0) that this launcher did not ask for: the
    /// signal and the sim time its report says stopped it ("the controller
    /// was stopped by a signal this launcher did not send (SIGTERM), at ...").
    fn stopped_by_someone_else(&self) -> Option<String> {
        if self.asked_to_stop.get() {
            return None;
        }
        let path = self.report.as_ref()?;
        let text =
            surfvib_shared::input_file::read_to_string(path, surfvib_shared::input_file::REPORT)
                .ok()?;
        let r: serde_json::Value = serde_json::from_str(&text).ok()?;
        if r["ending"] != "stopped" {
            return None;
        }
        let signal = r["stopped_by_signal"].as_str().unwrap_or("a stop signal");
        let when = match (r["last_sim_time_s"].as_f64(), r["last_tick"].as_u64()) {
            (Some(t), Some(k)) => format!("at {t:.3} s of simulated time (tick {k})"),
            _ => "before its first sample".to_string(),
        };
        Some(format!(
            "the {} was stopped by a signal this launcher did not send ({signal}), {when}",
            self.name
        ))
    }

    async fn finish_output(&mut self) {
        for f in self.forwarders.drain(..) {
            let _ = f.await;
        }
    }
}

/// Forwards a child's output lines to tracing; fires `ready` on the first
/// line containing `marker`.
async fn forward(
    name: &'static str,
    pipe: impl AsyncRead + Unpin,
    marker: Option<&'static str>,
    mut ready: Option<oneshot::Sender<()>>,
    last_error: Option<Arc<Mutex<Option<String>>>>,
) {
    let mut lines = BufReader::new(pipe).lines();
    while let Ok(Some(line)) = lines.next_line().await {
        if let Some(slot) = &last_error {
            if line.contains("error:") || line.contains("failed:") {
                if let Ok(mut l) = slot.lock() {
                    *l = Some(line.clone());
                }
            }
        }
        if let (Some(m), true) = (marker, ready.is_some()) {
            if line.contains(m) {
                if let Some(tx) = ready.take() {
                    let _ = tx.send(());
                }
            }
        }
        tracing::info!("[{name}] {line}");
    }
}

/// Waits on a child that may not exist (pending forever then).
async fn wait_opt(r: &mut Option<Running>) -> std::io::Result<ExitStatus> {
    match r {
        Some(r) if r.running() => r.child.wait().await,
        _ => std::future::pending().await,
    }
}

/// Resolves when a child's ready line arrives; pending forever otherwise.
async fn ready_opt(rx: &mut Option<oneshot::Receiver<()>>) {
    let Some(r) = rx.as_mut() else {
        return std::future::pending().await;
    };
    let got = r.await;
    // A completed receiver must never be polled again (tokio panics): the
    // loop goes on after a pipe that closed without the marker (a plant
    // that failed at start, with the controller started beside it still
    // running) and builds this future anew.
    *rx = None;
    if got.is_err() {
        // The pipe closed without the marker: the exit branch reports it.
        std::future::pending::<()>().await;
    }
}

async fn sleep_opt(at: Option<Instant>) {
    match at {
        Some(at) => sleep_until(at).await,
        None => std::future::pending().await,
    }
}

async fn run(plan: Plan) -> Outcome {
    match Supervisor::start(&plan) {
        Ok(s) => s.run().await,
        Err(out) => out,
    }
}

/// The launcher's state during a run; each event the loop waits for is
/// handled by one method.
struct Supervisor<'p> {
    plan: &'p Plan,
    out: Outcome,
    status_line: StatusLine,
    sigint: Signal,
    sigterm: Signal,
    sighup: Signal,
    plant: Option<Running>,
    plant_ready: bool,
    plant_ready_rx: Option<oneshot::Receiver<()>>,
    controller: Option<Running>,
    monitor: Option<Monitor>,
    /// Handed to the monitor when it starts.
    status_tx: Option<watch::Sender<Option<Status>>>,
    status_rx: watch::Receiver<Option<Status>>,
    last_draw: Instant,
    /// The plant must say it is ready by then.
    ready_deadline: Option<Instant>,
    /// SIGKILL whatever still runs (the grace after SIGINT is over).
    kill_at: Option<Instant>,
    /// Stop a controller that outlives the plant.
    controller_deadline: Option<Instant>,
    /// The run is being ended (a failure or an interrupt): no more
    /// controller events, and an ended plant stops the controller at once.
    stopping: bool,
    /// Controller events: which have applied, what is due on the sim clock.
    events: EventState,
    /// A controller someone else stopped (SIGTERM to it): decided after the
    /// loop, since a Ctrl-C reaches the launcher and the controller at once
    /// and the controller's exit may be seen before the launcher's SIGINT.
    stopped_by_other: Option<String>,
}

impl<'p> Supervisor<'p> {
    /// Installs the signal handlers and starts the plant; the outcome to
    /// return if either fails.
    fn start(plan: &'p Plan) -> Result<Supervisor<'p>, Outcome> {
        let mut out = Outcome::default();
        let status_line = StatusLine::new();
        // SIGHUP (the terminal closed) stops the run as SIGTERM does: cleanly,
        // with the recording closed and the reports written.
        let (sigint, sigterm, sighup) = match (
            signal(SignalKind::interrupt()),
            signal(SignalKind::terminate()),
            signal(SignalKind::hangup()),
        ) {
            (Ok(a), Ok(b), Ok(c)) => (a, b, c),
            _ => {
                out.problems
                    .push("cannot install the SIGINT/SIGTERM/SIGHUP handlers".into());
                return Err(out);
            }
        };
        let (plant, plant_ready_rx) = match Running::start(&plan.plant) {
            Ok(mut r) => {
                let rx = r.ready.take();
                (Some(r), rx)
            }
            Err(e) => {
                out.problems.push(e);
                return Err(out);
            }
        };
        let (status_tx, status_rx) = watch::channel::<Option<Status>>(None);
        let controller = match plan.controller.as_ref().map(Running::start) {
            None => None,
            Some(Ok(r)) => Some(r),
            Some(Err(e)) => {
                out.problems.push(e);
                if let Some(p) = &plant {
                    p.signal(libc::SIGINT);
                }
                None
            }
        };
        let stopping = !out.problems.is_empty();
        Ok(Supervisor {
            plan,
            out,
            status_line,
            sigint,
            sigterm,
            sighup,
            plant,
            plant_ready: false,
            plant_ready_rx,
            controller,
            monitor: None,
            status_tx: Some(status_tx),
            status_rx,
            last_draw: Instant::now(),
            ready_deadline: Some(Instant::now() + READY_TIMEOUT),
            kill_at: None,
            controller_deadline: None,
            stopping,
            events: EventState::new(&plan.controller_events),
            stopped_by_other: None,
        })
    }

    /// Waits for both children to exit, handling what happens meanwhile.
    async fn run(mut self) -> Outcome {
        loop {
            let plant_running = self.plant.as_ref().is_some_and(Running::running);
            let controller_running = self.controller.as_ref().is_some_and(Running::running);
            if !plant_running && !controller_running {
                break;
            }
            tokio::select! {
                // In order, not at random: when the plant and the controller
                // have both ended by the time the loop looks (a loaded machine),
                // the plant is reaped first, so a controller that exits 3
                // (it missed the last sample, then found the plant gone) after
                // a plant that ended well is always the warning, never by
                // chance a failed controller.
                biased;
                () = ready_opt(&mut self.plant_ready_rx), if !self.plant_ready => self.plant_became_ready(),
                st = wait_opt(&mut self.plant) => self.plant_exited(st).await,
                st = wait_opt(&mut self.controller) => self.controller_exited(st).await,
                _ = self.sigint.recv() => self.stop_signal(),
                _ = self.sigterm.recv() => self.stop_signal(),
                _ = self.sighup.recv() => self.stop_signal(),
                () = sleep_opt(self.ready_deadline) => self.ready_timed_out(),
                () = sleep_opt(self.controller_deadline) => self.controller_outlived_plant(),
                () = sleep_opt(self.kill_at) => self.stop_grace_over(),
                Ok(()) = self.status_rx.changed() => self.status_changed().await,
            }
        }
        self.finish().await
    }

    /// The plant's services exist: start the monitor.
    fn plant_became_ready(&mut self) {
        self.plant_ready = true;
        self.ready_deadline = None;
        self.plant_ready_rx = None;
        if self.status_line.enabled() || !self.plan.controller_events.is_empty() {
            if let Some(tx) = self.status_tx.take() {
                let poll = if self.plan.controller_events.is_empty() {
                    super::monitor::POLL
                } else {
                    EVENT_POLL
                };
                self.monitor = Some(Monitor::start(self.plan.instance.clone(), tx, poll));
            }
        }
    }

    /// The plant exited: say why if it failed, and end the controller's
    /// events; the controller gets [`CONTROLLER_AFTER_PLANT`] to follow.
    async fn plant_exited(&mut self, st: std::io::Result<ExitStatus>) {
        let out = &mut self.out;
        let st = reap(&mut self.plant, st, out);
        if let Some(st) = st {
            if !st.success() && !out.interrupted {
                let how = match self.plant.as_mut() {
                    Some(p) => p.ending(&st).await,
                    None => describe(&st),
                };
                out.problems.push(format!("the plant {how}"));
            }
            if !self.plant_ready && !out.interrupted && st.success() {
                out.problems
                    .push("the plant exited before it was ready".into());
            }
        }
        // Nothing more happens to the controller: no restart, and a
        // hung one runs again (it is never left stopped).
        let events = &mut self.events;
        events.restart_at = None;
        if events.hung {
            events.hung = false;
            events.resume_at = None;
            if let Some(c) = &self.controller {
                c.signal(libc::SIGCONT);
            }
        }
        if self.controller.as_ref().is_some_and(Running::running) {
            if self.out.problems.is_empty() && !self.stopping {
                self.controller_deadline = Some(Instant::now() + CONTROLLER_AFTER_PLANT);
            } else {
                self.stop_all();
            }
        }
    }

    /// The controller exited: a kill the scenario asked for, a stop someone
    /// else sent, a late exit after the plant, or a failure the plant rides
    /// out in its safe state.
    async fn controller_exited(&mut self, st: std::io::Result<ExitStatus>) {
        let out = &mut self.out;
        let events = &mut self.events;
        let st = reap(&mut self.controller, st, out);
        let requested =
            events.kill_requested && st.is_some_and(|st| st.signal() == Some(libc::SIGKILL));
        if events.kill_requested {
            events.kill_requested = false;
            events.hung = false;
            events.resume_at = None;
        }
        if requested {
            tracing::info!("[controller] killed as the scenario asks");
        } else if let Some(why) = st
            .filter(|st| st.success() && !out.interrupted)
            .and(self.controller.as_ref())
            .and_then(Running::stopped_by_someone_else)
        {
            // As for a crash: the watchdog holds the safe state and
            // the plant runs on to its end.
            tracing::warn!("[controller] {why}: the plant holds its safe state and runs on");
            self.stopped_by_other = Some(why);
        } else if !self.plant_ready
            && self
                .controller
                .as_ref()
                .is_some_and(|c| c.asked_to_stop.get())
        {
            // Started beside a plant that failed before it was ready: the
            // plant's failure is the run's; the controller only gave up
            // waiting for its services when asked to.
            tracing::debug!("[controller] stopped before the plant was ready: {st:?}");
        } else if let Some(st) = st {
            let plant_done = self
                .plant
                .as_ref()
                .is_some_and(|p| p.status.is_some_and(|s| s.success()));
            if st.code() == Some(3) && plant_done {
                out.warnings.push(
                    "the controller missed the plant's last sample and noticed the plant was gone"
                        .into(),
                );
            } else if !st.success() && !out.interrupted {
                let how = match self.controller.as_mut() {
                    Some(c) => c.ending(&st).await,
                    None => describe(&st),
                };
                // What a rig does when its controller crashes: the
                // plant's watchdog holds the vibrator's safe state and
                // drilling goes on; the outage is in the report and
                // the run fails at the end.
                tracing::warn!("[controller] {how}: the plant holds its safe state and runs on");
                out.controller_failed = Some(format!("the controller {how}"));
            }
        }
        if self.plant.as_ref().is_some_and(Running::running) && !self.out.problems.is_empty() {
            // Nobody is controlling any more: end the plant cleanly.
            self.stopping = true;
            self.stop_all();
        }
    }

    /// Ctrl-C, SIGTERM or SIGHUP reached the launcher.
    fn stop_signal(&mut self) {
        if !self.out.interrupted {
            tracing::info!(
                "interrupted: asking the processes to stop (they flush and write their reports)"
            );
        }
        self.out.interrupted = true;
        self.stopping = true;
        self.stop_all();
    }

    /// The plant did not say it was ready within [`READY_TIMEOUT`].
    fn ready_timed_out(&mut self) {
        self.ready_deadline = None;
        self.out.problems.push(format!(
            "the plant was not ready within {} s",
            READY_TIMEOUT.as_secs()
        ));
        self.stopping = true;
        self.stop_all();
    }

    /// The controller still runs [`CONTROLLER_AFTER_PLANT`] after the plant ended.
    fn controller_outlived_plant(&mut self) {
        self.controller_deadline = None;
        self.out.warnings.push(format!(
            "the controller was still running {} s after the plant ended; stopped it",
            CONTROLLER_AFTER_PLANT.as_secs()
        ));
        self.stop_all();
    }

    /// [`STOP_GRACE`] after SIGINT: SIGKILL whatever still runs.
    fn stop_grace_over(&mut self) {
        self.kill_at = None;
        for r in [&mut self.plant, &mut self.controller]
            .into_iter()
            .flatten()
        {
            if r.running() {
                tracing::warn!(
                    "[{}] did not stop within {} s of SIGINT: SIGKILL",
                    r.name,
                    STOP_GRACE.as_secs()
                );
                let _ = r.child.start_kill();
            }
        }
    }

    /// The monitor saw a new sample: apply the controller events due and
    /// redraw the status line (at most every [`STATUS_EVERY`]).
    async fn status_changed(&mut self) {
        let now = *self.status_rx.borrow_and_update();
        let Some(s) = now else { return };
        let plant_running = self.plant.as_ref().is_some_and(Running::running);
        if plant_running && !self.stopping {
            if let Some(c) = &self.plan.controller {
                self.events
                    .apply(
                        &s,
                        c,
                        &self.plan.instance,
                        &mut self.controller,
                        &mut self.out,
                    )
                    .await;
            }
        }
        if self.status_line.enabled() && self.last_draw.elapsed() >= STATUS_EVERY {
            self.last_draw = Instant::now();
            self.status_line.draw(&s.line(self.plan.duration_s));
        }
    }

    /// Asks every running child to stop; SIGKILL follows after the grace.
    fn stop_all(&mut self) {
        for r in [&self.plant, &self.controller].into_iter().flatten() {
            // A hung (SIGSTOPped) child must run again to see SIGINT.
            r.signal(libc::SIGCONT);
            r.signal(libc::SIGINT);
        }
        self.kill_at.get_or_insert(Instant::now() + STOP_GRACE);
    }

    /// Both children have exited: stop the monitor, drain their output.
    async fn finish(mut self) -> Outcome {
        let mut out = self.out;
        if let Some(why) = self.stopped_by_other.filter(|_| !out.interrupted) {
            out.controller_failed.get_or_insert(why);
        }
        if let Some(mut m) = self.monitor.take() {
            m.stop();
        }
        for r in [&mut self.plant, &mut self.controller]
            .into_iter()
            .flatten()
        {
            r.finish_output().await;
        }
        self.status_line.clear();
        out.plant = self.plant.and_then(|p| p.status);
        out.controller = self.controller.and_then(|c| c.status);
        out
    }
}

/// The launcher's side of the scenario's controller events.
struct EventState {
    pending: ControllerEvents,
    /// A SIGKILL we sent that the controller's exit will show.
    kill_requested: bool,
    /// The controller is SIGSTOPped.
    hung: bool,
    /// Sim time to SIGCONT it, s.
    resume_at: Option<f64>,
    /// Sim time to start a new controller, s.
    restart_at: Option<f64>,
}

impl EventState {
    fn new(events: &ControllerEvents) -> EventState {
        EventState {
            pending: events.clone(),
            kill_requested: false,
            hung: false,
            resume_at: None,
            restart_at: None,
        }
    }

    /// Applies what is due at `s` (sim time, bit depth): resumes, restarts,
    /// then the events whose trigger has come, in file order.
    async fn apply(
        &mut self,
        s: &Status,
        proc: &Proc,
        instance: &Instance,
        controller: &mut Option<Running>,
        out: &mut Outcome,
    ) {
        let t = s.sim_time_s;
        if self.hung && self.resume_at.is_some_and(|at| t >= at) {
            self.hung = false;
            self.resume_at = None;
            if let Some(c) = controller.as_ref() {
                c.signal(libc::SIGCONT);
                tracing::info!("[controller] resumed (SIGCONT) at sim time {t:.3} s");
            }
        }
        let dead = !controller.as_ref().is_some_and(Running::running);
        if dead && self.restart_at.is_some_and(|at| t >= at) {
            self.restart_at = None;
            if let Some(mut old) = controller.take() {
                old.finish_output().await;
            }
            // The killed controller's node is dead: free its ports first.
            instance.remove_stale();
            match Running::start(proc) {
                Ok(r) => {
                    tracing::info!("[controller] restarted at sim time {t:.3} s");
                    out.controller_restarts += 1;
                    *controller = Some(r);
                }
                Err(e) => out.warnings.push(format!("restarting the controller: {e}")),
            }
        }
        // No ground truth yet reads 0: never deeper than a trigger.
        while let Some(e) = self.pending.take_due(t, s.bit_depth_m) {
            let running = controller.as_ref().filter(|c| c.running());
            let Some(c) = running else {
                out.warnings.push(format!(
                    "{} at sim time {t:.3} s: no controller is running",
                    e.action.kind()
                ));
                continue;
            };
            match e.action {
                ControllerAction::Kill { restart_after_s } => {
                    // SIGKILL ends a stopped process too.
                    c.signal(libc::SIGKILL);
                    self.kill_requested = true;
                    self.hung = false;
                    self.resume_at = None;
                    out.controller_kills += 1;
                    self.restart_at = restart_after_s.map(|r| t + r);
                    tracing::info!(
                        "[controller] killed (SIGKILL) at sim time {t:.3} s{}",
                        restart_after_s.map_or(String::new(), |r| format!(", restart after {r} s"))
                    );
                }
                ControllerAction::Hang { duration_s } => {
                    if !self.hung {
                        c.signal(libc::SIGSTOP);
                        self.hung = true;
                        out.controller_hangs += 1;
                    }
                    let at = t + duration_s;
                    self.resume_at = Some(self.resume_at.map_or(at, |r: f64| r.max(at)));
                    tracing::info!(
                        "[controller] stopped (SIGSTOP) at sim time {t:.3} s for {duration_s} s"
                    );
                }
            }
        }
    }
}

/// Records a child's exit (or the failure to wait on it).
fn reap(
    r: &mut Option<Running>,
    st: std::io::Result<ExitStatus>,
    out: &mut Outcome,
) -> Option<ExitStatus> {
    let r = r.as_mut()?;
    match st {
        Ok(st) => {
            r.status = Some(st);
            if !st.success() {
                tracing::warn!("[{}] {}", r.name, describe(&st));
            }
            Some(st)
        }
        Err(e) => {
            out.problems
                .push(format!("cannot wait on the {}: {e}", r.name));
            // Mark it ended so the loop finishes; kill_on_drop SIGKILLs it
            // if it is in fact still there.
            r.status = Some(ExitStatus::from_raw(1 << 8));
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ready_channel_closed_without_the_marker_is_never_polled_again() {
        // The plant's pipe closed before its ready line (it failed at
        // start) while the controller started beside it still runs: the
        // loop builds the ready future again on every turn.
        let (tx, rx) = oneshot::channel::<()>();
        drop(tx);
        let mut rx = Some(rx);
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        for _ in 0..3 {
            rt.block_on(async {
                tokio::select! {
                    biased;
                    () = ready_opt(&mut rx) => panic!("no ready line came"),
                    () = tokio::time::sleep(Duration::from_millis(1)) => {}
                }
            });
        }
        assert!(rx.is_none(), "the completed receiver is dropped");
    }
}
