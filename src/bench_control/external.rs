//! A law outside this process: `bench control --external CMD`.
//!
//! Each run of the external law is a real `surfvib run --lockstep
//! --controller external` of the job's scenario (this executable, so the
//! plant is the one every other row ran in-process), with `CMD` started
//! beside it through `sh -c` to connect over iceoryx2. In `CMD`,
//! `{instance}` is replaced by the run's instance id, `{period_ms}` by the
//! control period and `{tick_ms}` by the tick, ms; the same are in the
//! environment as `SURFVIB_INSTANCE`, `SURFVIB_PERIOD_MS` and
//! `SURFVIB_TICK_MS` (and on the plant's settings service, where the
//! controller needs nothing from the command line but the instance). The run is scored from the files it leaves: the
//! plant report (WOB, ROP, time at grade, watchdog trips, as the harness
//! reads them from [`PlantCore`](surfvib_plant::rt::core::PlantCore)) and
//! the recording (ground truth per tick for the peak RMS and the WOB
//! blocks; the commands received for their count and total variation).
//!
//! Which process ends first does not decide a run (a controller may exit
//! at the final sample, long before the launcher has written its report
//! and plots): a controller that fails (non-zero, a signal) fails the run
//! whenever it ends; otherwise the run is scored if the launcher succeeded
//! and the recording holds the command answering the last control
//! boundary, the plant's own proof that the controller stayed to the end.
//!
//! A built-in law run this way (`CMD` = `surfvib-controller --law ...`)
//! scores exactly as its in-process row: the test
//! `an_external_controller_scores_as_the_same_law_in_process` checks it.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use surfvib_plant::recording::{read_recording, FILE_NAME};
use surfvib_shared::grade;
use surfvib_shared::units::kn_to_n;

use super::harness::RunSpec;
use super::{Gatherer, RunMetrics};

/// The law name of the external controller's rows.
pub const LAW: &str = "external";

/// How long the external controller may take to exit after the run ended
/// before it is killed, s (a hang guard: the verdict does not depend on it).
const EXIT_GRACE_S: f64 = 5.0;

/// How long the plant may go on without writing its report after the
/// external controller exited 0, s: a hang guard for a controller that
/// left before the plant's final sample (a lockstep plant that never saw a
/// controller waits minutes for one). Once the report is written the
/// launcher gets all the time it needs: its own work after the run (the
/// no-vibration baseline, the plots) takes long under CPU load, and that
/// must not make a normal ending a failure.
const LEFT_GUARD_S: f64 = 60.0;

/// What an external run needs besides the [`RunSpec`].
pub struct ExternalRun<'a> {
    /// The shell command (`{instance}`, `{period_ms}`, `{tick_ms}` are replaced).
    pub command: &'a str,
    /// The directory of the scenario file (a survey path is relative to it).
    pub scenario_dir: &'a Path,
    /// This run's own directory (config, run output, logs); kept.
    pub dir: PathBuf,
    /// The run's instance id ([a-z0-9], unique among concurrent runs).
    pub instance: String,
}

