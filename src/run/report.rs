//! The run report: the plant's and the controller's reports merged with a
//! baseline (the same well without vibration, run offline), as JSON
//! (`run-report.json`) and as text (`run-report.txt`, also printed).
//!
//! JSON keys carry their units (`wob_mean_kn`, `time_in_grade_s`,
//! `latency_us`). A value a process did not report is `null`, never a
//! made-up zero.

use serde_json::{json, Map, Value};
use surfvib_shared::scenario::{Action, Trigger};
use surfvib_shared::units::{kn_to_n, m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};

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

fn num(v: &Value, key: &str) -> Value {
    v.get(key).cloned().unwrap_or(Value::Null)
}

fn gain_percent(with: Option<f64>, without: f64) -> Value {
    match with {
        Some(w) if without.abs() > 1e-12 => json!(100.0 * (w - without) / without),
        _ => Value::Null,
    }
}

/// The run report as JSON.
/// `baseline` is None when the run ended before the settle time: then the
/// WOB/ROP statistics are null (the plant counted nothing).
pub fn build(
    info: &RunInfo,
    plant: &Value,
    controller: Option<&Value>,
    baseline: Option<&Baseline>,
) -> Value {
    let mut latency = Map::new();
    let plant_latency = plant.get("latency_us");
    for (path, _) in LATENCY_PATHS {
        let v = if path == "sample" {
            controller
                .and_then(|c| c.pointer("/latency_us/sample"))
                .cloned()
        } else {
            plant_latency.and_then(|l| l.get(path)).cloned()
        };
        latency.insert(path.to_string(), v.unwrap_or(Value::Null));
    }
    let grades = plant
        .get("time_in_grade_s")
        .cloned()
        .unwrap_or_else(|| json!({}));
    let max_grade = grades.as_object().and_then(|g| {
        g.iter()
            .filter(|(_, t)| t.as_f64().is_some_and(|t| t > 0.0))
            .filter_map(|(k, _)| k.parse::<u32>().ok())
            .max()
    });
    let c = |key: &str| controller.map_or(Value::Null, |c| num(c, key));
    let stat = |key: &str| match baseline {
        Some(_) => num(plant, key),
        None => Value::Null,
    };
    let wob = stat("wob_mean_kn").as_f64();
    let rop = stat("rop_mean_m_per_h").as_f64();
    let baseline_json = match baseline {
        Some(b) => json!({
            "what": "the same config offline without vibration (amplitude 0), same duration and settle, with the scenario's physical events (baseline_events_applied)",
            "wob_mean_kn": b.wob_mean_kn,
            "wob_std_kn": b.wob_std_kn,
            "rop_mean_m_per_h": b.rop_mean_m_per_h,
            "rms_max_g": b.rms_max_g,
        }),
        None => Value::Null,
    };
    let gain = |with: Option<f64>, f: fn(&Baseline) -> f64| match baseline {
        Some(b) => gain_percent(with, f(b)),
        None => Value::Null,
    };
    let mut report = json!({
        "instance": info.instance,
        "mode": num(plant, "mode"),
        "controller": info.controller,
        "wait": info.wait,
        "config": info.config,
        "out": info.out,
        "interrupted": info.interrupted,
        "duration_s": info.duration_s,
        "settle_s": info.settle_s,
        "control_period_ms": info.period_ms,
        "ticks": num(plant, "ticks"),
        "sim_time_s": num(plant, "sim_time_s"),
        "wall_time_s": num(plant, "wall_time_s"),
        "realtime_factor": num(plant, "realtime_factor"),
        "launcher_wall_time_s": info.launcher_wall_time_s,
        "wob_mean_kn": stat("wob_mean_kn"),
        "wob_std_kn": stat("wob_std_kn"),
        "rop_mean_m_per_h": stat("rop_mean_m_per_h"),
        "rms_max_g": num(plant, "rms_max_g"),
        "baseline": baseline_json,
        "wob_gain_percent": gain(wob, |b| b.wob_mean_kn),
        "rop_gain_percent": gain(rop, |b| b.rop_mean_m_per_h),
        "time_in_grade_s": grades,
        "max_grade": max_grade,
        "overruns": num(plant, "overruns"),
        "slipped_ticks": num(plant, "slipped_ticks"),
        "watchdog_trips": num(plant, "watchdog_trips"),
        "watchdog_time_s": num(plant, "watchdog_time_s"),
        "lockstep_timeouts": num(plant, "lockstep_timeouts"),
        "dropped_records": num(plant, "dropped_records"),
        "commands_sent": c("commands_sent"),
        "commands_applied": num(plant, "commands_applied"),
        "commands_rejected": num(plant, "commands_rejected"),
        "commands_rejected_by_reason": plant["commands_rejected_by_reason"].clone(),
        "commands_stale": num(plant, "commands_stale"),
        "commands_overwritten": num(plant, "commands_overwritten"),
        "samples_seen": c("samples_seen"),
        "samples_missed": c("samples_missed"),
        "controller_ending": c("ending"),
        "latency_us": latency,
        "warnings": info.warnings,
    });
    let extra = json!({
        "lockstep_gave_up": num(plant, "lockstep_gave_up"),
        "controller_outages": num(plant, "controller_outages"),
        "controller_outage_s": num(plant, "controller_outage_s"),
        "controller_outage_longest_s": num(plant, "controller_outage_longest_s"),
        "commands_wrong_version": num(plant, "commands_wrong_version"),
        "controller_kills": info.controller_kills,
        "controller_restarts": info.controller_restarts,
        "controller_hangs": info.controller_hangs,
        "lockstep_timeout_ms": info.lockstep_timeout_ms,
        "lockstep_timeout_note": info.lockstep_timeout_ms.map(|_| {
            "shortened by the launcher because the scenario kills or hangs the controller: \
             the plant waits this long at each control boundary nobody answers"
        }),
        "baseline_events_applied": info.baseline_events_applied,
        // The plant's envelope and the seconds each limit bound (null: no
        // [vibrator] section, an ideal force source).
        "vibrator": plant.get("vibrator").cloned().unwrap_or(Value::Null),
    });
    if let (Some(r), Value::Object(extra)) = (report.as_object_mut(), extra) {
        r.extend(extra);
    }
    report
}

