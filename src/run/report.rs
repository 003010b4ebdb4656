//! The run report: the plant's and the controller's reports merged with a
//! baseline (the same well without vibration, run offline), as JSON
//! (`run-report.json`) and as text (`run-report.txt`, also printed).
//!
//! JSON keys carry their units (`wob_mean_kn`, `time_in_grade_s`,
//! `latency_us`). A value a process did not report is `null`, never a
//! made-up zero.

use surfvib_plant::model::timeline::{Physical, Timeline};
use surfvib_plant::offline::{self, RunOptions};
use surfvib_shared::report::controller::{ModbusReport, SampleLatency};
use surfvib_shared::report::run::{BaselineReport, RunLatency, RunTiming};
use surfvib_shared::report::{ControllerReport, PlantReport, RunReport};
use surfvib_shared::units::{m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};

use crate::error::CliError;
use crate::input::Loaded;

/// The latency paths of a run, in report order: (key, what it measures).
pub const LATENCY_PATHS: [(&str, &str); 5] = [
    ("sample", "plant -> controller sample (one way)"),
    ("command", "controller -> plant command (one way)"),
    ("round_trip", "sample sent -> its command received"),
    ("tick_lateness", "plant tick start after its deadline"),
    ("tick_compute", "plant tick compute time"),
];

/// The offline no-vibration run the vibrated run is compared with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Baseline {
    pub wob_mean_kn: f64,
    pub wob_std_kn: f64,
    pub rop_mean_m_per_h: f64,
    pub rms_max_g: f64,
}

/// What the launcher itself knows about the run.
#[derive(Debug, Clone)]
pub struct RunInfo {
    pub instance: String,
    /// Law name, or "external".
    pub controller: String,
    /// "busy" / "event" (None for an external controller).
    pub wait: Option<String>,
    pub config: String,
    pub out: String,
    pub duration_s: f64,
    pub settle_s: f64,
    pub period_ms: f64,
    pub interrupted: bool,
    pub launcher_wall_time_s: f64,
    pub warnings: Vec<String>,
    /// Controllers the scenario's `controller_kill` events killed.
    pub controller_kills: u32,
    /// Controllers started again after a kill (`restart_after_s`).
    pub controller_restarts: u32,
    /// `controller_hang` events applied (SIGSTOP, then SIGCONT).
    pub controller_hangs: u32,
    /// The plant's `--lockstep-timeout-ms` when the launcher shortened it
    /// (lockstep with controller events), else None (the plant's default).
    pub lockstep_timeout_ms: Option<f64>,
    /// The scenario's event kinds the no-vibration baseline applied.
    pub baseline_events_applied: Vec<String>,
}

/// `None` also for a statistic that is not a number (written as null).
fn gain_percent(with: f64, without: f64) -> Option<f64> {
    (with.is_finite() && without.abs() > 1e-12).then(|| 100.0 * (with - without) / without)
}

