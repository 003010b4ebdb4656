//! The harness every module of the e2e binary shares: the binaries, scratch
//! directories and instance ids (claimed once per process, shared memory
//! removed on drop), children whose stderr is watched, process lookup, report
//! readers, the Python that runs controller/python, and the counting
//! allocator.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The binary's global allocator: it counts per thread, so the tests that
/// read it (`run::the_controller_loop_allocates_nothing_per_sample`, the
/// allocation bounds of `damaged_recordings`) see only their own thread's
/// allocations while the other tests run beside them.
#[global_allocator]
static ALLOCATOR: surfvib_testkit::Counting = surfvib_testkit::Counting;

/// `surfvib` itself.
pub fn surfvib() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_surfvib"))
}

/// The project root: relative paths such as `configs/paper.toml` resolve here.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// What one run of `surfvib` produced.
pub struct Run {
    pub args: Vec<String>,
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Everything about the run, for assertion messages.
    pub fn describe(&self) -> String {
        format!(
            "surfvib {}\nexit code: {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.args.join(" "),
            self.code,
            self.stdout,
            self.stderr
        )
    }

    /// Asserts exit code 0 and returns the run.
    pub fn success(self) -> Run {
        assert_eq!(self.code, Some(0), "expected success\n{}", self.describe());
        self
    }

    /// Asserts success and parses stdout as JSON.
    pub fn json(self) -> Value {
        self.typed()
    }

    /// Asserts success and parses stdout as `T` (a typed report).
    pub fn typed<T: serde::de::DeserializeOwned>(&self) -> T {
        assert_eq!(self.code, Some(0), "expected success\n{}", self.describe());
        serde_json::from_str(&self.stdout).unwrap_or_else(|e| {
            panic!(
                "stdout is not a {} ({e})\n{}",
                std::any::type_name::<T>(),
                self.describe()
            )
        })
    }

    /// Asserts a usage error: exit code 2, a message on stderr that contains
    /// every one of `needles` (case-insensitive), and no panic anywhere.
    pub fn usage_error(self, needles: &[&str]) -> Run {
        let d = self.describe();
        assert_eq!(self.code, Some(2), "expected exit code 2\n{d}");
        assert!(
            !self.stderr.trim().is_empty(),
            "expected a message on stderr\n{d}"
        );
        for out in [&self.stdout, &self.stderr] {
            assert!(
                !out.to_lowercase().contains("panicked"),
                "the binary panicked\n{d}"
            );
        }
        let err = self.stderr.to_lowercase();
        for n in needles {
            assert!(
                err.contains(&n.to_lowercase()),
                "stderr should mention {n:?}\n{d}"
            );
        }
        self
    }
}

/// Runs `surfvib ARGS...` from the project root and captures everything.
pub fn cli<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    cli_env(args, &[])
}

/// [`cli`] with `env` added to the environment.
pub fn cli_env<I, S>(args: I, env: &[(&str, &str)]) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let args: Vec<_> = args.into_iter().map(|a| a.as_ref().to_owned()).collect();
    let out = Command::new(surfvib())
        .args(&args)
        .envs(env.iter().copied())
        .current_dir(ROOT)
        .output()
        .expect("start the surfvib binary");
    Run {
        args: args
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect(),
        code: out.status.code(),
        stdout: text(&out.stdout),
        stderr: text(&out.stderr),
    }
}

/// A workspace binary next to `surfvib`.
pub fn sibling(name: &str) -> PathBuf {
    let p = surfvib().parent().unwrap().join(name);
    assert!(
        p.is_file(),
        "{} is missing: build the workspace first (cargo build --release, or cargo test --workspace --release)",
        p.display()
    );
    p
}

/// A scratch directory and an instance id unique to one test; on drop the
/// instance's shared-memory files go, and the directory too if the test passed.
pub struct Scratch {
    pub dir: PathBuf,
    pub instance: String,
}

impl Scratch {
    pub fn new(test: &str) -> Scratch {
        let dir = fresh_dir(&format!("{}-{test}", env!("CARGO_CRATE_NAME")));
        let instance: String = format!("t{}-{test}", std::process::id())
            .chars()
            .take(40)
            .collect();
        claim(INSTANCE, &instance);
        Scratch { dir, instance }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `contents` to `name` in the scratch directory and returns its path.
    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, contents).expect("write a scratch file");
        p
    }

    /// An extra instance id for tests with several runs.
    pub fn instance_n(&self, n: u32) -> String {
        let mut id: String = self.instance.chars().take(37).collect();
        id.push_str(&format!("-{n}"));
        id
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        for n in 0..6 {
            remove_shm(&self.instance_n(n));
        }
        remove_shm(&self.instance);
        remove_unless_panicking(&self.dir);
    }
}