/// The same config without vibration, offline, for the same time, with the
/// scenario's physical events applied at their triggers, as the plant
/// does them (`nominal_wob`: `Model::set_nominal_wob`; `friction`:
/// `Model::set_friction_interval`; `rop_law`: `Model::set_bit_law`; `end`):
/// at the start of the first step whose time (or bit depth) reaches the
/// trigger, in file order. Statistics as `surfvib_plant::offline::run` computes them
/// (after `settle`, sensors armed then). Returns the baseline and the event
/// kinds applied, each once. Other kinds (telemetry, faults,
/// actuator, commands, controller) do not change the physics without
/// vibration and are ignored.
pub fn baseline(
    loaded: &Loaded,
    duration: f64,
    settle: f64,
) -> Result<(Baseline, Vec<String>), CliError> {
    let mut config = loaded.config.clone();
    config.operation.amplitude_kn = 0.0;
    config.operation.displacement_amplitude_m = 0.0;
    let events = config
        .scenario
        .as_ref()
        .map(|s| s.events.clone())
        .unwrap_or_default();
    let still = Loaded {
        config,
        ..loaded.clone()
    };
    let (_, mut model) = still.model()?;
    let dt = model.dt();
    let total_steps = (duration / dt).round() as u64;
    let settle_steps = ((settle.max(0.0) / dt).round() as u64).min(total_steps);
    let mut pending: Vec<(Trigger, Action)> =
        events.into_iter().map(|e| (e.trigger, e.action)).collect();
    let mut applied: Vec<String> = Vec::new();
    let note = |list: &mut Vec<String>, kind: &str| {
        if !list.iter().any(|k| k == kind) {
            list.push(kind.to_string());
        }
    };
    // Welford, as the offline runner.
    let (mut n, mut mean, mut m2, mut rop_sum) = (0u64, 0.0f64, 0.0f64, 0.0f64);
    if settle_steps == 0 {
        model.arm_sensors();
    }
    let mut wob_ramp: Option<(f64, f64, f64, f64)> = None;
    'steps: for k in 1..=total_steps {
        if !pending.is_empty() {
            let o = model.outputs();
            let mut i = 0;
            while i < pending.len() {
                let due = match pending[i].0 {
                    Trigger::Time(at) => o.time >= at - 0.5 * dt,
                    Trigger::BitDepth(d) => o.bit_depth >= d,
                };
                if !due {
                    i += 1;
                    continue;
                }
                let (_, action) = pending.remove(i);
                match action {
                    Action::NominalWob {
                        nominal_wob_kn,
                        ramp_s,
                    } => {
                        let to = kn_to_n(nominal_wob_kn);
                        match ramp_s {
                            Some(r) => wob_ramp = Some((model.nominal_wob(), to, o.time, r)),
                            None => model.set_nominal_wob(to),
                        }
                        note(&mut applied, "nominal_wob");
                    }
                    Action::Friction {
                        from_md_m,
                        to_md_m,
                        mu_static,
                        mu_dynamic,
                    } => {
                        model.set_friction_interval(from_md_m, to_md_m, mu_static, mu_dynamic);
                        note(&mut applied, "friction");
                    }
                    Action::RopLaw {
                        rop_coefficient_m_per_s_per_kn,
                        wob_critical_kn,
                        wob_exponent,
                    } => {
                        model.set_bit_law(
                            rop_coefficient_m_per_s_per_kn,
                            wob_critical_kn.map(kn_to_n),
                            wob_exponent,
                        );
                        note(&mut applied, "rop_law");
                    }
                    Action::End {} => {
                        note(&mut applied, "end");
                        break 'steps;
                    }
                    _ => {}
                }
            }
        }
        // As the plant does it (PlantCore): linear in time from the event.
        if let Some((from, to, start, ramp)) = wob_ramp {
            let done = ((model.outputs().time - start) / ramp).clamp(0.0, 1.0);
            model.set_nominal_wob(from + done * (to - from));
            if done >= 1.0 {
                wob_ramp = None;
            }
        }
        model.step();
        if k == settle_steps {
            model.arm_sensors();
        }
        if k > settle_steps {
            let o = model.outputs();
            n += 1;
            let d = o.wob - mean;
            mean += d / n as f64;
            m2 += d * (o.wob - mean);
            rop_sum += o.rop;
        }
    }
    let count = n.max(1) as f64;
    let rms_peak = model
        .sensors()
        .peak_window_rms()
        .iter()
        .copied()
        .fold(0.0, f64::max);
    Ok((
        Baseline {
            wob_mean_kn: n_to_kn(mean),
            wob_std_kn: n_to_kn((m2 / count).sqrt()),
            rop_mean_m_per_h: m_per_s_to_m_per_h(rop_sum / count),
            rms_max_g: m_per_s2_to_g(rms_peak),
        },
        applied,
    ))
}

