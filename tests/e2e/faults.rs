//! Fault injection on real processes (docs/reliability.md "Faults"): the plant and controller binaries and the `surfvib run`
//! launcher over real iceoryx2 shared memory, with real files.
//!
//! What each test asserts is on simulated time (ticks in the recording) or
//! on counts; wall-clock timeouts are only hang guards. The test process
//! itself is a third iceoryx2 peer where a fault needs one: it watches the
//! plant's samples, publishes bad or foreign commands, or creates a service
//! with another payload type.
//!
//! Run with `cargo test --release --test e2e -- faults::`; the numbers each test
//! measures are printed (add `--nocapture`).

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use surfvib_plant::recording::{read_recording, EventKind, Recording};
use surfvib_plant::rt::tick_loop::LOCKSTEP_GIVE_UP;
use surfvib_shared::ipc::{Instance, Service};
use surfvib_shared::report::{ControllerReport, PlantReport, RunReport};
use surfvib_shared::wire::{Command as WireCommand, PlantSample, FLAG_WATCHDOG, PROTOCOL_VERSION};

use crate::support::*;

/// The plant's defaults the assertions depend on.
const TICK_S: f64 = 1e-3;
const WATCHDOG_TICKS: u64 = 500;
const AMPLITUDE_RATE_N_PER_S: f64 = 10e3;

const GUARD: Duration = Duration::from_secs(120);

// ---- a third peer: the test process on the run's shared memory ----

struct Peer {
    _node: Node<ipc::Service>,
    samples: Subscriber<ipc::Service, PlantSample, ()>,
    commands: Publisher<ipc::Service, WireCommand, ()>,
    last: Option<PlantSample>,
    seq: u64,
}