/// The run report.
/// `baseline` is None when the run ended before the settle time: then the
/// WOB/ROP statistics are null (the plant counted nothing).
pub fn build(
    info: &RunInfo,
    plant: &PlantReport,
    controller: Option<&ControllerReport>,
    baseline: Option<&Baseline>,
) -> RunReport {
    let max_grade = plant
        .time_in_grade_s
        .iter()
        .filter(|(_, &t)| t > 0.0)
        .map(|(&g, _)| g)
        .max();
    // The WOB/ROP statistics mean something only beside a baseline.
    let stat = |v: f64| baseline.map(|_| v);
    let gain = |with: f64, f: fn(&Baseline) -> f64| baseline.and_then(|b| gain_percent(with, f(b)));
    let l = &plant.latency_us;
    RunReport {
        instance: info.instance.clone(),
        mode: plant.mode.clone(),
        controller: info.controller.clone(),
        wait: info.wait.clone(),
        config: info.config.clone(),
        out: info.out.clone(),
        interrupted: info.interrupted,
        duration_s: info.duration_s,
        settle_s: info.settle_s,
        control_period_ms: info.period_ms,
        ticks: plant.ticks,
        sim_time_s: plant.sim_time_s,
        wall_time_s: plant.wall_time_s,
        realtime_factor: plant.realtime_factor,
        launcher_wall_time_s: info.launcher_wall_time_s,
        wob_mean_kn: stat(plant.wob_mean_kn),
        wob_std_kn: stat(plant.wob_std_kn),
        rop_mean_m_per_h: stat(plant.rop_mean_m_per_h),
        rms_max_g: plant.rms_max_g,
        baseline: baseline.map(|b| BaselineReport {
            what: "the same config offline without vibration (amplitude 0), same duration and settle, with the scenario's physical events (baseline_events_applied)".into(),
            wob_mean_kn: b.wob_mean_kn,
            wob_std_kn: b.wob_std_kn,
            rop_mean_m_per_h: b.rop_mean_m_per_h,
            rms_max_g: b.rms_max_g,
        }),
        wob_gain_percent: gain(plant.wob_mean_kn, |b| b.wob_mean_kn),
        rop_gain_percent: gain(plant.rop_mean_m_per_h, |b| b.rop_mean_m_per_h),
        time_in_grade_s: plant.time_in_grade_s.clone(),
        max_grade,
        overruns: plant.overruns,
        slipped_ticks: plant.slipped_ticks,
        watchdog_trips: plant.watchdog_trips,
        watchdog_time_s: plant.watchdog_time_s,
        lockstep_timeouts: plant.lockstep_timeouts,
        dropped_records: plant.dropped_records,
        commands_sent: controller.map(|c| c.commands_sent),
        commands_applied: plant.commands_applied,
        commands_rejected: plant.commands_rejected,
        commands_rejected_by_reason: plant.commands_rejected_by_reason.clone(),
        commands_stale: plant.commands_stale,
        commands_overwritten: plant.commands_overwritten,
        samples_seen: controller.map(|c| c.samples_seen),
        samples_missed: controller.map(|c| c.samples_missed),
        controller_ending: controller.map(|c| c.ending.clone()),
        latency_us: RunLatency {
            sample: controller.map(|c| c.latency_us.sample.clone()),
            command: l.command.clone(),
            round_trip: l.round_trip.clone(),
            tick_lateness: l.tick_lateness.clone(),
            tick_compute: l.tick_compute.clone(),
        },
        warnings: info.warnings.clone(),
        lockstep_gave_up: plant.lockstep_gave_up,
        controller_outages: plant.controller_outages,
        controller_outage_s: plant.controller_outage_s,
        controller_outage_longest_s: plant.controller_outage_longest_s,
        commands_wrong_version: plant.commands_wrong_version,
        controller_kills: info.controller_kills,
        controller_restarts: info.controller_restarts,
        controller_hangs: info.controller_hangs,
        lockstep_timeout_ms: info.lockstep_timeout_ms,
        lockstep_timeout_note: info.lockstep_timeout_ms.map(|_| {
            "shortened by the launcher because the scenario kills or hangs the controller: \
             the plant waits this long at each control boundary nobody answers"
                .into()
        }),
        baseline_events_applied: info.baseline_events_applied.clone(),
        vibrator: plant.vibrator.clone(),
        modbus: controller.and_then(|c| c.modbus.clone()),
        // The launcher adds it once the report is built.
        timing: None,
    }
}

/// The same config without vibration, offline, for the same time, with the
/// scenario's physical events applied through the same timeline as the
/// plant's ([`Timeline`]: `nominal_wob`, `friction`, `rop_law`, `end`) at
/// the start of the first step whose time (or bit depth) reaches the
/// trigger. Statistics are the offline runner's (after `settle`, sensors
/// armed then). Returns the baseline and the event kinds applied, each once,
/// in the order first applied. The other kinds (telemetry, faults,
/// actuator, commands, controller) do not change the physics without
/// vibration and are left out.
/// The run's source without its vibration: the baseline's model is built
/// from this (and from nothing else but [`scenario_events`]).
pub fn still(loaded: &Loaded) -> Loaded {
    let mut config = loaded.config.clone();
    config.operation.amplitude_kn = 0.0;
    config.operation.displacement_amplitude_m = 0.0;
    loaded.with_config(config)
}

/// The scenario's events, in order; the baseline's timeline acts on the
/// physical ones only ([`Physical`]).
pub fn scenario_events(loaded: &Loaded) -> Vec<surfvib_shared::scenario::Event> {
    loaded
        .config
        .scenario
        .as_ref()
        .map(|s| s.events.clone())
        .unwrap_or_default()
}