fn f(v: &Value, key: &str) -> f64 {
    v.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

fn opt(v: &Value, key: &str) -> String {
    match v.get(key) {
        Some(Value::Null) | None => "-".into(),
        Some(Value::Number(n)) => n.to_string(),
        Some(Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
    }
}

fn gain(v: &Value, key: &str) -> String {
    v.get(key)
        .and_then(Value::as_f64)
        .map_or_else(|| "-".into(), |g| format!("{g:+.1}%"))
}

/// The report as the text a user reads.
pub fn text(r: &Value) -> String {
    let mut s = String::new();
    let mut line = |l: String| {
        s.push_str(&l);
        s.push('\n');
    };
    let b = &r["baseline"];
    line(format!(
        "surfvib run {}: {}, controller {}{}; {:.1} s simulated in {:.2} s wall ({:.1}x real time){}",
        opt(r, "instance"),
        opt(r, "mode"),
        opt(r, "controller"),
        r["wait"]
            .as_str()
            .map_or(String::new(), |w| format!(" (wait {w})")),
        f(r, "sim_time_s"),
        f(r, "wall_time_s"),
        f(r, "realtime_factor"),
        if r["interrupted"].as_bool() == Some(true) {
            " [interrupted]"
        } else {
            ""
        }
    ));
    if b.is_null() {
        line(format!(
            "  no WOB/ROP statistics: the run ended before they start at {:.1} s",
            f(r, "settle_s")
        ));
        line(format!(
            "  RMS   max {:.3} g along the string (whole run)",
            f(r, "rms_max_g")
        ));
    } else {
        line(format!(
            "  statistics after {:.1} s; without vibration = the same config offline with amplitude 0",
            f(r, "settle_s")
        ));
        line(format!(
            "  WOB   mean {:7.2} kN  std {:5.2} kN    without vibration {:7.2} kN  std {:5.2} kN   {}",
            f(r, "wob_mean_kn"),
            f(r, "wob_std_kn"),
            f(b, "wob_mean_kn"),
            f(b, "wob_std_kn"),
            gain(r, "wob_gain_percent")
        ));
        line(format!(
            "  ROP   mean {:7.2} m/h                 without vibration {:7.2} m/h              {}",
            f(r, "rop_mean_m_per_h"),
            f(b, "rop_mean_m_per_h"),
            gain(r, "rop_gain_percent")
        ));
        line(format!(
            "  RMS   max {:.3} g along the string (whole run)   without vibration {:.3} g",
            f(r, "rms_max_g"),
            f(b, "rms_max_g")
        ));
    }
    let grades = (0..8)
        .map(|g| {
            let t = r["time_in_grade_s"][g.to_string()].as_f64().unwrap_or(0.0);
            format!("g{g} {t:.1}")
        })
        .collect::<Vec<_>>()
        .join("  ");
    line(format!("  time in grade, s: {grades}"));
    line(format!(
        "  {:<15} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9}   latency, us",
        "path", "p50", "p90", "p99", "p99.9", "max", "count"
    ));
    for (path, what) in LATENCY_PATHS {
        let l = &r["latency_us"][path];
        if l.is_null() || l["count"].as_u64() == Some(0) {
            let why = if path == "tick_lateness" && r["mode"] == "lockstep" {
                "no deadlines in lockstep"
            } else {
                "not measured"
            };
            line(format!("  {path:<15} {:>10}   ({what}: {why})", "-"));
            continue;
        }
        line(format!(
            "  {:<15} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>9}   {what}",
            path,
            f(l, "p50"),
            f(l, "p90"),
            f(l, "p99"),
            f(l, "p999"),
            f(l, "max"),
            opt(l, "count")
        ));
    }
    line(format!(
        "  ticks {}, overruns {}, slipped ticks {}, watchdog trips {} ({:.2} s), lockstep timeouts {} (gave up waiting {} time(s)), dropped records {}",
        opt(r, "ticks"),
        opt(r, "overruns"),
        opt(r, "slipped_ticks"),
        opt(r, "watchdog_trips"),
        f(r, "watchdog_time_s"),
        opt(r, "lockstep_timeouts"),
        opt(r, "lockstep_gave_up"),
        opt(r, "dropped_records")
    ));
    let v = &r["vibrator"];
    if v.is_object() {
        let e = &v["envelope"];
        let b = &v["bound_s"];
        line(format!(
            "  vibrator envelope: stroke {:.3} m, piston speed {:.2} m/s, force {:.1} kN, power {:.1} kW",
            f(e, "stroke_m"),
            f(e, "max_piston_speed_m_s"),
            f(e, "max_force_kn"),
            f(e, "max_power_kw")
        ));
        line(format!(
            "  vibrator limits bound, s: stroke {:.2}  speed {:.2}  force {:.2}  power {:.2}  (any {:.2}, overrun {:.2}); peak stroke used {:.4} m",
            f(b, "stroke"),
            f(b, "speed"),
            f(b, "force"),
            f(b, "power"),
            f(b, "any"),
            f(b, "overrun"),
            f(v, "peak_stroke_m")
        ));
    }
    if r["controller_outages"].as_u64().is_some_and(|n| n > 0) {
        line(format!(
            "  controller outages {} (no fresh command for longer than the watchdog time): {:.3} s in all, longest {:.3} s",
            opt(r, "controller_outages"),
            f(r, "controller_outage_s"),
            f(r, "controller_outage_longest_s")
        ));
    }
    line(format!(
        "  commands sent {}, applied {}, rejected {} (wrong protocol version {}), stale {}, overwritten in the plant's buffer {}; samples seen {}, missed {}",
        opt(r, "commands_sent"),
        opt(r, "commands_applied"),
        opt(r, "commands_rejected"),
        opt(r, "commands_wrong_version"),
        opt(r, "commands_stale"),
        opt(r, "commands_overwritten"),
        opt(r, "samples_seen"),
        opt(r, "samples_missed")
    ));
    let why = &r["commands_rejected_by_reason"];
    if r["commands_rejected"].as_u64().unwrap_or(0) > 0 && why.is_object() {
        line(format!(
            "  rejected commands: {} not finite, {} amplitude out of range, {} frequency out of range, {} enable not 0/1, {} answering a future tick, {} wrong protocol version",
            opt(why, "not_finite"),
            opt(why, "amplitude_out_of_range"),
            opt(why, "frequency_out_of_range"),
            opt(why, "bad_enable"),
            opt(why, "future_tick"),
            opt(why, "wrong_version")
        ));
    }
    let kills = r["controller_kills"].as_u64().unwrap_or(0);
    let hangs = r["controller_hangs"].as_u64().unwrap_or(0);
    if kills > 0 || hangs > 0 {
        line(format!(
            "  scenario controller events: {kills} kill(s), {} restart(s), {hangs} hang(s){}",
            opt(r, "controller_restarts"),
            r["lockstep_timeout_ms"]
                .as_f64()
                .map_or(String::new(), |ms| format!(
                    "; plant lockstep timeout shortened to {ms} ms"
                ))
        ));
    }
    if let Some(ws) = r["warnings"].as_array() {
        for w in ws.iter().filter_map(Value::as_str) {
            line(format!("  warning: {w}"));
        }
    }
    line(format!(
        "  wrote {}/run-report.json, run-report.txt (beside plant-report.json{}, config.toml)",
        opt(r, "out"),
        if r["controller"] == "external" {
            ""
        } else {
            ", controller-report.json"
        }
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn shows_the_vibrator_only_with_an_envelope() {
        let plant = json!({"mode": "lockstep", "vibrator": null});
        let r = build(&info(), &plant, None, Some(&BASE));
        assert!(r["vibrator"].is_null());
        assert!(!text(&r).contains("vibrator"), "{}", text(&r));
        let plant = json!({"mode": "lockstep", "vibrator": {
            "envelope": {"stroke_m": 0.03, "max_piston_speed_m_s": 0.5,
                         "max_force_kn": 60.0, "max_power_kw": 30.0},
            "bound_s": {"stroke": 4.25, "speed": 0.0, "force": 0.0, "power": 0.5,
                        "any": 4.5, "overrun": 0.0},
            "peak_stroke_m": 0.0301,
        }});
        let r = build(&info(), &plant, None, Some(&BASE));
        assert_eq!(r["vibrator"]["bound_s"]["stroke"], 4.25);
        let t = text(&r);
        assert!(t.contains("stroke 4.25") && t.contains("power 0.50"), "{t}");
        assert!(t.contains("peak stroke used 0.0301 m"), "{t}");
    }

    #[test]
    fn merges_latency_paths_and_grades() {
        let plant = json!({
            "mode": "lockstep", "wob_mean_kn": 110.0, "rop_mean_m_per_h": 12.0,
            "time_in_grade_s": {"0": 20.0, "1": 10.0, "2": 0.0},
            "overruns": 0, "dropped_records": 0,
            "latency_us": {"command": {"p50": 3.0}, "round_trip": {"p50": 9.0},
                           "tick_lateness": {"p50": 1.0}, "tick_compute": {"p50": 2.0}},
        });
        let ctl = json!({"commands_sent": 300, "latency_us": {"sample": {"p50": 1.5}}});
        let r = build(&info(), &plant, Some(&ctl), Some(&BASE));
        assert_eq!(r["latency_us"]["sample"]["p50"], 1.5);
        assert_eq!(r["latency_us"]["command"]["p50"], 3.0);
        assert_eq!(r["max_grade"], 1);
        assert!((r["wob_gain_percent"].as_f64().unwrap() - 10.0).abs() < 1e-9);
        assert!((r["rop_gain_percent"].as_f64().unwrap() - 20.0).abs() < 1e-9);
        assert_eq!(r["commands_sent"], 300);
        let t = text(&r);
        assert!(t.contains("+10.0%") && t.contains("g1 10.0"), "{t}");
        assert_eq!(r["controller_kills"], 0);
        assert!(r["lockstep_timeout_ms"].is_null());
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
        let r = build(&info(), &json!({}), None, Some(&BASE));
        assert!(r["latency_us"]["sample"].is_null());
        assert!(r["commands_sent"].is_null());
        assert!(r["wob_gain_percent"].is_null());
        assert!(text(&r).contains("not measured"));
    }

    #[test]
    fn a_run_shorter_than_the_settle_time_has_no_statistics() {
        let plant = json!({"wob_mean_kn": 0.0, "rop_mean_m_per_h": 0.0, "rms_max_g": 0.2});
        let r = build(&info(), &plant, None, None);
        assert!(r["wob_mean_kn"].is_null() && r["wob_gain_percent"].is_null());
        assert!(r["baseline"].is_null());
        assert_eq!(r["rms_max_g"], 0.2);
        assert!(text(&r).contains("before they start"));
    }
}