impl Peer {
    /// Opens the plant's sample and command services (retrying until the
    /// plant has made them).
    fn open(instance: &str) -> Peer {
        let inst = Instance::new(instance).unwrap();
        let node = inst.node("test-peer").unwrap();
        let until = Instant::now() + GUARD;
        loop {
            let s = node
                .service_builder(&inst.service_name(Service::Samples))
                .publish_subscribe::<PlantSample>()
                .open();
            let c = node
                .service_builder(&inst.service_name(Service::Commands))
                .publish_subscribe::<WireCommand>()
                .open();
            if let (Ok(s), Ok(c)) = (s, c) {
                return Peer {
                    samples: s.subscriber_builder().create().unwrap(),
                    commands: c.publisher_builder().create().unwrap(),
                    _node: node,
                    last: None,
                    seq: 0,
                };
            }
            assert!(
                Instant::now() < until,
                "the plant's services never appeared"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for a sample satisfying `pred` (hang guard only).
    fn wait_for(&mut self, what: &str, pred: impl Fn(&PlantSample) -> bool) -> PlantSample {
        let until = Instant::now() + GUARD;
        loop {
            while let Ok(Some(s)) = self.samples.receive() {
                let s = *s;
                self.last = Some(s);
                if pred(&s) {
                    return s;
                }
            }
            assert!(
                Instant::now() < until,
                "no sample with {what}; last: {:?}",
                self.last
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Sends a command answering the newest sample, with the next sequence
    /// number; returns that number.
    fn send(&mut self, enable: bool, amplitude_n: f64, frequency_hz: f64, version: u32) -> u64 {
        let s = self.wait_for("any tick", |_| true);
        self.seq += 1;
        let now = surfvib_controller::ipc::monotonic_ns();
        self.commands
            .send_copy(WireCommand {
                protocol_version: version,
                enable: u32::from(enable),
                seq: self.seq,
                answers_tick: s.tick,
                amplitude_n,
                frequency_hz,
                send_time_ns: now,
                sample_send_time_ns: s.send_time_ns,
            })
            .unwrap();
        self.seq
    }
}

// ---- helpers ----

fn plant(instance: &str, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(sibling("surfvib-plant"));
    c.args(["--instance", instance, "--out", out.to_str().unwrap()])
        .args(extra);
    c
}

fn controller(instance: &str, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(sibling("surfvib-controller"));
    c.args([
        "--instance",
        instance,
        "--law",
        "fixed",
        "--amplitude-kn",
        "10",
        "--frequency-hz",
        "10",
        "--out",
        out.to_str().unwrap(),
    ])
    .args(extra);
    c
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a child of this test that has not been reaped.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0, "kill({pid}, {sig})");
}

/// The process state letter in /proc/PID/stat ('T': stopped).
fn proc_state(pid: i32) -> char {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    stat.rsplit(')')
        .next()
        .and_then(|rest| rest.trim_start().chars().next())
        .unwrap_or('?')
}

fn wait_stopped(pid: i32) {
    let until = Instant::now() + GUARD;
    while proc_state(pid) != 'T' {
        assert!(Instant::now() < until, "process {pid} never stopped");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn recording(dir: &Path) -> Recording {
    read_recording(&dir.join("recording.mcap"))
        .unwrap_or_else(|e| panic!("the recording in {} is unreadable: {e}", dir.display()))
}

/// Every tick from 0 to the last recorded one has exactly one sample and
/// one ground truth: nothing was lost or reordered. Returns the samples.
fn contiguous_samples(rec: &Recording) -> Vec<PlantSample> {
    let samples: Vec<PlantSample> = rec.samples().copied().collect();
    assert!(!samples.is_empty(), "no samples recorded");
    for (i, s) in samples.iter().enumerate() {
        assert_eq!(s.tick, i as u64, "sample ticks are not contiguous at {i}");
    }
    let truths: Vec<u64> = rec.truths().map(|g| g.tick).collect();
    assert_eq!(truths.len(), samples.len(), "one ground truth per sample");
    assert!(truths.iter().enumerate().all(|(i, &t)| t == i as u64));
    samples
}

/// The watchdog's trip, ramp and recovery as the recording shows them.
#[derive(Debug)]
struct Outage {
    /// Tick whose start applied the last command before the trip.
    last_applied: u64,
    /// First tick with FLAG_WATCHDOG after it.
    trip: u64,
    /// First tick at amplitude 0 after the trip.
    safe: u64,
    /// First tick applying a command after the trip (None: never resumed).
    resumed: Option<u64>,
    /// Applied amplitude at the trip, N.
    amplitude_at_trip: f64,
}

fn outage(samples: &[PlantSample]) -> Outage {
    let first_cmd = samples
        .iter()
        .position(|s| s.last_command_seq > 0)
        .expect("a command was applied");
    let trip = samples[first_cmd..]
        .iter()
        .position(|s| s.flags & FLAG_WATCHDOG != 0)
        .map(|i| first_cmd + i)
        .expect("the watchdog tripped");
    let changed = |i: usize| samples[i].last_command_seq != samples[i - 1].last_command_seq;
    let last_applied = (first_cmd.max(1)..trip)
        .rev()
        .find(|&i| changed(i))
        .unwrap_or(first_cmd);
    let safe = samples[trip..]
        .iter()
        .position(|s| s.applied_amplitude_n == 0.0)
        .map(|i| trip + i)
        .expect("the amplitude reached 0");
    // Amplitude never rises between the trip and the resumption.
    let resumed = (trip + 1..samples.len()).find(|&i| changed(i));
    let end = resumed.unwrap_or(samples.len());
    for w in samples[trip..end].windows(2) {
        assert!(
            w[1].applied_amplitude_n <= w[0].applied_amplitude_n,
            "the amplitude rose at tick {} while the watchdog held",
            w[1].tick
        );
        assert!(w[1].flags & FLAG_WATCHDOG != 0, "tick {}", w[1].tick);
    }
    Outage {
        last_applied: last_applied as u64,
        trip: trip as u64,
        safe: safe as u64,
        resumed: resumed.map(|r| r as u64),
        amplitude_at_trip: samples[trip].applied_amplitude_n,
    }
}

/// The trip comes exactly the watchdog time after the last command was
/// applied, and the ramp
/// to zero takes amplitude / rate.
fn check_trip_and_ramp(o: &Outage) {
    let delay = o.trip - o.last_applied;
    assert_eq!(
        delay, WATCHDOG_TICKS,
        "trip {} ticks after the last command (watchdog {WATCHDOG_TICKS} ticks): {o:?}",
        delay
    );
    let ramp_ticks = (o.amplitude_at_trip / AMPLITUDE_RATE_N_PER_S / TICK_S).ceil() as u64;
    assert!(
        o.safe - o.trip <= ramp_ticks + 1,
        "ramp took {} ticks, amplitude/rate is {ramp_ticks}: {o:?}",
        o.safe - o.trip
    );
}

// ---- 1. controller killed ----

#[test]
fn controller_killed_plant_goes_safe_keeps_recording_and_resumes() {
    let s = Scratch::new("kill");
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    let file = s.path("kill.toml");
    std::fs::write(
        &file,
        format!(
            "[scenario]\nname = \"rt-kill\"\nbase = {:?}\nmode = \"real_time\"\nduration_s = 6.0\n\
             controller = \"fixed\"\nfixed_amplitude_kn = 10.0\nfixed_frequency_hz = 10.0\n\n\
             [[scenario.events]]\nat_s = 2.0\nkind = \"controller_kill\"\nrestart_after_s = 2.0\n",
            paper.to_str().unwrap()
        ),
    )
    .unwrap();
    let out = s.path("run");
    let r = run_report_ok(&[
        "run",
        file.to_str().unwrap(),
        "--instance",
        &s.instance,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        (r.controller_kills, r.controller_restarts),
        (1, 1),
        "{r:#?}"
    );
    let rec = recording(&out);
    assert!(rec.complete, "{:?}", rec.incomplete);
    let samples = contiguous_samples(&rec);
    assert_eq!(samples.len() as u64, r.ticks + 1, "every tick recorded");
    let o = outage(&samples);
    check_trip_and_ramp(&o);
    let resumed = o.resumed.expect("commands resumed after the restart");
    assert!(
        samples[resumed as usize..]
            .iter()
            .any(|s| s.applied_amplitude_n > 0.0),
        "vibration resumed"
    );
    // The report counts the outage: from the last fresh command to the
    // first after it, as the recording shows (the core feeds the watchdog
    // at the tick before the one that applies).
    assert_eq!(r.controller_outages, 1, "{r:#?}");
    let from_recording = (resumed - o.last_applied) as f64 * TICK_S;
    assert!(
        (r.controller_outage_s - from_recording).abs() < 1.5 * TICK_S,
        "report {} s, recording {from_recording} s",
        r.controller_outage_s
    );
    let text = std::fs::read_to_string(out.join("run-report.txt")).unwrap();
    assert!(text.contains("controller outages 1"), "{text}");
    println!(
        "controller kill: watchdog tripped {:.3} s after the last command, amplitude {:.1} kN -> 0 in {:.3} s, outage {:.3} s (kill at 2 s, restart 2 s later + start-up)",
        (o.trip - o.last_applied) as f64 * TICK_S,
        o.amplitude_at_trip / 1e3,
        (o.safe - o.trip) as f64 * TICK_S,
        r.controller_outage_s
    );
}

// ---- 2. controller hung ----

#[test]
fn controller_hung_and_resumed_its_stale_command_is_counted_never_applied() {
    let s = Scratch::new("hang");
    let dir = s.path("run");
    const HELD: u64 = 20;
    let mut p = Watched::spawn(&mut plant(&s.instance, &dir, &["--duration", "120"]));
    p.wait_for("surfvib-plant: ready", GUARD);
    let mut c = Watched::spawn(&mut controller(
        &s.instance,
        &dir,
        &["--fault-stop-before-command", &HELD.to_string()],
    ));
    c.wait_for("surfvib-controller: ready", GUARD);
    // It stops itself holding command HELD (an answer to a sample at ~1.9 s).
    wait_stopped(c.pid());
    let mut peer = Peer::open(&s.instance);
    // The held command answers a sample no later than this one; resume
    // once it is older than the watchdog time and the ramp is done.
    let stopped_at = peer.wait_for("any tick", |_| true).tick;
    peer.wait_for("the watchdog holding amplitude 0", |x| {
        x.tick > stopped_at + WATCHDOG_TICKS + 100
            && x.flags & FLAG_WATCHDOG != 0
            && x.applied_amplitude_n == 0.0
    });
    signal(c.pid(), libc::SIGCONT);
    peer.wait_for("a fresh command applied after the hang", |x| {
        x.last_command_seq > HELD && x.flags & FLAG_WATCHDOG == 0
    });
    signal(p.pid(), libc::SIGINT);
    let (st, err) = p.finish(GUARD);
    assert!(st.success(), "{err}");
    let (st, err) = c.finish(GUARD);
    assert!(st.success(), "{err}");

    let report: PlantReport = report(&dir.join("plant-report.json"));
    assert_eq!(report.commands_stale, 1, "{report:#?}");
    assert_eq!(report.watchdog_trips, 1, "{report:#?}");
    assert_eq!(report.controller_outages, 1, "{report:#?}");
    let rec = recording(&dir);
    let samples = contiguous_samples(&rec);
    // The held command arrived, answering a sample older than the watchdog
    // time, and was flagged stale...
    let held = rec
        .commands()
        .find(|c| c.seq == HELD)
        .expect("command HELD recorded");
    let stale: Vec<_> = rec
        .events()
        .filter(|e| e.kind == EventKind::CommandStale)
        .collect();
    assert_eq!(stale.len(), 1, "{stale:?}");
    assert_eq!(stale[0].value, HELD as f64);
    let age_ticks = stale[0].tick - held.answers_tick;
    assert!(age_ticks > WATCHDOG_TICKS, "stale by {age_ticks} ticks");
    // ...and never applied: no sample ever shows it as the last applied.
    assert!(samples.iter().all(|x| x.last_command_seq != HELD));
    assert!(samples.iter().any(|x| x.last_command_seq == HELD - 1));
    // (Its successors may arrive in one tick: the newest shows.)
    assert!(samples.iter().any(|x| x.last_command_seq > HELD));
    let o = outage(&samples);
    check_trip_and_ramp(&o);
    let resumed = o.resumed.expect("resumed");
    let from_recording = (resumed - o.last_applied) as f64 * TICK_S;
    assert!((report.controller_outage_s - from_recording).abs() < 1.5 * TICK_S);
    println!(
        "controller hang: trip {:.3} s after the last command, ramp {:.3} s, stale command {HELD} was {:.3} s old, outage {:.3} s",
        (o.trip - o.last_applied) as f64 * TICK_S,
        (o.safe - o.trip) as f64 * TICK_S,
        age_ticks as f64 * TICK_S,
        from_recording
    );
}

// ---- 3. plant killed ----

#[test]
fn plant_killed_the_controller_says_so_and_the_recording_holds_the_run() {
    let s = Scratch::new("plantkill");
    let dir = s.path("run");
    let mut p = Watched::spawn(&mut plant(&s.instance, &dir, &["--duration", "120"]));
    p.wait_for("surfvib-plant: ready", GUARD);
    let mut c = Watched::spawn(&mut controller(&s.instance, &dir, &[]));
    c.wait_for("surfvib-controller: ready", GUARD);
    let mut peer = Peer::open(&s.instance);
    let seen = peer.wait_for("sim time 2.5 s", |x| x.sim_time_s >= 2.5);
    drop(peer);
    signal(p.pid(), libc::SIGKILL);
    let (st, _) = p.finish(GUARD);
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&st),
        Some(libc::SIGKILL)
    );
    let (st, err) = c.finish(GUARD);
    assert_eq!(st.code(), Some(3), "{err}");
    assert!(err.contains("plant is gone"), "{err}");
    let cr: ControllerReport = report(&dir.join("controller-report.json"));
    assert_eq!(cr.ending, "plant_gone");
    let silent = cr
        .plant_silent_s
        .unwrap_or_else(|| panic!("plant_silent_s is not a number in {cr:#?}"));
    // Everything up to the crash but the last open chunk (<= 0.5 s of sim
    // time) is in the file, readable, tick by tick.
    let rec = recording(&dir);
    assert!(!rec.complete);
    let samples = contiguous_samples(&rec);
    let last = samples.last().unwrap().tick;
    assert!(
        last >= 1000,
        "last recorded tick {last}, seen {}",
        seen.tick
    );
    assert!(rec.commands().count() as u64 <= cr.commands_sent);
    println!(
        "plant kill: the controller noticed after {silent:.3} s of silence; the recording holds ticks 0..={last} ({:.3} s), the test had seen tick {} before the kill",
        last as f64 * TICK_S,
        seen.tick
    );
}

// ---- 4. stale shared memory ----

#[test]
fn a_killed_run_leaves_shared_memory_that_the_next_run_on_the_id_cleans() {
    let s = Scratch::new("stale");
    let l = launch(&s, &s.path("first"), "120", &[]);
    let killed = pids_with(&["--instance", &s.instance]);
    for &pid in &killed {
        signal(pid, libc::SIGKILL);
    }
    let _ = l.finish(GUARD);
    // A killed process holds its node's lock until the kernel has torn it
    // down (unmapping its shared memory takes a moment under load): only
    // when it is a zombie or gone does the next run see a dead run.
    let deadline = Instant::now() + GUARD;
    for pid in killed {
        while !matches!(proc_state(pid), 'Z' | '?') {
            assert!(Instant::now() < deadline, "pid {pid} did not end");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let left = shm_files(&s.instance);
    assert!(!left.is_empty(), "the killed run left nothing to clean");
    let mut second = Watched::spawn(Command::new(surfvib()).args([
        "run",
        "--lockstep",
        "--duration",
        "2",
        "--controller",
        "fixed",
        "--instance",
        &s.instance,
        "--out",
        s.path("second").to_str().unwrap(),
        "--json",
    ]));
    let (st, err) = {
        second.wait_for("surfvib-plant: ready", GUARD);
        second.finish(GUARD)
    };
    assert!(st.success(), "{err}");
    let r: RunReport = report(&s.path("second").join("run-report.json"));
    assert_eq!(r.sim_time_s, 2.0);
    assert_eq!(r.commands_applied, 20, "{r:#?}");
    assert!(
        shm_files(&s.instance).is_empty(),
        "left after the clean run: {:?}",
        shm_files(&s.instance)
    );
    println!(
        "stale shared memory: {} files left by the killed run, none after the next run",
        left.len()
    );
}

fn shm_files(instance: &str) -> Vec<String> {
    let prefix = format!("surfvib_{instance}_");
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect()
}

// ---- 5. slow recorder ----

#[test]
fn a_recorder_slower_than_the_plant_drops_and_counts_a_normal_one_drops_nothing() {
    let s = Scratch::new("slowdisk");
    let run = |dir: &str, slow: bool| {
        let out = s.path(dir);
        let mut cmd = Command::new(surfvib());
        cmd.args([
            "run",
            "--duration",
            "3",
            "--controller",
            "fixed",
            "--instance",
            &s.instance_n(u32::from(slow)),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        if slow {
            // 2 ms per record: at most 500 records/s against the plant's
            // 2000 (sample + ground truth each tick); a 500-record queue.
            cmd.env("SURFVIB_FAULT_RECORD_DELAY_US", "2000")
                .env("SURFVIB_FAULT_RECORD_QUEUE", "500");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", text(&o.stderr));
        let r: RunReport = serde_json::from_slice(&o.stdout).unwrap();
        (r, recording(&out), text(&o.stderr))
    };
    let (normal, rec, _) = run("normal", false);
    assert_eq!(normal.dropped_records, 0, "{normal:#?}");
    assert_eq!(contiguous_samples(&rec).len() as u64, normal.ticks + 1);

    let (slow, rec, err) = run("slow", true);
    assert!(
        err.contains("fault injection: the recorder sleeps 2000 us"),
        "{err}"
    );
    let dropped = slow.dropped_records;
    assert!(dropped > 0, "{slow:#?}");
    // The plant never waited: every tick ran, in simulated time.
    assert_eq!(slow.sim_time_s, 3.0);
    assert_eq!(slow.ticks, 3000);
    assert!(
        slow.warnings
            .iter()
            .any(|w| w.contains(&format!("{dropped} records dropped"))),
        "{slow:#?}"
    );
    let plant: PlantReport = report(&s.path("slow").join("plant-report.json"));
    let recorded = rec.samples().count() as u64;
    assert_eq!(recorded, plant.recorded.samples);
    assert!(recorded < 3001);
    let lat = |r: &RunReport| (r.latency_us.tick_lateness.p99, r.overruns);
    println!(
        "slow recorder: {dropped} records dropped, {recorded} of 3001 samples recorded; tick lateness p99 / overruns: slow {:?}, normal {:?}",
        lat(&slow),
        lat(&normal)
    );
}

// ---- 6. output not writable, disk full ----

#[test]
fn an_unwritable_output_directory_is_refused_before_the_run() {
    let s = Scratch::new("unwritable");
    let file = s.path("a-file");
    std::fs::write(&file, "x").unwrap();
    let under_file = file.join("run");
    for dir in [
        Path::new("/proc/surfvib-cannot-write"),
        under_file.as_path(),
    ] {
        let o = Command::new(surfvib())
            .args([
                "run",
                "--lockstep",
                "--duration",
                "1",
                "--instance",
                &s.instance,
                "--out",
                dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = failed_with(&o, 2);
        assert!(err.contains(dir.to_str().unwrap()), "{err}");
        assert_none_left(&s.instance);
    }
}

#[test]
fn a_full_disk_stops_the_run_naming_the_path() {
    let s = Scratch::new("diskfull");
    let out = s.path("run");
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink("/dev/full", out.join("recording.mcap")).unwrap();
    let o = Command::new(surfvib())
        .args([
            "run",
            "--lockstep",
            "--duration",
            "2",
            "--controller",
            "fixed",
            "--instance",
            &s.instance,
            "--out",
            out.to_str().unwrap(),
            // The directory holds the symlink: not empty.
            "--overwrite",
        ])
        .output()
        .unwrap();
    let err = failed_with(&o, 1);
    let path = out.join("recording.mcap");
    let last = err.lines().last().unwrap_or("");
    assert!(
        last.contains(path.to_str().unwrap()) && last.contains("No space left on device"),
        "the final message names the path and the cause: {err}"
    );
    assert_none_left(&s.instance);
}

#[test]
fn a_disk_filling_mid_run_stops_it_cleanly_and_keeps_what_was_written() {
    // A real write failure mid-run without root or a tmpfs: a file-size
    // limit (RLIMIT_FSIZE, SIGXFSZ ignored) makes write(2) fail with EFBIG
    // once the recording reaches it.
    const LIMIT: u64 = 96 * 1024;
    let s = Scratch::new("fsize");
    let dir = s.path("run");
    let mut cmd = plant(
        &s.instance,
        &dir,
        &[
            "--duration",
            "120",
            "--wait-for-controller-s",
            "0",
            "--plot-series",
        ],
    );
    // SAFETY: between fork and exec only async-signal-safe calls.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: LIMIT,
                rlim_max: LIMIT,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let p = Watched::spawn(&mut cmd);
    let (st, err) = p.finish(GUARD);
    assert_eq!(st.code(), Some(1), "{err}");
    let path = dir.join("recording.mcap");
    assert!(
        err.contains(&format!("writing {}", path.display())) && err.contains("File too large"),
        "{err}"
    );
    assert!(err.contains("the run stopped at tick"), "{err}");
    let report: PlantReport = report(&dir.join("plant-report.json"));
    assert!(report.stopped_early);
    // The pictures' series would miss what the recording could not take:
    // none are handed over (the launcher then reads the recording).
    assert!(!dir.join(surfvib_plant::recording::SERIES_FILE).exists());
    let rec = recording(&dir);
    let samples = contiguous_samples(&rec);
    println!(
        "disk full mid-run: stopped at {} s simulated; the {}-byte recording holds ticks 0..={}",
        report.sim_time_s,
        std::fs::metadata(&path).unwrap().len(),
        samples.last().unwrap().tick
    );
}

// ---- 7. another protocol version or payload type ----

/// A PlantSample of a layout this build does not know.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_PlantSample_v3")]
struct ForeignSample {
    protocol_version: u32,
    flags: u32,
    tick: u64,
    more: [f64; 20],
}

/// A Command of a layout this build does not know.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_Command_v2")]
struct ForeignCommand {
    protocol_version: u32,
    enable: u32,
    seq: u64,
    more: [f64; 8],
}

#[test]
fn peers_with_another_payload_type_are_refused_naming_both() {
    let s = Scratch::new("ptype");
    // A foreign plant made the samples service: our controller refuses it.
    {
        let inst = Instance::new(&s.instance_n(1)).unwrap();
        let node = inst.node("plant").unwrap();
        let _svc = node
            .service_builder(&inst.service_name(Service::Samples))
            .publish_subscribe::<ForeignSample>()
            .create()
            .unwrap();
        let o = controller(inst.id(), &s.path("c"), &[]).output().unwrap();
        let err = failed_with(&o, 2);
        assert!(
            err.contains("surfvib_PlantSample_v3") && err.contains("surfvib_PlantSample_v2"),
            "{err}"
        );
    }
    // A foreign controller made the commands service: our plant refuses it.
    {
        let inst = Instance::new(&s.instance_n(2)).unwrap();
        let node = inst.node("controller").unwrap();
        let _svc = node
            .service_builder(&inst.service_name(Service::Commands))
            .publish_subscribe::<ForeignCommand>()
            .create()
            .unwrap();
        let o = plant(inst.id(), &s.path("p"), &["--duration", "1"])
            .output()
            .unwrap();
        let err = failed_with(&o, 1);
        assert!(
            err.contains("surfvib_Command_v2") && err.contains("surfvib_Command_v1"),
            "{err}"
        );
    }
}

#[test]
fn commands_of_another_protocol_version_are_rejected_naming_both() {
    let s = Scratch::new("pversion");
    let dir = s.path("run");
    let mut p = Watched::spawn(&mut plant(&s.instance, &dir, &["--duration", "120"]));
    p.wait_for("surfvib-plant: ready", GUARD);
    let mut peer = Peer::open(&s.instance);
    for k in 1..=3u64 {
        peer.send(true, 10e3, 10.0, PROTOCOL_VERSION + 1);
        peer.wait_for("the rejection counted", |x| x.rejected_commands == k);
    }
    p.wait_for(
        &format!(
            "protocol version {}, this plant speaks version {PROTOCOL_VERSION}",
            PROTOCOL_VERSION + 1
        ),
        GUARD,
    );
    signal(p.pid(), libc::SIGINT);
    let (st, err) = p.finish(GUARD);
    assert!(st.success(), "{err}");
    let r: PlantReport = report(&dir.join("plant-report.json"));
    assert_eq!(r.commands_wrong_version, 3, "{r:#?}");
    assert_eq!(r.commands_applied, 0, "{r:#?}");
    let rec = recording(&dir);
    let refused = rec
        .events()
        .filter(|e| e.kind == EventKind::CommandRefusedWrongVersion)
        .count();
    assert_eq!(refused, 3, "one event per command of another version");
    assert!(rec
        .samples()
        .all(|x| x.last_command_seq == 0 && x.applied_amplitude_n == 0.0));
}

// ---- bad commands end to end ----

#[test]
fn bad_commands_are_rejected_counted_and_never_reach_the_model() {
    let s = Scratch::new("badcmd");
    let dir = s.path("run");
    let mut p = Watched::spawn(&mut plant(&s.instance, &dir, &["--duration", "120"]));
    p.wait_for("surfvib-plant: ready", GUARD);
    let mut peer = Peer::open(&s.instance);
    // (amplitude N, frequency Hz); the plant's limits are 0..50 kN, 0.5..40 Hz.
    let bad = [
        (f64::NAN, 10.0),
        (10e3, f64::NAN),
        (f64::INFINITY, 10.0),
        (10e3, f64::NEG_INFINITY),
        (-5e3, 10.0),
        (10e3, -10.0),
        (60e3, 10.0),
        (10e3, 100.0),
        (10e3, 0.0),
    ];
    let idle = peer.wait_for("any tick", |_| true).applied_frequency_hz;
    for (k, (a, f)) in bad.iter().enumerate() {
        peer.send(true, *a, *f, PROTOCOL_VERSION);
        peer.wait_for("the rejection counted", |x| {
            x.rejected_commands == k as u64 + 1
        });
    }
    let good = peer.send(true, 10e3, 12.0, PROTOCOL_VERSION);
    peer.wait_for("the good command applied", |x| x.last_command_seq == good);
    signal(p.pid(), libc::SIGINT);
    let (st, err) = p.finish(GUARD);
    assert!(st.success(), "{err}");

    let r: PlantReport = report(&dir.join("plant-report.json"));
    assert_eq!(r.commands_rejected, bad.len() as u64, "{r:#?}");
    assert_eq!(r.commands_applied, 1, "{r:#?}");
    let rec = recording(&dir);
    assert_eq!(
        rec.commands().count(),
        bad.len() + 1,
        "every command recorded as received"
    );
    let samples = contiguous_samples(&rec);
    // What the model was driven with is the applied setting in each sample.
    for x in &samples {
        assert!(
            x.applied_amplitude_n.is_finite() && (0.0..=50e3).contains(&x.applied_amplitude_n),
            "{x:?}"
        );
        assert!(
            x.applied_frequency_hz.is_finite() && (0.5..=40.0).contains(&x.applied_frequency_hz),
            "{x:?}"
        );
        if x.last_command_seq == 0 {
            assert_eq!(
                (x.applied_amplitude_n, x.applied_frequency_hz),
                (0.0, idle),
                "tick {}",
                x.tick
            );
        }
    }
    assert!(rec
        .truths()
        .all(|g| g.wob_n.is_finite() && g.rms_max_m_s2.is_finite()));
    assert!(
        samples.iter().any(|x| x.applied_frequency_hz > idle),
        "the good command was applied"
    );
    // One event per refused command, the reason in its name, its seq as value.
    use EventKind::CommandRefusedNotFinite as NotFinite;
    use EventKind::{CommandRefusedAmplitude as Amp, CommandRefusedFrequency as Freq};
    let refused: Vec<(EventKind, f64)> = rec
        .events()
        .filter(|e| e.kind.name().starts_with("command_refused"))
        .map(|e| (e.kind, e.value))
        .collect();
    let want = [
        NotFinite, NotFinite, NotFinite, NotFinite, Amp, Freq, Amp, Freq, Freq,
    ];
    let want: Vec<(EventKind, f64)> = want
        .iter()
        .enumerate()
        .map(|(k, &kind)| (kind, k as f64 + 1.0))
        .collect();
    assert_eq!(refused, want);
}

// ---- a model that diverges ----

#[test]
fn a_diverged_model_stops_the_run_naming_the_tick_and_the_node() {
    let s = Scratch::new("diverged");
    let dir = s.path("run");
    let out = Command::new(surfvib())
        .args([
            "run",
            "--lockstep",
            "--duration",
            "3",
            "--instance",
            &s.instance,
        ])
        .arg("--out")
        .arg(&dir)
        .env("SURFVIB_FAULT_NAN_AT_TICK", "500")
        .stdin(std::process::Stdio::null())
        .output()
        .expect("surfvib runs");
    let err = failed_with(&out, 1);
    assert!(
        err.contains("diverged") && err.contains("tick 500"),
        "{err}"
    );
    // Read as the typed report: a null (a non-finite number written) in a
    // plain number field would fail here.
    let report: PlantReport = report(&dir.join("plant-report.json"));
    let d = report.diverged.as_ref().expect("diverged");
    assert_eq!(d.tick, 500, "{report:?}");
    assert!(d.md_m.is_finite(), "{d:?}");
    // Every number the report holds stays a number: the statistics stop at
    // the last finite tick.
    assert!(report.rms_max_g.is_finite(), "{report:?}");
    // The recording holds every tick up to the one that diverged, that one
    // last (FLAG_FINAL) with numbers, not NaN.
    let rec = recording(&dir);
    let samples = contiguous_samples(&rec);
    let last = samples.last().unwrap();
    assert_eq!(last.tick, 500);
    assert!(last.flags & surfvib_shared::wire::FLAG_FINAL != 0);
    assert!(samples.iter().all(|x| x.hook_load_n.is_finite()
        && x.wob_n.is_finite()
        && x.surface_rms_m_s2.is_finite()));
    assert!(rec
        .truths()
        .all(|g| g.wob_n.is_finite() && g.rms_max_m_s2.is_finite()));
    assert_none_left(&s.instance);
}

// ---- one instance, one run directory ----

#[test]
fn a_second_run_on_a_live_instance_is_refused_naming_the_first() {
    let s = Scratch::new("sameinst");
    let first = launch(&s, &s.path("first"), "120", &[]);
    let second = run_surfvib(&[
        "run",
        "--lockstep",
        "--duration",
        "1",
        "--instance",
        &s.instance,
        "--out",
        s.path("second").to_str().unwrap(),
    ]);
    let err = failed_with(&second, 2);
    assert!(
        err.contains("in use") && err.contains("surfvib-plant (pid"),
        "{err}"
    );
    assert!(!s.path("second").exists(), "the refused run wrote nothing");
    // The plant binary on its own refuses too.
    let plant = Command::new(sibling("surfvib-plant"))
        .args(["--instance", &s.instance, "--lockstep", "--duration", "1"])
        .output()
        .expect("surfvib-plant runs");
    let err = failed_with(&plant, 2);
    assert!(err.contains("a plant already runs"), "{err}");
    signal(first.pid(), libc::SIGINT);
    let (st, err) = first.finish(GUARD);
    assert_eq!(st.code(), Some(130), "{err}");
    assert_none_left(&s.instance);
}

#[test]
fn a_used_run_directory_is_refused_unless_overwrite() {
    let s = Scratch::new("reuse");
    let dir = s.path("run");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "run",
            "--lockstep",
            "--duration",
            "1",
            "--controller",
            "fixed",
            "--out",
            dir.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        a.iter().map(|x| x.to_string()).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        run_surfvib(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let ok = run(&[]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok.stderr));
    let first_bytes = std::fs::read(dir.join("recording.mcap")).unwrap();
    std::fs::write(dir.join("my-notes.txt"), "keep me").unwrap();
    let refused = run(&[]);
    let err = failed_with(&refused, 2);
    assert!(
        err.contains("not empty") && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.join("recording.mcap")).unwrap(),
        first_bytes,
        "the earlier recording is untouched"
    );
    let again = run(&["--overwrite"]);
    assert_eq!(again.status.code(), Some(0), "{}", text(&again.stderr));
    assert!(recording(&dir).complete);
    assert_eq!(
        std::fs::read_to_string(dir.join("my-notes.txt")).unwrap(),
        "keep me"
    );
}

// ---- the terminal closes, the launcher dies ----

/// Waits until no process of `instance` is left, or panics after GUARD.
fn wait_none_left(instance: &str) {
    let from = Instant::now();
    while !pids_with(&["--instance", instance]).is_empty() {
        assert!(from.elapsed() < GUARD, "processes of {instance} still run");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `surfvib run` in real time with the fixed law on the scratch's instance,
/// `duration` s, plus `extra` flags; returns once its controller is ready.
fn launch(s: &Scratch, dir: &Path, duration: &str, extra: &[&str]) -> Watched {
    let mut l = Watched::spawn(
        Command::new(surfvib())
            .args(["run", "--duration", duration, "--controller", "fixed"])
            .args(["--instance", &s.instance, "--out", dir.to_str().unwrap()])
            .args(extra),
    );
    l.wait_for("surfvib-controller: ready", GUARD);
    l
}

/// A real-time run of 120 s, started, ready and commanding.
fn long_run(s: &Scratch, dir: &Path) -> Watched {
    let l = launch(s, dir, "120", &[]);
    std::thread::sleep(Duration::from_millis(500));
    l
}

#[test]
fn a_closed_terminal_stops_the_run_cleanly() {
    let s = Scratch::new("sighup");
    let dir = s.path("run");
    let l = long_run(&s, &dir);
    signal(l.pid(), libc::SIGHUP);
    let (st, err) = l.finish(GUARD);
    assert_eq!(st.code(), Some(130), "{err}");
    wait_none_left(&s.instance);
    let rec = recording(&dir);
    assert!(rec.complete, "the recording was closed");
    contiguous_samples(&rec);
    for f in [
        "plant-report.json",
        "run-report.json",
        "controller-report.json",
    ] {
        assert!(dir.join(f).exists(), "{f} written");
    }
    assert!(!dir.join("recording.mcap.tmp").exists());
    assert!(
        shm_files(&s.instance).is_empty(),
        "{:?}",
        shm_files(&s.instance)
    );
}

#[test]
fn a_killed_launcher_takes_its_children_with_it_and_they_close_the_recording() {
    let s = Scratch::new("launcherkill");
    let dir = s.path("run");
    let l = long_run(&s, &dir);
    signal(l.pid(), libc::SIGKILL);
    let _ = l.finish(GUARD);
    // Not 120 s: the plant and controller get SIGTERM when the launcher dies.
    wait_none_left(&s.instance);
    let rec = recording(&dir);
    assert!(rec.complete, "the plant closed the recording");
    let samples = contiguous_samples(&rec);
    assert!(samples.last().unwrap().sim_time_s < 60.0);
    assert!(dir.join("plant-report.json").exists());
    // The launcher could not clean its own node: the last child out did.
    assert!(
        shm_files(&s.instance).is_empty(),
        "{:?}",
        shm_files(&s.instance)
    );
}

#[test]
fn a_plant_stopped_by_someone_else_makes_the_run_fail_with_a_warning() {
    let s = Scratch::new("plantterm");
    let dir = s.path("run");
    let l = long_run(&s, &dir);
    let plants = pids_with(&["surfvib-plant", "--instance", &s.instance]);
    assert_eq!(plants.len(), 1, "{plants:?}");
    signal(plants[0], libc::SIGTERM);
    let (st, err) = l.finish(GUARD);
    assert_eq!(st.code(), Some(1), "{err}");
    let report: RunReport = report(&dir.join("run-report.json"));
    let warnings = report.warnings.join("\n");
    assert!(
        warnings.contains("stopped by a signal this launcher did not send"),
        "{warnings}"
    );
    assert!(recording(&dir).complete);
    wait_none_left(&s.instance);
}

#[test]
fn a_dead_controller_in_lockstep_costs_three_timeouts_not_one_per_boundary() {
    let s = Scratch::new("lockdead");
    let dir = s.path("run");
    let mut p = Watched::spawn(&mut plant(
        &s.instance,
        &dir,
        &["--lockstep", "--duration", "300"],
    ));
    p.wait_for("surfvib-plant: ready", GUARD);
    let mut c = Watched::spawn(&mut controller(&s.instance, &dir, &[]));
    c.wait_for("surfvib-controller: ready", GUARD);
    std::thread::sleep(Duration::from_millis(100));
    signal(c.pid(), libc::SIGKILL);
    let _ = c.finish(GUARD);
    // Before, the plant waited its 1 s timeout at each of the remaining
    // ~3000 control boundaries (about 50 minutes).
    let (st, err) = p.finish(GUARD);
    assert_eq!(st.code(), Some(0), "{err}");
    let r: PlantReport = report(&dir.join("plant-report.json"));
    assert_eq!(r.ticks, 300_000, "{r:?}");
    assert_eq!(r.lockstep_timeouts, LOCKSTEP_GIVE_UP, "{r:?}");
    assert_eq!(r.lockstep_gave_up, 1, "{r:?}");
    assert!(r.watchdog_trips >= 1, "{r:?}");
    let rec = recording(&dir);
    contiguous_samples(&rec);
    assert_eq!(
        rec.events()
            .filter(|e| e.kind == EventKind::LockstepGaveUp)
            .count(),
        1
    );
}

#[test]
fn a_restarted_controller_resumes_the_lockstep_waits_at_the_next_boundary() {
    use surfvib_plant::rt::recorder::Record;
    let s = Scratch::new("lockresume");
    let dir = s.path("run");
    let ctl_dir = s.path("ctl");
    let mut p = Watched::spawn(&mut plant(
        &s.instance,
        &dir,
        &["--lockstep", "--duration", "300"],
    ));
    p.wait_for("surfvib-plant: ready", GUARD);
    let mut c = Watched::spawn(&mut controller(&s.instance, &ctl_dir, &[]));
    c.wait_for("surfvib-controller: ready", GUARD);
    std::thread::sleep(Duration::from_millis(100));
    signal(c.pid(), libc::SIGKILL);
    let _ = c.finish(GUARD);
    // After its three timeouts the plant runs at full speed. The controller
    // comes back (this test's peer, seq 1 again) with one answer to a sample
    // that is not a boundary's (in lockstep the plant publishes only a
    // boundary's sample and the one before it); the plant being ticks ahead
    // by the time it arrives, it arrives at the start of some tick, almost
    // never in the plant's read just after a boundary sample.
    let mut peer = Peer::open(&s.instance);
    peer.wait_for("the tick before a boundary, past 20000 (given up)", |x| {
        x.tick > 20_000 && x.tick % 100 == 99
    });
    peer.send(true, 10e3, 10.0, PROTOCOL_VERSION);
    let (st, err) = p.finish(GUARD);
    assert_eq!(st.code(), Some(0), "{err}");
    let r: PlantReport = report(&dir.join("plant-report.json"));
    assert_eq!(
        r.lockstep_gave_up, 2,
        "gave up, resumed, gave up again: {r:?}"
    );
    // Where the peer's command arrived: after the sample of the tick before
    // it, in the recording's order.
    let rec = recording(&dir);
    let mut last_tick = 0;
    let mut gave_up = false;
    let mut arrival = None;
    let mut resumed = None;
    for m in &rec.messages {
        match &m.record {
            Record::Sample(x) => last_tick = x.tick,
            Record::Event(e) if e.kind == EventKind::LockstepGaveUp => gave_up = true,
            Record::Event(e) if e.kind == EventKind::LockstepResumed => resumed = Some(e.tick),
            Record::Command(c) if gave_up && c.seq == 1 && c.answers_tick > 20_000 => {
                arrival = Some(last_tick + 1)
            }
            _ => {}
        }
    }
    let arrival = arrival.expect("the peer's command is recorded");
    let resumed = resumed.expect("the waits resumed (a lockstep_resumed event)");
    assert!(
        resumed + 1 >= arrival && resumed < arrival + 100,
        "the first command arrived at tick {arrival}, the waits resumed at tick {resumed} \
         (the next 100 ms boundary at the latest)"
    );
}

/// A real-time 8 s run whose built-in controller gets `sig` from the test
/// (not the launcher) after 1.5 s: the plant holds its safe state and runs
/// to the end, the launcher exits 1. Returns the scratch and the run directory.
fn controller_ended_by(test: &str, sig: i32) -> (Scratch, std::path::PathBuf) {
    let s = Scratch::new(test);
    let dir = s.path("run");
    let l = launch(&s, &dir, "8", &["--amplitude", "10", "--frequency", "10"]);
    // Let it command for a while: the watchdog arms at the first command.
    std::thread::sleep(Duration::from_millis(1500));
    let controllers = pids_with(&["surfvib-controller", "--instance", &s.instance]);
    assert_eq!(controllers.len(), 1, "{controllers:?}");
    signal(controllers[0], sig);
    let (st, err) = l.finish(GUARD);
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("held its safe state"), "{err}");
    let plant: PlantReport = report(&dir.join("plant-report.json"));
    assert_eq!(plant.ticks, 8000, "the plant ran to the end: {plant:?}");
    assert!(plant.watchdog_trips >= 1, "{plant:?}");
    let rec = recording(&dir);
    assert!(rec.complete);
    contiguous_samples(&rec);
    wait_none_left(&s.instance);
    (s, dir)
}

#[test]
fn an_unscripted_controller_kill_leaves_the_plant_safe_and_the_run_complete() {
    let (_s, dir) = controller_ended_by("ctlkill", libc::SIGKILL);
    let report: RunReport = report(&dir.join("run-report.json"));
    assert!(
        report.warnings.join("\n").contains("the controller"),
        "{report:?}"
    );
}

#[test]
fn a_controller_stopped_by_someone_else_leaves_the_plant_safe_and_fails_the_run() {
    let (_s, dir) = controller_ended_by("ctlterm", libc::SIGTERM);
    let ctl: ControllerReport = report(&dir.join("controller-report.json"));
    assert_eq!(ctl.ending, "stopped", "{ctl:?}");
    assert_eq!(ctl.stopped_by_signal.as_deref(), Some("SIGTERM"), "{ctl:?}");
    let warnings = report::<RunReport>(&dir.join("run-report.json"))
        .warnings
        .join("\n");
    let at = format!(
        "the controller was stopped by a signal this launcher did not send (SIGTERM), at {:.3} s of simulated time (tick {})",
        ctl.last_sim_time_s.unwrap(),
        ctl.last_tick.unwrap()
    );
    assert!(warnings.contains(&at), "{warnings}\nwanted: {at}");
}

/// Names in `dir` ending in `.tmp`.
fn tmp_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

/// A lockstep run whose launcher stops itself (fault injection) halfway
/// through the copy that adds the run report to the recording; `sig` is
/// sent then (with SIGCONT after it). Asserts the recording is intact and
/// no `.tmp` is left; returns the exit status and stderr.
fn signal_during_rewrite(s: &Scratch, sig: i32) -> (std::process::ExitStatus, String) {
    let dir = s.path("run");
    let l = Watched::spawn(
        Command::new(surfvib())
            .args([
                "run",
                "--lockstep",
                "--duration",
                "3",
                "--controller",
                "fixed",
            ])
            .args(["--instance", &s.instance, "--out", dir.to_str().unwrap()])
            // After the first of the copy's pieces (a 3 s run's file
            // is about 0.5 MB, two pieces of 256 KiB).
            .env("SURFVIB_FAULT_STOP_IN_REWRITE", "1"),
    );
    wait_stopped(l.pid());
    // The copy is open and unnamed: nothing of it is in the directory.
    let open: Vec<String> = std::fs::read_dir(format!("/proc/{}/fd", l.pid()))
        .unwrap()
        .flatten()
        .filter_map(|e| std::fs::read_link(e.path()).ok())
        .map(|p| p.to_string_lossy().into_owned())
        .filter(|p| p.starts_with(dir.to_str().unwrap()))
        .collect();
    assert!(
        open.iter().any(|p| p.ends_with("(deleted)")),
        "no unnamed copy open: {open:?}"
    );
    assert!(tmp_files(&dir).is_empty(), "{:?}", tmp_files(&dir));
    signal(l.pid(), sig);
    signal(l.pid(), libc::SIGCONT);
    let (st, err) = l.finish(GUARD);
    assert!(tmp_files(&dir).is_empty(), "{:?}", tmp_files(&dir));
    // The original is there, closed, with every tick, without the run report.
    let rec = recording(&dir);
    assert!(rec.complete, "{:?}", rec.incomplete);
    assert!(rec.damaged.is_empty(), "{:?}", rec.damaged);
    let samples = contiguous_samples(&rec);
    assert_eq!(samples.last().unwrap().tick, 3000);
    assert!(rec.attachment("plant-report.json").is_some());
    assert!(rec.attachment("run-report.json").is_none());
    (st, err)
}

#[test]
fn a_launcher_killed_while_it_rewrites_the_recording_leaves_it_intact_and_no_tmp() {
    let s = Scratch::new("rewritekill");
    let (st, err) = signal_during_rewrite(&s, libc::SIGKILL);
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&st),
        Some(libc::SIGKILL),
        "{err}"
    );
}

#[test]
fn a_launcher_stopped_while_it_rewrites_the_recording_abandons_the_copy() {
    for (n, sig) in [libc::SIGTERM, libc::SIGINT, libc::SIGHUP]
        .into_iter()
        .enumerate()
    {
        let s = Scratch::new(&format!("rewriteterm{n}"));
        let (st, err) = signal_during_rewrite(&s, sig);
        assert_eq!(st.code(), Some(130), "{err}");
        assert!(
            err.contains("the run report was not added to the recording"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

// ---- too few file descriptors, too little address space ----

/// `BINARY ARGS` under `bash -c 'ulimit LIMIT; exec ...'`: exits 1 (not by a
/// signal, no panic) with a message naming `resource`, and leaves no
/// process and no shared memory of the instance.
fn refused_under(limit: &str, resource: &str, s: &Scratch, exe: &Path, args: &[&str]) {
    let mut cmd = format!("ulimit {limit} && exec {}", exe.display());
    for a in args {
        cmd.push(' ');
        cmd.push_str(a);
    }
    let o = Command::new("bash").args(["-c", &cmd]).output().unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{limit} {exe:?}: {err}");
    assert!(err.contains(resource), "{limit} {exe:?}: {err}");
    assert!(err.contains("needs at least"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(pids_with(&["--instance", &s.instance]).is_empty());
    let left = shm_files(&s.instance);
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn too_few_open_files_or_too_little_address_space_are_refused_naming_the_limit() {
    let s = Scratch::new("rlimits");
    let out = s.path("run");
    let out = out.to_str().unwrap();
    let run_line = format!(
        "run --lockstep --duration 1 --controller fixed --instance {} --out {out}",
        s.instance
    );
    let run: Vec<&str> = run_line.split(' ').collect();
    let plant = ["--instance", &s.instance, "--lockstep", "--duration", "1"];
    let ctl = ["--instance", &s.instance, "--startup-timeout-s", "1"];
    // 20 and 24 descriptors: before the check, the plant failed with
    // UnableToCreatePortTag and the controller called a live plant gone;
    // 16 and 38 MiB of address space: the plant aborted on an allocation
    // or panicked spawning its tick thread.
    for limit in ["-n 20", "-n 24"] {
        refused_under(limit, "RLIMIT_NOFILE", &s, &surfvib(), &run);
        refused_under(
            limit,
            "RLIMIT_NOFILE",
            &s,
            &sibling("surfvib-plant"),
            &plant,
        );
        refused_under(
            limit,
            "RLIMIT_NOFILE",
            &s,
            &sibling("surfvib-controller"),
            &ctl,
        );
    }
    for limit in ["-v 16384", "-v 38912"] {
        refused_under(limit, "RLIMIT_AS", &s, &sibling("surfvib-plant"), &plant);
        refused_under(limit, "RLIMIT_AS", &s, &sibling("surfvib-controller"), &ctl);
    }
    // The launcher is a 13 MB executable: under about 17 MiB Rust's runtime
    // aborts on an allocation before any code of ours runs (its size, not
    // ours to name), so its lowest case is 20 MiB.
    for limit in ["-v 20480", "-v 38912"] {
        refused_under(limit, "RLIMIT_AS", &s, &surfvib(), &run);
    }
    // At the stated needs the run passes, every time: a launcher whose
    // threads each reserved a heap of their own aborted in about 1 of 3.
    for _ in 0..5 {
        let _ = std::fs::remove_dir_all(s.path("run"));
        passes_at_the_stated_needs(&s, &run);
    }
}

fn passes_at_the_stated_needs(s: &Scratch, run: &[&str]) {
    let ok = Command::new("bash")
        .args([
            "-c",
            &format!(
                "ulimit -n {} && ulimit -v {} && exec {} {}",
                surfvib_shared::limits::OPEN_FILES_NEEDED,
                surfvib_shared::limits::ADDRESS_SPACE_NEEDED / 1024,
                surfvib().display(),
                run.join(" ")
            ),
        ])
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok.stderr));
    assert!(recording(&s.path("run")).complete);
}
