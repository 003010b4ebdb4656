//! The plant's report ([`PlantReport`], `plant-report.json`) from what the
//! tick loop counted, its settings, the real-time setup and the recorder.

use surfvib_shared::report::plant::{Diverged, PlantLatency, Recorded};
use surfvib_shared::report::{BoundS, Envelope, PlantReport, RejectedByReason, VibratorReport};
use surfvib_shared::units::{m_per_s_to_m_per_h, n_to_kn, STANDARD_GRAVITY};

use super::os::RtSetup;
use super::recorder::RecorderReport;
use super::tick_loop::{LoopReport, Settings};

/// The report of a run the tick loop ended.
pub fn plant_report(
    r: &LoopReport,
    s: &Settings,
    setup: &RtSetup,
    rec: &RecorderReport,
) -> PlantReport {
    let ns = |n: u64| n as f64 * 1e-9;
    PlantReport {
        mode: if s.lockstep { "lockstep" } else { "real-time" }.into(),
        tick_s: ns(s.tick_ns),
        control_period_s: ns(s.control_ticks * s.tick_ns),
        ticks: r.ticks,
        sim_time_s: r.sim_time_s,
        wall_time_s: r.wall_time_s,
        realtime_factor: r.sim_time_s / r.wall_time_s.max(1e-9),
        stopped_early: r.stopped_early,
        diverged: r.diverged.map(|(tick, d)| Diverged {
            tick,
            step: d.step,
            time_s: d.time_s,
            node: d.node as u64,
            md_m: d.md_m,
            message: d.to_string(),
        }),
        overruns: r.overruns,
        slipped_ticks: r.slipped_ticks,
        watchdog_trips: r.watchdog_trips,
        watchdog_time_s: r.watchdog_time_s,
        controller_outages: r.outages.count,
        controller_outage_s: ns(r.outages.total_ns),
        controller_outage_longest_s: ns(r.outages.longest_ns),
        commands_applied: r.commands_applied,
        commands_rejected: r.commands_rejected,
        commands_rejected_by_reason: RejectedByReason {
            not_finite: r.rejections.not_finite,
            amplitude_out_of_range: r.rejections.amplitude_out_of_range,
            frequency_out_of_range: r.rejections.frequency_out_of_range,
            bad_enable: r.rejections.bad_enable,
            future_tick: r.rejections.future_tick,
            wrong_version: r.commands_wrong_version,
        },
        commands_overwritten: r.commands_overwritten,
        commands_stale: r.commands_stale,
        commands_wrong_version: r.commands_wrong_version,
        lockstep_timeouts: r.lockstep_timeouts,
        lockstep_gave_up: r.lockstep_gave_up,
        commands_lost: r.commands_lost,
        controller_seen: r.controller_seen,
        dropped_records: r.dropped_records,
        recorded: Recorded {
            samples: rec.samples,
            commands: rec.commands,
            ground_truth: rec.truths,
            files: rec.files.iter().map(|p| p.display().to_string()).collect(),
            error: rec.error.clone(),
        },
        settle_s: s.settle_s(),
        wob_mean_kn: n_to_kn(r.wob.mean()),
        wob_std_kn: n_to_kn(r.wob.std()),
        rop_mean_m_per_h: m_per_s_to_m_per_h(r.rop.mean()),
        rms_max_g: r.rms_max_m_s2 / STANDARD_GRAVITY,
        time_in_grade_s: (0u32..).zip(r.time_in_grade_s.iter().copied()).collect(),
        latency_us: PlantLatency {
            tick_lateness: r.tick_lateness.summary(),
            tick_compute: r.tick_compute.summary(),
            command: r.command_latency.summary(),
            round_trip: r.round_trip.summary(),
        },
        tick_stages: r.stages.summary(),
        rt_setup: setup.lines.clone(),
        cpu_wake_latency_us: setup.wake_latency_us,
        cpu_idle_driver: setup.cpu_idle_driver.clone(),
        deadline_spin_us: (!s.lockstep).then_some(s.spin_guard_ns as f64 * 1e-3),
        vibrator: vibrator(r),
    }
}

/// The vibrator's envelope and the seconds each limit bound (`None`: no
/// `[vibrator]`, an ideal force source).
fn vibrator(r: &LoopReport) -> Option<VibratorReport> {
    let (spec, sat) = r.vibrator?;
    Some(VibratorReport {
        envelope: Envelope {
            stroke_m: spec.stroke,
            max_piston_speed_m_s: spec.max_speed,
            max_force_kn: n_to_kn(spec.max_force),
            max_power_kw: spec.max_power * 1e-3,
        },
        bound_s: BoundS {
            stroke: sat.stroke_s,
            speed: sat.speed_s,
            force: sat.force_s,
            power: sat.power_s,
            any: sat.any_s,
            overrun: sat.overrun_s,
        },
        peak_stroke_m: sat.peak_stroke,
        peak_piston_speed_m_s: sat.peak_speed,
        peak_force_kn: n_to_kn(sat.peak_force),
        peak_power_kw: sat.peak_power * 1e-3,
    })
}