pub fn baseline(
    loaded: &Loaded,
    duration: f64,
    settle: f64,
) -> Result<(Baseline, Vec<String>), CliError> {
    let events = scenario_events(loaded);
    let (_, mut model) = still(loaded).model()?;
    let mut timeline = Timeline::physical(&events);
    let opts = RunOptions {
        duration,
        settle: settle.max(0.0),
        sample_interval: 0.0,
    };
    let r = offline::run_with_timeline(&mut model, &opts, &mut timeline, &mut |_| {});
    let mut applied: Vec<String> = Vec::new();
    for i in timeline.fired_so_far() {
        let kind = events[i].action.kind();
        if Physical::of(&events[i].action).is_some() && !applied.iter().any(|k| k == kind) {
            applied.push(kind.to_string());
        }
    }
    Ok((
        Baseline {
            wob_mean_kn: n_to_kn(r.stats.wob_mean),
            wob_std_kn: n_to_kn(r.stats.wob_std),
            rop_mean_m_per_h: m_per_s_to_m_per_h(r.stats.rop_mean),
            // Over the whole run, as the run's own RMS max is: a still
            // string's largest is its start-up transient, which the
            // profile's peaks (from the settle time on) leave out.
            rms_max_g: m_per_s2_to_g(r.rms_string_max),
        },
        applied,
    ))
}

/// A count the report may not have, as the text shows it.
fn opt(v: Option<u64>) -> String {
    v.map_or_else(|| "-".into(), |n| n.to_string())
}

fn gain(g: Option<f64>) -> String {
    g.map_or_else(|| "-".into(), |g| format!("{g:+.1}%"))
}

/// One line: where the launcher's wall time went.
fn timing_text(t: &RunTiming) -> String {
    let baseline = match t.baseline_s {
        None => "none".to_string(),
        Some(b) if t.baseline_cached => format!("{b:.3} from the cache"),
        Some(b) if t.baseline_beside_run => {
            format!(
                "{b:.2} beside the run, waited {:.2} after it",
                t.baseline_wait_s
            )
        }
        Some(b) => format!("{b:.2} after the run"),
    };
    format!(
        "  launcher wall time, s: checks {:.2}, processes' start and stop {:.2}, run {:.2} ({:.1} ns/node-step), baseline {baseline}, plots {}, report {:.3}; after the run {:.2}, in all {:.2} ({:.1} ns/node-step over {} node-steps)",
        t.plan_s,
        t.start_stop_s,
        t.run_s,
        t.run_ns_per_node_step,
        t.plots_s.map_or_else(|| "none".to_string(), |p| format!("{p:.2}")),
        t.report_s,
        t.post_run_s,
        t.total_s,
        t.total_ns_per_node_step,
        t.node_steps
    )
}