/// Runs the job as two processes plus the user's, and scores it.
pub fn run(r: &RunSpec, x: &ExternalRun) -> Result<RunMetrics, String> {
    surfvib_shared::private_fs::create_dir_all(&x.dir)
        .map_err(|e| format!("creating {}: {e}", x.dir.display()))?;
    let mut config = r.loaded.config.clone();
    if let Some(s) = config.well.survey.as_mut() {
        let abs = x.scenario_dir.join(&*s);
        *s = abs.display().to_string();
    }
    let config_path = x.dir.join("scenario.toml");
    write(&config_path, &config.to_toml())?;
    let out = x.dir.join("run");
    let exe = std::env::current_exe().map_err(|e| format!("locating surfvib: {e}"))?;
    let log = |name: &str| -> Result<std::fs::File, String> {
        let p = x.dir.join(name);
        surfvib_shared::private_fs::create_file(&p).map_err(|e| format!("{}: {e}", p.display()))
    };
    let mut launcher = Command::new(exe)
        .arg("run")
        .arg(&config_path)
        .args(["--lockstep", "--controller", "external", "--instance"])
        .arg(&x.instance)
        .arg("--duration")
        .arg(r.duration_s.to_string())
        .arg("--tick-ms")
        .arg(r.tick_ms.to_string())
        .arg("--period-ms")
        .arg(r.period_ms.to_string())
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(log("run-stdout.txt")?)
        .stderr(log("run-stderr.txt")?)
        .spawn()
        .map_err(|e| format!("starting surfvib run: {e}"))?;
    let command = expand(x.command, &x.instance, r.period_ms, r.tick_ms);
    let controller = Command::new("sh")
        .args(["-c", &command])
        .process_group(0)
        .env("SURFVIB_INSTANCE", &x.instance)
        .env("SURFVIB_PERIOD_MS", r.period_ms.to_string())
        .env("SURFVIB_TICK_MS", r.tick_ms.to_string())
        .stdin(Stdio::null())
        .stdout(log("external-stdout.txt")?)
        .stderr(log("external-stderr.txt")?)
        .spawn();
    let mut controller = match controller {
        Ok(c) => c,
        Err(e) => {
            let _ = launcher.kill();
            let _ = launcher.wait();
            return Err(format!("starting the external controller `{command}`: {e}"));
        }
    };
    let ended = supervise(
        &mut launcher,
        &mut controller,
        &out.join("plant-report.json"),
    );
    let why = match ended {
        Ended::Run(status, _) if !status.success() => Some(format!(
            "`surfvib run` of the external controller failed ({status}); the external controller {}",
            finish(&mut controller)
        )),
        Ended::Run(_, Some(c)) if !c.success() => Some(format!(
            "the external controller `{command}` failed ({c}) after the run ended"
        )),
        Ended::Run(..) => None,
        Ended::ControllerFailed(status) => Some(format!(
            "the external controller `{command}` failed ({status}) before the run ended; the run was stopped"
        )),
        Ended::ControllerLeft => Some(format!(
            "the external controller `{command}` exited 0, but the plant had not ended its run {LEFT_GUARD_S} s later (no plant-report.json): the controller left before the plant's final sample (FLAG_FINAL); the run was stopped"
        )),
    };
    let logs = || {
        format!(
            "last lines of {}: {}; of {}: {}",
            x.dir.join("external-stderr.txt").display(),
            tail(&x.dir.join("external-stderr.txt")),
            x.dir.join("run-stderr.txt").display(),
            tail(&x.dir.join("run-stderr.txt"))
        )
    };
    if let Some(why) = why {
        return Err(format!("{why}; {}", logs()));
    }
    metrics(&out).map_err(|e| format!("the external controller `{command}`: {e}; {}", logs()))
}

/// How an external run ended. Which process ended first does not decide
/// it: the exit statuses and the plant's own records do.
enum Ended {
    /// The launcher ended, and the controller's status (None: it was still
    /// running [`EXIT_GRACE_S`] after the run and was killed).
    Run(ExitStatus, Option<ExitStatus>),
    /// The controller failed (non-zero, a signal) while the run went on:
    /// nobody controls it any more, so it was stopped.
    ControllerFailed(ExitStatus),
    /// The controller exited 0 and the plant had not written its report
    /// [`LEFT_GUARD_S`] later: it was stopped.
    ControllerLeft,
}

