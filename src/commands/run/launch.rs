//! Starts the plant and the controller of a [`RunPlan`] and supervises them
//! to the end ([`supervise`]); afterwards the instance's shared memory is
//! released and stop signals only raise a flag ([`after`]).

use std::ffi::OsString;

use surfvib_plant::setup::PlantArgs;
use surfvib_shared::ipc::{Instance, Service};

use super::plan::RunPlan;
use super::EXTERNAL_WAIT_S;
use crate::run::supervise::{self, Outcome, Plan, Proc};
use crate::run::{after, logging};

/// Runs the plan's processes; how they ended.
pub fn launch(plan: &RunPlan) -> Outcome {
    logging::init();
    tracing::info!(
        "run {}: {} {}, controller {}, {} s simulated, output in {}",
        plan.instance.id(),
        if plan.plant.lockstep {
            "lockstep"
        } else {
            "real-time"
        },
        plan.loaded.origin,
        plan.controller.name(),
        plan.plant.duration,
        plan.out.display()
    );
    if plan.controller.law.is_none() {
        announce_external(
            &plan.instance,
            plan.plant.lockstep,
            plan.plant.control_period_ms,
        );
    }
    // Reports from an earlier run in the same directory must not pass for
    // ours (the series file also names its run: belt and braces).
    for f in [
        "plant-report.json",
        "controller-report.json",
        surfvib_plant::recording::SERIES_FILE,
    ] {
        let _ = std::fs::remove_file(plan.out.join(f));
    }
    let outcome = supervise::supervise(Plan {
        instance: plan.instance.clone(),
        plant: plant_proc(plan),
        controller: controller_proc(plan),
        duration_s: plan.plant.duration,
        controller_events: plan.controller_events.clone(),
    });
    after::catch_stop_signals();
    let removed = crate::run::release_shared_memory(&plan.instance);
    tracing::debug!(
        "removed {removed} shared-memory file(s) of instance {}",
        plan.instance.id()
    );
    outcome
}

/// The plant process: it parses exactly the options the plan checked.
fn plant_proc(plan: &RunPlan) -> Proc {
    let args = PlantArgs {
        instance: plan.instance.id().to_string(),
        config: Some(plan.config_path.clone()),
        survey: plan.survey_path.clone(),
        out: Some(plan.out.clone()),
        plot_series: plan.plots,
        live: plan.live.map(|l| l.listen),
        live_rate_hz: plan
            .live
            .map_or(surfvib_plant::recording::LIVE_DEFAULT_MAX_RATE_HZ, |l| {
                l.rate_hz
            }),
        options: plan.plant.clone(),
    };
    Proc {
        name: "plant",
        exe: plan.plant_exe.clone(),
        args: args.to_args(),
        ready_marker: "surfvib-plant: ready",
        report: None,
    }
}

/// The controller process (None: an external controller connects itself).
fn controller_proc(plan: &RunPlan) -> Option<Proc> {
    let c = &plan.controller;
    let (law, exe) = c.law.as_ref().zip(plan.controller_exe.clone())?;
    let mut a: Vec<OsString> = vec![
        "--instance".into(),
        plan.instance.id().into(),
        "--law".into(),
        law.into(),
        "--period-ms".into(),
        plan.plant.control_period_ms.to_string().into(),
        "--wait".into(),
        c.wait.name().into(),
        "--out".into(),
        plan.out.clone().into(),
        // Started with the plant, it waits for the plant's services as
        // long as the launcher waits for the plant to be ready.
        "--startup-timeout-s".into(),
        (crate::run::supervise::READY_TIMEOUT.as_secs_f64() + 10.0)
            .to_string()
            .into(),
    ];
    // In real time the plant pins its tick thread to the last CPU; a
    // busy-polling controller there would wait behind every tick.
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if !plan.plant.lockstep && cpus >= 2 {
        a.extend(["--cpu".into(), (cpus - 2).to_string().into()]);
    }
    if let Some(x) = c.amplitude_kn {
        a.extend(["--amplitude-kn".into(), x.to_string().into()]);
    }
    if let Some(x) = c.frequency_hz {
        a.extend(["--frequency-hz".into(), x.to_string().into()]);
    }
    if let Some(m) = &c.modbus {
        a.extend([
            "--modbus-listen".into(),
            m.listen.to_string().into(),
            "--modbus-word-order".into(),
            m.word_order.name().into(),
            "--modbus-heartbeat-timeout-s".into(),
            m.heartbeat_timeout_s.to_string().into(),
        ]);
    }
    Some(Proc {
        name: "controller",
        exe,
        args: a,
        ready_marker: "surfvib-controller: ready",
        report: Some(plan.out.join("controller-report.json")),
    })
}

/// What an external controller needs to connect.
fn announce_external(instance: &Instance, lockstep: bool, period_ms: f64) {
    let (samples, events) = if lockstep {
        (
            "samples (PlantSample, each control boundary's and the tick's before it)",
            "sample events (event after each boundary's sample and the final one)",
        )
    } else {
        (
            "samples (PlantSample, every tick)",
            "sample events (event after each sample)",
        )
    };
    let names = [
        (samples, Service::Samples),
        (events, Service::SampleEvents),
        ("commands (Command, yours to publish)", Service::Commands),
        ("ground truth (GroundTruth)", Service::GroundTruth),
        (
            "settings (PlantSettings: period, tick, limits; read it first)",
            Service::Settings,
        ),
    ];
    tracing::info!(
        "external controller: instance {} (iceoryx2 global.root-path \"{}\", global.prefix \"{}\"; choose it with --instance); the plant waits up to {EXTERNAL_WAIT_S} s for a command publisher{}",
        instance.id(),
        surfvib_shared::ipc::ROOT_DIR,
        instance.prefix(),
        if lockstep {
            format!(", then for the command answering each {period_ms} ms boundary")
        } else {
            String::new()
        }
    );
    for (what, s) in names {
        tracing::info!("  {what}: {}", instance.service_name(s).as_str());
    }
}