/// The report as the text a user reads.
pub fn text(r: &RunReport) -> String {
    let mut s = String::new();
    let mut line = |l: String| {
        s.push_str(&l);
        s.push('\n');
    };
    let nan = f64::NAN;
    line(format!(
        "surfvib run {}: {}, controller {}{}; {:.1} s simulated in {:.2} s wall ({:.1}x real time){}",
        r.instance,
        r.mode,
        r.controller,
        r.wait
            .as_deref()
            .map_or(String::new(), |w| format!(" (wait {w})")),
        r.sim_time_s,
        r.wall_time_s,
        r.realtime_factor,
        if r.interrupted { " [interrupted]" } else { "" }
    ));
    match &r.baseline {
        None => {
            line(format!(
                "  no WOB/ROP statistics: the run ended before they start at {:.1} s",
                r.settle_s
            ));
            line(format!(
                "  RMS   max {:.3} g along the string (whole run)",
                r.rms_max_g
            ));
        }
        Some(b) => {
            line(format!(
                "  statistics after {:.1} s; without vibration = the same config offline with amplitude 0",
                r.settle_s
            ));
            line(format!(
                "  WOB   mean {:7.2} kN  std {:5.2} kN    without vibration {:7.2} kN  std {:5.2} kN   {}",
                r.wob_mean_kn.unwrap_or(nan),
                r.wob_std_kn.unwrap_or(nan),
                b.wob_mean_kn,
                b.wob_std_kn,
                gain(r.wob_gain_percent)
            ));
            line(format!(
                "  ROP   mean {:7.2} m/h                 without vibration {:7.2} m/h              {}",
                r.rop_mean_m_per_h.unwrap_or(nan),
                b.rop_mean_m_per_h,
                gain(r.rop_gain_percent)
            ));
            line(format!(
                "  RMS   max {:.3} g along the string (whole run)   without vibration {:.3} g",
                r.rms_max_g, b.rms_max_g
            ));
        }
    }
    let grades = (0..8)
        .map(|g| {
            let t = r.time_in_grade_s.get(&g).copied().unwrap_or(0.0);
            format!("g{g} {t:.1}")
        })
        .collect::<Vec<_>>()
        .join("  ");
    line(format!("  time in grade, s: {grades}"));
    line(format!(
        "  {:<15} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9}   latency, us",
        "path", "p50", "p90", "p99", "p99.9", "max", "count"
    ));
    let l = &r.latency_us;
    for (path, what) in LATENCY_PATHS {
        // (p50, p90, p99, p99.9, max, count) of the path, if measured.
        let q = match path {
            "sample" => l.sample.as_ref().map(|s| {
                let v = |x: Option<f64>| x.unwrap_or(nan);
                (v(s.p50), v(s.p90), v(s.p99), v(s.p999), v(s.max), s.count)
            }),
            _ => {
                let s = match path {
                    "command" => &l.command,
                    "round_trip" => &l.round_trip,
                    "tick_lateness" => &l.tick_lateness,
                    _ => &l.tick_compute,
                };
                Some((s.p50, s.p90, s.p99, s.p999, s.max, s.count))
            }
        };
        let Some((p50, p90, p99, p999, max, count)) = q.filter(|q| q.5 != 0) else {
            let why = if path == "tick_lateness" && r.mode == "lockstep" {
                "no deadlines in lockstep"
            } else {
                "not measured"
            };
            line(format!("  {path:<15} {:>10}   ({what}: {why})", "-"));
            continue;
        };
        line(format!(
            "  {path:<15} {p50:>10.2} {p90:>10.2} {p99:>10.2} {p999:>10.2} {max:>10.2} {count:>9}   {what}"
        ));
    }
    line(format!(
        "  ticks {}, overruns {}, slipped ticks {}, watchdog trips {} ({:.2} s), lockstep timeouts {} (gave up waiting {} time(s)), dropped records {}",
        r.ticks,
        r.overruns,
        r.slipped_ticks,
        r.watchdog_trips,
        r.watchdog_time_s,
        r.lockstep_timeouts,
        r.lockstep_gave_up,
        r.dropped_records
    ));
    if let Some(v) = &r.vibrator {
        let (e, b) = (&v.envelope, &v.bound_s);
        line(format!(
            "  vibrator envelope: stroke {:.3} m, piston speed {:.2} m/s, force {:.1} kN, power {:.1} kW",
            e.stroke_m, e.max_piston_speed_m_s, e.max_force_kn, e.max_power_kw
        ));
        line(format!(
            "  vibrator limits bound, s: stroke {:.2}  speed {:.2}  force {:.2}  power {:.2}  (any {:.2}, overrun {:.2}); peak stroke used {:.4} m",
            b.stroke, b.speed, b.force, b.power, b.any, b.overrun, v.peak_stroke_m
        ));
    }
    if r.controller_outages > 0 {
        line(format!(
            "  controller outages {} (no fresh command for longer than the watchdog time): {:.3} s in all, longest {:.3} s",
            r.controller_outages, r.controller_outage_s, r.controller_outage_longest_s
        ));
    }
    line(format!(
        "  commands sent {}, applied {}, rejected {} (wrong protocol version {}), stale {}, overwritten in the plant's buffer {}; samples seen {}, missed {}",
        opt(r.commands_sent),
        r.commands_applied,
        r.commands_rejected,
        r.commands_wrong_version,
        r.commands_stale,
        r.commands_overwritten,
        opt(r.samples_seen),
        opt(r.samples_missed)
    ));
    let why = &r.commands_rejected_by_reason;
    if r.commands_rejected > 0 {
        line(format!(
            "  rejected commands: {} not finite, {} amplitude out of range, {} frequency out of range, {} enable not 0/1, {} answering a future tick, {} wrong protocol version",
            why.not_finite,
            why.amplitude_out_of_range,
            why.frequency_out_of_range,
            why.bad_enable,
            why.future_tick,
            why.wrong_version
        ));
    }
    if let Some(m) = &r.modbus {
        for l in modbus_text(m) {
            line(l);
        }
    }
    let (kills, hangs) = (r.controller_kills, r.controller_hangs);
    if kills > 0 || hangs > 0 {
        line(format!(
            "  scenario controller events: {kills} kill(s), {} restart(s), {hangs} hang(s){}",
            r.controller_restarts,
            r.lockstep_timeout_ms.map_or(String::new(), |ms| format!(
                "; plant lockstep timeout shortened to {ms} ms"
            ))
        ));
    }
    if let Some(t) = &r.timing {
        line(timing_text(t));
    }
    for w in &r.warnings {
        line(format!("  warning: {w}"));
    }
    line(format!(
        "  wrote {}/run-report.json, run-report.txt (beside plant-report.json{}, config.toml)",
        r.out,
        if r.controller == "external" {
            ""
        } else {
            ", controller-report.json"
        }
    ));
    s
}