/// Removes /dev/shm/surfvib_<instance>_<40 hex>_... files.
pub fn remove_shm(instance: &str) {
    let prefix = format!("surfvib_{instance}_");
    let Ok(dir) = std::fs::read_dir("/dev/shm") else {
        return;
    };
    for e in dir.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if let Some(rest) = name.strip_prefix(&prefix) {
            if rest.len() > 41 && rest[..40].bytes().all(|b| b.is_ascii_hexdigit()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Claims `name` (a scratch directory or an instance id) for one test of
/// this process: every module's tests run in it at once, so a name two tests
/// share would mix their files or their shared memory; the second claim fails
/// naming it. An instance id may not begin another either: [`pids_with`]
/// matches command lines by substring, so a test looking for the processes
/// of `t1-kill` would find (and signal) those of `t1-killed`.
fn claim(what: &'static str, name: &str) {
    static CLAIMED: Mutex<Vec<(&str, String)>> = Mutex::new(Vec::new());
    let mut claimed = CLAIMED.lock().unwrap_or_else(|e| e.into_inner());
    let begins = |a: &str, b: &str| what == INSTANCE && (a.starts_with(b) || b.starts_with(a));
    if let Some((_, n)) = claimed
        .iter()
        .find(|(w, n)| *w == what && (n == name || begins(n, name)))
    {
        panic!("two tests of the e2e binary use the {what} {name:?} and {n:?}");
    }
    claimed.push((what, name.to_string()));
}

const INSTANCE: &str = "instance id";

/// `surfvib-NAME-PID` in the temporary directory, claimed for one test and
/// removed if an earlier run left it; not created.
pub fn scratch_path(name: &str) -> PathBuf {
    claim("scratch directory", name);
    let d = std::env::temp_dir().join(format!("surfvib-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A new, empty directory `surfvib-NAME-PID` in the temporary directory.
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = scratch_path(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Removes a test's scratch directory when the test passed (a failed one's
/// stays for inspection).
pub fn remove_unless_panicking(dir: &Path) {
    if !std::thread::panicking() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Runs `surfvib run ARGS --out OUT`, asserting success; returns the
/// recording's path.
pub fn record(out: &Path, args: &[&str]) -> PathBuf {
    let o = Command::new(surfvib())
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("surfvib runs");
    assert!(
        o.status.success(),
        "surfvib run failed: {}",
        text(&o.stderr)
    );
    out.join("recording.mcap")
}

pub fn run_surfvib(args: &[&str]) -> Output {
    Command::new(surfvib())
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("surfvib runs")
}

pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A report a run wrote (`plant-report.json`, `controller-report.json`,
/// `run-report.json`), read as its typed struct.
pub fn report<T: serde::de::DeserializeOwned>(path: &Path) -> T {
    let t =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&t)
        .unwrap_or_else(|e| panic!("{} is not the report's schema: {e}", path.display()))
}

/// `surfvib run ... --json`: the printed run report, typed (asserting
/// success).
pub fn run_report_ok(args: &[&str]) -> surfvib_shared::report::RunReport {
    serde_json::from_value(run_ok(args))
        .unwrap_or_else(|e| panic!("surfvib {args:?}: not a run report: {e}"))
}

/// `surfvib run ... --json`: the printed report (asserting success).
pub fn run_ok(args: &[&str]) -> Value {
    let out = run_surfvib(args);
    assert!(
        out.status.success(),
        "surfvib {args:?} -> {:?}\nstderr:\n{}",
        out.status,
        text(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}):\n{}\nstderr:\n{}",
            text(&out.stdout),
            text(&out.stderr)
        )
    })
}

pub fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {v}"))
}

/// A child whose stderr lines are collected on a thread.
pub struct Watched {
    pub child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Watched {
    pub fn spawn(cmd: &mut Command) -> Watched {
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the process starts");
        let err = child.stderr.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Watched {
            child,
            lines: rx,
            seen: Vec::new(),
        }
    }

    /// Waits for a stderr line containing `needle`; returns that line.
    pub fn wait_for(&mut self, needle: &str, timeout: Duration) -> String {
        let until = Instant::now() + timeout;
        while Instant::now() < until {
            match self.lines.recv_timeout(Duration::from_millis(50)) {
                Ok(l) => {
                    let hit = l.contains(needle);
                    self.seen.push(l.clone());
                    if hit {
                        return l;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        panic!(
            "no stderr line with {needle:?}; saw:\n{}",
            self.seen.join("\n")
        );
    }

    /// Waits for a stderr line with `prefix` followed by a port number
    /// (`listening on 127.0.0.1:` then `40123`); returns the port.
    pub fn wait_for_port(&mut self, prefix: &str, timeout: Duration) -> u16 {
        let line = self.wait_for(prefix, timeout);
        line.split(prefix)
            .nth(1)
            .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no port after {prefix:?} in {line:?}"))
    }

    /// Waits for the exit (killing the process after `timeout`) and
    /// returns the status with all of stderr.
    pub fn finish(mut self, timeout: Duration) -> (ExitStatus, String) {
        let until = Instant::now() + timeout;
        let status = loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                break st;
            }
            if Instant::now() > until {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "still running after {timeout:?}; stderr so far:\n{}",
                    self.seen.join("\n")
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        // The reader thread ends with the pipe.
        while let Ok(l) = self.lines.recv_timeout(Duration::from_secs(5)) {
            self.seen.push(l);
        }
        (status, self.seen.join("\n"))
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }
}

/// Pids of running processes whose command line contains all of `parts`.
pub fn pids_with(parts: &[&str]) -> Vec<i32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        let zombie = std::fs::read_to_string(e.path().join("stat"))
            .map(|s| s.contains(") Z "))
            .unwrap_or(false);
        if !zombie && parts.iter().all(|p| cmd.contains(p)) {
            out.push(pid);
        }
    }
    out
}

/// No process of this instance is left running.
pub fn assert_none_left(instance: &str) {
    let left = pids_with(&["--instance", instance]);
    assert!(
        left.is_empty(),
        "processes of instance {instance} still run: {left:?}"
    );
}

/// The output's stderr, asserting its exit code and that nothing panicked.
pub fn failed_with(o: &Output, code: i32) -> String {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// The settings service of a fake plant (a test standing in for
/// `surfvib-plant`): publishes plant settings with this control period
/// every millisecond, on its own node and thread, until dropped. The
/// controller reads them before its first sample.
pub struct FakeSettings {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl FakeSettings {
    pub fn start(instance: &str, control_period_s: f64) -> FakeSettings {
        use std::sync::atomic::Ordering;
        use surfvib_shared::wire::{PlantSettings, PROTOCOL_VERSION};
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let instance = surfvib_shared::ipc::Instance::new(instance).unwrap();
        let thread = std::thread::spawn({
            let stop = stop.clone();
            move || {
                let node = instance.node("fake-plant-settings").unwrap();
                let service = node
                    .service_builder(&instance.service_name(surfvib_shared::ipc::Service::Settings))
                    .publish_subscribe::<PlantSettings>()
                    .history_size(1)
                    .open_or_create()
                    .unwrap();
                let publisher = service.publisher_builder().create().unwrap();
                let settings = PlantSettings {
                    protocol_version: PROTOCOL_VERSION,
                    revision: 1,
                    tick_s: 1e-3,
                    control_period_s,
                    control_period_ticks: (control_period_s / 1e-3).round() as u64,
                    max_amplitude_n: 50e3,
                    min_frequency_hz: 0.5,
                    max_frequency_hz: 40.0,
                    amplitude_rate_n_per_s: 10e3,
                    frequency_rate_hz_per_s: 5.0,
                    ..PlantSettings::default()
                };
                ready_tx.send(()).unwrap();
                while !stop.load(Ordering::Relaxed) {
                    publisher.send_copy(settings).unwrap();
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
        });
        ready_rx.recv().unwrap();
        FakeSettings {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for FakeSettings {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// How the Python controller's dependencies are installed.
pub const PY_REQUIREMENTS: &str = "controller/python/requirements.txt";

/// The Python that runs controller/python (`SURFVIB_PYTHON`, else python3).
pub fn python() -> String {
    std::env::var("SURFVIB_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

/// Fails the test with the install hint unless `import iceoryx2` works.
pub fn require_iceoryx2() {
    let out = Command::new(python())
        .args(["-c", "import iceoryx2"])
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot start `{}` ({e}): the Python controller tests need python3 with iceoryx2; \
                 install it with `python3 -m pip install -r {PY_REQUIREMENTS}`",
                python()
            )
        });
    assert!(
        out.status.success(),
        "`{} -c \"import iceoryx2\"` failed: the Python controller tests need the iceoryx2 \
         package; install it with `python3 -m pip install -r {PY_REQUIREMENTS}`\n{}",
        python(),
        String::from_utf8_lossy(&out.stderr)
    );
}