/// Waits for the launcher. A controller that fails while the run goes on
/// stops it at once (SIGINT: the launcher stops its plant cleanly and
/// removes the shared memory). A controller that exits 0 may have left at
/// the final sample, before the launcher ends (which it does after its
/// report and plots): the launcher is then awaited, with no deadline once
/// the plant has written `plant_report`; if it has not [`LEFT_GUARD_S`]
/// after the controller left, the run is stopped.
fn supervise(launcher: &mut Child, controller: &mut Child, plant_report: &Path) -> Ended {
    let mut left: Option<Instant> = None;
    loop {
        if let Ok(Some(s)) = launcher.try_wait() {
            let c = match left {
                Some(_) => controller.try_wait().ok().flatten(),
                None => wait_or_kill(controller),
            };
            return Ended::Run(s, c);
        }
        if left.is_none() {
            if let Ok(Some(s)) = controller.try_wait() {
                if !s.success() {
                    stop(launcher);
                    return Ended::ControllerFailed(s);
                }
                left = Some(Instant::now());
            }
        }
        if let Some(at) = left {
            if !plant_report.exists() && at.elapsed() > Duration::from_secs_f64(LEFT_GUARD_S) {
                stop(launcher);
                return Ended::ControllerLeft;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// SIGINT, then SIGKILL if the launcher has not ended after 10 s.
fn stop(launcher: &mut Child) {
    // SAFETY: kill(2) on our own child's pid; no memory is touched.
    unsafe {
        libc::kill(launcher.id() as libc::pid_t, libc::SIGINT);
    }
    let until = Instant::now() + Duration::from_secs(10);
    while Instant::now() < until {
        if let Ok(Some(_)) = launcher.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = launcher.kill();
    let _ = launcher.wait();
}

/// Waits up to [`EXIT_GRACE_S`] for the controller, then kills its whole
/// process group (the shell and what it started): its status, or None if
/// it had to be killed.
fn wait_or_kill(c: &mut Child) -> Option<ExitStatus> {
    let until = Instant::now() + Duration::from_secs_f64(EXIT_GRACE_S);
    loop {
        match c.try_wait() {
            Ok(Some(s)) => return Some(s),
            Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                // SAFETY: kill(2) on the process group we created for it.
                unsafe {
                    libc::kill(-(c.id() as libc::pid_t), libc::SIGKILL);
                }
                let _ = c.wait();
                return None;
            }
        }
    }
}

/// [`wait_or_kill`], in words for an error message.
fn finish(c: &mut Child) -> String {
    match wait_or_kill(c) {
        Some(s) => format!("exited ({s})"),
        None => format!("was still running {EXIT_GRACE_S} s after the run: killed"),
    }
}

/// The run's metrics from its plant report and recording.
fn metrics(out: &Path) -> Result<RunMetrics, String> {
    let report_path = out.join("plant-report.json");
    let report: Value = std::fs::read_to_string(&report_path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|e| format!("{}: {e}", report_path.display()))?;
    let num = |key: &str| {
        report[key]
            .as_f64()
            .ok_or_else(|| format!("{}: no number {key}", report_path.display()))
    };
    let time_in_grade_s = (0..grade::COUNT)
        .map(|g| {
            report["time_in_grade_s"][g.to_string()]
                .as_f64()
                .unwrap_or(0.0)
        })
        .collect();
    let recording = read_recording(&out.join(FILE_NAME)).map_err(|e| e.to_string())?;
    let mut gathered = Gatherer::new(num("tick_s")?);
    for t in recording.truths() {
        gathered.truth(t.tick, t.wob_n, t.rms_max_m_s2);
    }
    for c in recording.commands() {
        gathered.command(c);
    }
    let m = RunMetrics {
        sim_time_s: num("sim_time_s")?,
        wob_mean_n: kn_to_n(num("wob_mean_kn")?),
        rop_mean_m_s: num("rop_mean_m_per_h")? / 3600.0,
        time_in_grade_s,
        watchdog_trips: report["watchdog_trips"].as_u64().unwrap_or(0),
        // null without an envelope (an ideal force source).
        envelope_bound_s: report["vibrator"]["bound_s"]["any"].as_f64().unwrap_or(0.0),
        ..gathered.finish()
    };
    // The plant's own record says whether the controller stayed to the
    // end: a lockstep plant waits at every control boundary before the
    // final tick, and the command answering the last of them is in the
    // recording only if the controller was still there (unless the
    // recorder dropped records: then the check cannot be made).
    let ticks = report["ticks"].as_u64().unwrap_or(0);
    let control_ticks = (num("control_period_s")? / num("tick_s")?).round().max(1.0) as u64;
    if ticks > 0 && report["dropped_records"].as_u64().unwrap_or(0) == 0 {
        let last = (ticks - 1) / control_ticks * control_ticks;
        if !recording.commands().any(|c| c.answers_tick == last) {
            return Err(format!(
                "no command answers the run's last control boundary (tick {last} of {ticks}; {} commands recorded, lockstep_gave_up {}): it left or stopped answering before the plant's final sample",
                m.commands,
                report["lockstep_gave_up"]
            ));
        }
    }
    if recording.truths().next().is_none() {
        return Err(format!(
            "{}: no ground truth recorded",
            out.join(FILE_NAME).display()
        ));
    }
    Ok(m)
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    surfvib_shared::private_fs::write(path, text)
        .map_err(|e| format!("writing {}: {e}", path.display()))
}

/// The last few lines of a log, for an error message.
fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(3)..].join(" | ")
}

/// `command` with the run's placeholders filled in.
fn expand(command: &str, instance: &str, period_ms: f64, tick_ms: f64) -> String {
    command
        .replace("{instance}", instance)
        .replace("{period_ms}", &period_ms.to_string())
        .replace("{tick_ms}", &tick_ms.to_string())
}

#[cfg(test)]
mod tests {
    #[test]
    fn placeholders_are_filled_in() {
        assert_eq!(
            super::expand(
                "c --instance {instance} --period-ms {period_ms} --tick-ms {tick_ms}",
                "r1",
                50.0,
                0.5
            ),
            "c --instance r1 --period-ms 50 --tick-ms 0.5"
        );
    }
}