/// The Modbus device's lines of the text report.
fn modbus_text(m: &ModbusReport) -> Vec<String> {
    let us = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.0}"));
    let lat = |s: &SampleLatency| {
        format!(
            "p50 {} p99 {} max {} us ({})",
            us(s.p50),
            us(s.p99),
            us(s.max),
            s.count
        )
    };
    vec![
        format!(
            "  modbus {} (words {}): setpoint writes {}, heartbeats {}; refused: {} values (exception 3), {} addresses (2), {} functions (1), {} busy (6)",
            m.listen,
            m.word_order,
            m.setpoint_writes,
            m.heartbeats,
            m.rejected_values,
            m.rejected_addresses,
            m.rejected_functions,
            m.rejected_busy
        ),
        format!(
            "  modbus heartbeat (timeout {} s): {} control step(s) before the first, lost {} time(s), {} step(s) without a command while stale",
            m.heartbeat_timeout_s,
            m.steps_before_first_heartbeat,
            m.heartbeat_losses,
            m.steps_heartbeat_stale
        ),
        format!(
            "  modbus write -> command {}; write -> applied {}",
            lat(&m.write_to_command_us),
            lat(&m.write_to_applied_us)
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_shared::report::controller::{ControllerLatency, SampleLatency};
    use surfvib_shared::report::plant::PlantLatency;
    use surfvib_shared::report::{BoundS, Envelope, LatencySummary, VibratorReport};

    fn info() -> RunInfo {
        RunInfo {
            instance: "t1".into(),
            controller: "adaptive".into(),
            wait: Some("event".into()),
            config: "paper".into(),
            out: "/tmp/x".into(),
            duration_s: 30.0,
            settle_s: 10.0,
            period_ms: 100.0,
            interrupted: false,
            launcher_wall_time_s: 2.0,
            warnings: vec![],
            controller_kills: 0,
            controller_restarts: 0,
            controller_hangs: 0,
            lockstep_timeout_ms: None,
            baseline_events_applied: vec![],
        }
    }

    const BASE: Baseline = Baseline {
        wob_mean_kn: 100.0,
        wob_std_kn: 1.0,
        rop_mean_m_per_h: 10.0,
        rms_max_g: 0.0,
    };

    fn plant(mode: &str) -> PlantReport {
        PlantReport {
            mode: mode.into(),
            ..PlantReport::default()
        }
    }

    #[test]
    fn shows_the_vibrator_only_with_an_envelope() {
        let plant = plant("lockstep");
        let r = build(&info(), &plant, None, Some(&BASE));
        assert!(r.vibrator.is_none());
        assert!(!text(&r).contains("vibrator"), "{}", text(&r));
        let plant = PlantReport {
            vibrator: Some(VibratorReport {
                envelope: Envelope {
                    stroke_m: 0.03,
                    max_piston_speed_m_s: 0.5,
                    max_force_kn: 60.0,
                    max_power_kw: 30.0,
                },
                bound_s: BoundS {
                    stroke: 4.25,
                    speed: 0.0,
                    force: 0.0,
                    power: 0.5,
                    any: 4.5,
                    overrun: 0.0,
                },
                peak_stroke_m: 0.0301,
                ..VibratorReport::default()
            }),
            ..plant
        };
        let r = build(&info(), &plant, None, Some(&BASE));
        assert_eq!(r.vibrator.as_ref().unwrap().bound_s.stroke, 4.25);
        let t = text(&r);
        assert!(t.contains("stroke 4.25") && t.contains("power 0.50"), "{t}");
        assert!(t.contains("peak stroke used 0.0301 m"), "{t}");
    }

    fn p50(p50: f64) -> LatencySummary {
        LatencySummary {
            p50,
            count: 1,
            ..LatencySummary::default()
        }
    }

    #[test]
    fn merges_latency_paths_and_grades() {
        let plant = PlantReport {
            wob_mean_kn: 110.0,
            rop_mean_m_per_h: 12.0,
            time_in_grade_s: [(0, 20.0), (1, 10.0), (2, 0.0)].into(),
            latency_us: PlantLatency {
                command: p50(3.0),
                round_trip: p50(9.0),
                tick_lateness: p50(1.0),
                tick_compute: p50(2.0),
            },
            ..plant("lockstep")
        };
        let ctl = ControllerReport {
            commands_sent: 300,
            latency_us: ControllerLatency {
                sample: SampleLatency {
                    p50: Some(1.5),
                    ..SampleLatency::default()
                },
            },
            ..ControllerReport::default()
        };
        let r = build(&info(), &plant, Some(&ctl), Some(&BASE));
        assert_eq!(r.latency_us.sample.as_ref().unwrap().p50, Some(1.5));
        assert_eq!(r.latency_us.command.p50, 3.0);
        assert_eq!(r.max_grade, Some(1));
        assert!((r.wob_gain_percent.unwrap() - 10.0).abs() < 1e-9);
        assert!((r.rop_gain_percent.unwrap() - 20.0).abs() < 1e-9);
        assert_eq!(r.commands_sent, Some(300));
        let t = text(&r);
        assert!(t.contains("+10.0%") && t.contains("g1 10.0"), "{t}");
        assert_eq!(r.controller_kills, 0);
        assert!(r.lockstep_timeout_ms.is_none());
        assert!(!t.contains("controller events"), "{t}");
        let mut i = info();
        (
            i.controller_kills,
            i.controller_restarts,
            i.lockstep_timeout_ms,
        ) = (1, 1, Some(50.0));
        let t = text(&build(&i, &plant, Some(&ctl), Some(&BASE)));
        assert!(
            t.contains(
                "1 kill(s), 1 restart(s), 0 hang(s); plant lockstep timeout shortened to 50 ms"
            ),
            "{t}"
        );
    }

    #[test]
    fn an_external_controller_leaves_its_numbers_null() {
        // A plant statistic that is not a number (null in its report).
        let plant = PlantReport {
            wob_mean_kn: f64::NAN,
            ..PlantReport::default()
        };
        let r = build(&info(), &plant, None, Some(&BASE));
        assert!(r.latency_us.sample.is_none());
        assert!(r.commands_sent.is_none());
        assert!(r.wob_gain_percent.is_none());
        assert!(text(&r).contains("not measured"));
    }

    #[test]
    fn a_run_shorter_than_the_settle_time_has_no_statistics() {
        let plant = PlantReport {
            rms_max_g: 0.2,
            ..PlantReport::default()
        };
        let r = build(&info(), &plant, None, None);
        assert!(r.wob_mean_kn.is_none() && r.wob_gain_percent.is_none());
        assert!(r.baseline.is_none());
        assert_eq!(r.rms_max_g, 0.2);
        assert!(text(&r).contains("before they start"));
    }

    #[test]
    fn the_json_keeps_null_for_what_was_not_reported() {
        let r = build(&info(), &PlantReport::default(), None, None);
        let v = serde_json::to_value(&r).unwrap();
        for key in [
            "commands_sent",
            "wob_mean_kn",
            "baseline",
            "vibrator",
            "max_grade",
        ] {
            assert!(v[key].is_null(), "{key}: {v:#}");
        }
        assert!(v["latency_us"]["sample"].is_null());
        let back: RunReport = serde_json::from_value(v).unwrap();
        assert_eq!(back, r);
    }
}
