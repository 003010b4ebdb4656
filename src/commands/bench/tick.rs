//! `surfvib bench tick`: where a plant tick's time goes, and how close the
//! plant comes to its solver kernel.
//!
//! A subcommand of its own, not rows of `bench solver` (which times the
//! kernel alone over a table of grid sizes) or `bench latency` (processes
//! and wake-ups): the ratio it prints only means something when both sides
//! run in one process on the same model, alternating, under the same load.
//!
//! 1. Kernel against plant: the paper's well (the embedded default) as
//!    `surfvib run --lockstep` builds it, stepped by [`Lockstep`] with a
//!    built-in law answering every control boundary (in this thread, as
//!    the `bench control` harness does), then the same model (a copy of the
//!    plant's at its end) stepped alone for the same number of solver steps.
//!    Then the offline runner (`offline::run`, what `surfvib simulate`
//!    runs: statistics every step, a time series every 1 ms) over the same
//!    simulated time from the same initial state. Each side is timed
//!    `--reps` times, alternating; medians, in ns per node-step, kernel /
//!    plant (target at least 0.8) and kernel / offline (at least 0.9).
//! 2. The plant's per-stage breakdown of the median repetition (core stages
//!    per tick; the law's time per boundary as `wait`).
//! 3. The process loop (`rt::tick_loop`, iceoryx2 ports and the recorder
//!    thread, no controller: the watchdog holds the vibrator safe) in real
//!    time at 1 kHz and in lockstep: tick compute medians and their ratio
//!    (target at most 1.5), each with its stage breakdown.
//! 4. The whole command: `surfvib run --lockstep --duration D` (this
//!    binary, a child process: the plant and controller processes, the
//!    recording, the baseline, the plots, the report) timed from spawn to
//!    exit, alternating with the kernel stepping the same model for the same
//!    node-steps in this process: kernel / command (target at least 0.6),
//!    and the post-run share of the median run's own timing (under 25%);
//!    both as a config's first run and as a repeat whose baseline comes
//!    from the baseline cache (`surfvib run`'s, in a directory of its own).

use std::time::Instant;

use serde_json::{json, Map, Value};
use surfvib_controller::law::{by_name, LawArgs, LAW_NAMES};
use surfvib_controller::runner::Runner;
use surfvib_plant::model::solver::Simd;
use surfvib_plant::offline::{self, RunOptions};
use surfvib_plant::rt::lockstep::{Controller, Lockstep};
use surfvib_plant::rt::metrics::Latency;
use surfvib_plant::rt::stages::{self, Stage, StageHistograms};
use surfvib_plant::setup::{self, PlantOptions, PlantSetup, WakeLatency};
use surfvib_shared::flags::{at_most, positive};
use surfvib_shared::wire::{Command, PlantSample};
use surfvib_shared::{errln, out};

use super::f64_of as f;
use super::latency::{run_loop, TickCase, TickRun};
use super::{provenance, provenance_line};
use crate::bench_control::harness::law_limits;
use crate::commands::run::baseline_cache::ENV as BASELINE_CACHE_ENV;
use crate::error::{CliError, CliResult};
use crate::output::print_json;

/// Kernel over plant speed the issue asks for, at least.
pub const TARGET_PLANT_OVER_KERNEL: f64 = 0.8;
/// Kernel over offline runner (`simulate`) speed, at least.
pub const TARGET_OFFLINE_OVER_KERNEL: f64 = 0.9;
/// `simulate`'s default time-series interval, s.
const SIMULATE_SAMPLE_INTERVAL_S: f64 = 1e-3;
/// Real-time over lockstep tick compute median, at most.
pub const TARGET_REALTIME_OVER_LOCKSTEP: f64 = 1.5;
/// Kernel over whole `surfvib run --lockstep` command speed, at least.
pub const TARGET_COMMAND_OVER_KERNEL: f64 = 0.6;
/// The whole command's post-run share of its wall time, under.
pub const TARGET_POST_RUN_SHARE: f64 = 0.25;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON (with provenance).
    #[arg(long)]
    pub json: bool,
    /// Repetitions of each side (kernel, plant), alternating; medians.
    #[arg(long, default_value_t = 7)]
    pub reps: usize,
    /// Simulated time of one plant repetition, s.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// The plant's controller: a built-in law (fixed, scan, adaptive).
    #[arg(long, default_value = "adaptive")]
    pub law: String,
    /// Simulated time of each process-loop run (real time and lockstep), s.
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub loop_duration: f64,
    /// Repetitions of the process-loop runs (lockstep, real time, real time
    /// without a wake-up latency bound), alternating; each kind's run with
    /// the median tick compute.
    #[arg(long, default_value_t = 3)]
    pub loop_reps: usize,
    /// Skip the process-loop runs (part 3).
    #[arg(long)]
    pub no_loop: bool,
    /// Simulated time of each whole `surfvib run --lockstep` (part 4), s.
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true)]
    pub command_duration: f64,
    /// Repetitions of the whole command and its kernel, alternating.
    #[arg(long, default_value_t = 5)]
    pub command_reps: usize,
    /// Skip the whole-command runs (part 4).
    #[arg(long)]
    pub no_command: bool,
}

/// Most repetitions and seconds accepted (a typo of 1e9 is refused, not run).
const MAX_REPS: usize = 1000;
const MAX_DURATION_S: f64 = 3600.0;

/// A built-in law answering the lockstep plant.
struct Law<'a> {
    runner: Option<Runner>,
    new_runner: &'a dyn Fn() -> Result<Runner, String>,
}

impl Controller for Law<'_> {
    fn answer(&mut self, sample: &PlantSample) -> Result<Option<Command>, String> {
        match self.runner.as_mut() {
            Some(r) => Ok(r.on_sample(sample, 0).map_err(|e| e.to_string())?.command),
            None => Ok(None),
        }
    }

    fn kill(&mut self) {
        self.runner = None;
    }

    fn restart(&mut self) -> Result<(), String> {
        self.runner = Some((self.new_runner)()?);
        Ok(())
    }
}

/// One repetition of every side.
struct Rep {
    plant_s: f64,
    kernel_s: f64,
    /// The offline runner (`simulate`'s loop) over the same simulated time.
    offline_s: f64,
    stages: StageHistograms,
    compute: Latency,
}

/// What part 1 measured.
struct Side {
    nodes: usize,
    dt_s: f64,
    steps_per_tick: u64,
    ticks: u64,
    reps: Vec<Rep>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn checked(args: &Args) -> Result<(usize, f64, f64), CliError> {
    for (flag, reps) in [
        ("reps", args.reps),
        ("loop-reps", args.loop_reps),
        ("command-reps", args.command_reps),
    ] {
        if !(1..=MAX_REPS).contains(&reps) {
            return Err(CliError::usage(format!(
                "--{flag} {reps} is not allowed: use 1 to {MAX_REPS} repetitions"
            )));
        }
    }
    positive("command-duration", args.command_duration, "s")
        .and_then(|d| at_most("command-duration", d, MAX_DURATION_S, "s"))
        .map_err(CliError::usage)?;
    if !LAW_NAMES.contains(&args.law.as_str()) {
        return Err(CliError::usage(format!(
            "--law {:?} is not allowed: use one of {}",
            args.law,
            LAW_NAMES.join(", ")
        )));
    }
    let d = positive("duration", args.duration, "s")
        .and_then(|d| at_most("duration", d, MAX_DURATION_S, "s"))
        .map_err(CliError::usage)?;
    let l = positive("loop-duration", args.loop_duration, "s")
        .and_then(|d| at_most("loop-duration", d, MAX_DURATION_S, "s"))
        .map_err(CliError::usage)?;
    Ok((args.reps, d, l))
}

/// Part 1: the plant in lockstep with `law` against its kernel.
fn kernel_and_plant(law: &str, duration_s: f64, reps: usize) -> Result<Side, String> {
    let loaded = setup::load(None, None).map_err(|e| e.to_string())?;
    let options = PlantOptions {
        duration: duration_s,
        lockstep: true,
        ..PlantOptions::default()
    };
    let period_s = options.control_period_ms * 1e-3;
    let mut side = None::<Side>;
    let mut runs = Vec::with_capacity(reps);
    // One repetition more than counted: the first warms caches and pages.
    for rep in 0..=reps {
        errln!("bench tick: repetition {rep}/{reps}");
        let plant = PlantSetup::new(&loaded, &options).map_err(|e| e.to_string())?;
        let dt_s = plant.model.dt();
        let steps_per_tick = plant.settings.steps_per_tick(dt_s);
        let law_args = LawArgs {
            amplitude_n: None,
            frequency_hz: None,
            period_s,
            plant_limits: Some(law_limits(&plant.limits)),
        };
        let new_runner = || by_name(law, &law_args).map(|l| Runner::new(l, period_s));
        let mut ctl = Law {
            runner: Some(new_runner()?),
            new_runner: &new_runner,
        };
        // What `surfvib simulate` runs: the offline loop with its statistics
        // and a time series at its default interval, from the same state.
        let mut offline_model = plant.model.clone();
        let offline_opts = RunOptions {
            duration: duration_s,
            settle: setup::settle_s(duration_s),
            sample_interval: SIMULATE_SAMPLE_INTERVAL_S.max(dt_s),
        };
        let mut lockstep = Lockstep::new(plant).map_err(|e| e.to_string())?;
        let t = Instant::now();
        lockstep.run(&mut ctl)?;
        let plant_s = t.elapsed().as_secs_f64();
        // Tick 0 is the initial state: no steps.
        let ticks = lockstep.last_tick();
        let mut kernel = lockstep.core().model().clone();
        let t = Instant::now();
        kernel.run_steps(ticks * steps_per_tick);
        let kernel_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let offline = offline::run(&mut offline_model, &offline_opts, &mut |_| {});
        let offline_s = t.elapsed().as_secs_f64();
        if let Some(d) = offline.diverged {
            return Err(format!("the offline run diverged: {d}"));
        }
        if rep > 0 {
            runs.push(Rep {
                plant_s,
                kernel_s,
                offline_s,
                stages: lockstep.stages().clone(),
                compute: lockstep.compute().clone(),
            });
        }
        side.get_or_insert(Side {
            nodes: kernel.nodes(),
            dt_s,
            steps_per_tick,
            ticks,
            reps: Vec::new(),
        });
    }
    let mut side = side.expect("at least one repetition ran");
    side.reps = runs;
    Ok(side)
}

/// Part 4: the whole `surfvib run --lockstep --duration D` command (a
/// child process) against the kernel stepping the same model for the same
/// node-steps, alternating; twice per repetition: as a config's first run
/// (the baseline cache off, so the baseline is computed beside the run)
/// and as a repeat (the cache holds the baseline of the first); the JSON
/// section.
fn whole_command(duration_s: f64, reps: usize) -> Result<Value, String> {
    let loaded = setup::load(None, None).map_err(|e| e.to_string())?;
    let options = PlantOptions {
        duration: duration_s,
        lockstep: true,
        ..PlantOptions::default()
    };
    let plant = PlantSetup::new(&loaded, &options).map_err(|e| e.to_string())?;
    // Tick 0 is the initial state: `ticks` ticks of steps after it.
    let steps = plant.settings.ticks * plant.settings.steps_per_tick(plant.model.dt());
    let node_steps = steps as f64 * plant.model.nodes() as f64;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let dir = std::env::temp_dir().join(format!("surfvib-bench-command-{}", std::process::id()));
    let out = dir.join("run");
    let cache = dir.join("baselines");
    let mut kernel_s = Vec::new();
    let (mut first, mut repeat) = (Vec::new(), Vec::new());
    let run = |cache_dir: &std::path::Path| -> Result<(f64, Value, f64), String> {
        let _ = std::fs::remove_dir_all(&out);
        let cpu = children_cpu_s();
        let t = Instant::now();
        let o = std::process::Command::new(&exe)
            .args(["run", "--lockstep", "--json", "--duration"])
            .arg(duration_s.to_string())
            .arg("--out")
            .arg(&out)
            .env(BASELINE_CACHE_ENV, cache_dir)
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
        let c = t.elapsed().as_secs_f64();
        let cpu = children_cpu_s() - cpu;
        if !o.status.success() {
            let err = String::from_utf8_lossy(&o.stderr);
            return Err(format!(
                "surfvib run --lockstep failed ({}): {}",
                o.status,
                err.lines().last().unwrap_or("")
            ));
        }
        let report: Value = serde_json::from_slice(&o.stdout)
            .map_err(|e| format!("surfvib run --json printed no run report: {e}"))?;
        Ok((c, report["timing"].clone(), cpu))
    };
    let mut done = || -> Result<(), String> {
        // One repetition more than counted: the first warms caches and
        // pages, and fills the baseline cache the repeats read.
        for rep in 0..=reps {
            errln!("bench tick: whole command, repetition {rep}/{reps}");
            let mut kernel = plant.model.clone();
            let t = Instant::now();
            kernel.run_steps(steps);
            let k = t.elapsed().as_secs_f64();
            let cold = run(std::path::Path::new("off"))?;
            let warm = run(&cache)?;
            if rep > 0 {
                kernel_s.push(k);
                first.push(cold);
                repeat.push(warm);
            }
        }
        Ok(())
    };
    let result = done();
    let _ = std::fs::remove_dir_all(&dir);
    result?;
    let kernel = median(kernel_s);
    let cores = surfvib_plant::rt::os::cpus();
    let variant = |runs: &[(f64, Value, f64)], what: &str| {
        let command = median(runs.iter().map(|r| r.0).collect());
        let timing = runs
            .iter()
            .find(|(c, _, _)| *c == command)
            .map(|(_, t, _)| t.clone())
            .unwrap_or(Value::Null);
        let cpu = median(runs.iter().map(|r| r.2).collect());
        json!({
            // The three processes' user + system time: on `cores` cores
            // the command cannot take less wall time than cpu / cores.
            "cpu_s": cpu,
            "cores": cores,
            "cpu_bound_over_kernel_speed": kernel / (cpu / cores as f64),
            "what": what,
            "command_s": command,
            "command_ns_per_node_step": command * 1e9 / node_steps,
            "command_over_kernel_speed": kernel / command,
            "post_run_share": f(&timing["post_run_s"]) / f(&timing["total_s"]),
            // What the run's own timing cannot hold: the launcher's start
            // before its clock, the run report attached to the recording
            // (after the report is written), the exit.
            "outside_timing_s": command - f(&timing["total_s"]),
            "median_run_timing": timing,
        })
    };
    Ok(json!({
        "command": format!("surfvib run --lockstep --duration {duration_s}"),
        "repetitions": reps,
        "node_steps": node_steps,
        "kernel_s": kernel,
        "kernel_ns_per_node_step": kernel * 1e9 / node_steps,
        "target_command_over_kernel_speed": TARGET_COMMAND_OVER_KERNEL,
        "target_post_run_share": TARGET_POST_RUN_SHARE,
        "first_run": variant(&first, "a config's first run: the baseline computed beside the run"),
        "repeat": variant(&repeat, "a repeat of the same config: the baseline read from the cache"),
    }))
}

/// User + system time of the waited-for children so far (and of theirs:
/// the launcher waits for the plant and the controller), s.
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we own.
    let u = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_CHILDREN, &mut u);
        u
    };
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}

/// A stage summary as JSON, with its share of `whole_s`.
fn stage_json(h: &StageHistograms, s: Stage, whole_s: f64) -> Value {
    let t = h.time(s);
    json!({
        "p50_us": t.p50_us,
        "p99_us": t.p99_us,
        "mean_us": t.mean_us,
        "count": t.count,
        "total_s": t.total_s,
        "share": t.total_s / whole_s.max(1e-12),
    })
}

fn stages_json(h: &StageHistograms, which: &[Stage], whole_s: f64) -> Value {
    let mut m = Map::new();
    for &s in which {
        m.insert(s.name().into(), stage_json(h, s, whole_s));
    }
    Value::Object(m)
}

fn compute_json(l: &Latency) -> Value {
    json!({
        "p50_us": l.quantile_ns(0.5) as f64 * 1e-3,
        "p99_us": l.quantile_ns(0.99) as f64 * 1e-3,
        "count": l.count(),
    })
}

/// The process loop's stages: the core's, commands, publish, record and
/// (lockstep) the waits.
const LOOP_STAGES: [Stage; stages::COUNT] = stages::ALL;

pub fn run(args: Args) -> CliResult {
    let (reps, duration, loop_duration) = checked(&args)?;
    let mut command = format!(
        "surfvib bench tick --reps {reps} --duration {duration} --law {}",
        args.law
    );
    if args.no_loop {
        command.push_str(" --no-loop");
    } else {
        command.push_str(&format!(
            " --loop-duration {loop_duration} --loop-reps {}",
            args.loop_reps
        ));
    }
    let side = kernel_and_plant(&args.law, duration, reps).map_err(CliError::failed)?;
    let node_steps = (side.ticks * side.steps_per_tick) as f64 * side.nodes as f64;
    let per = |s: f64| s * 1e9 / node_steps;
    let kernel_ns = per(median(side.reps.iter().map(|r| r.kernel_s).collect()));
    let plant_s = median(side.reps.iter().map(|r| r.plant_s).collect());
    let plant_ns = per(plant_s);
    // The offline loop steps from tick 0's state for the whole duration:
    // the same node-steps as the plant's ticks.
    let offline_ns = per(median(side.reps.iter().map(|r| r.offline_s).collect()));
    // The median repetition's breakdown (the first whose time is the median).
    let mid = side
        .reps
        .iter()
        .find(|r| r.plant_s == plant_s)
        .expect("the median is one of the repetitions");
    let mut in_process = stages_json(&mid.stages, &stages::CORE, mid.plant_s);
    in_process["wait"] = stage_json(&mid.stages, Stage::Wait, mid.plant_s);
    let mut report = json!({
        "provenance": provenance(&command),
        "well": "the paper's 4200 m well (embedded default config), as `surfvib run --lockstep` builds it",
        "simd": format!("{:?}", Simd::detect()),
        "law": args.law,
        "nodes": side.nodes,
        "dt_s": side.dt_s,
        "steps_per_tick": side.steps_per_tick,
        "ticks": side.ticks,
        "repetitions": reps,
        "statistic": "median of the repetitions, kernel and plant alternating in one thread",
        "kernel_ns_per_node_step": kernel_ns,
        "plant_ns_per_node_step": plant_ns,
        "plant_over_kernel_speed": kernel_ns / plant_ns,
        "target_plant_over_kernel_speed": TARGET_PLANT_OVER_KERNEL,
        "offline_ns_per_node_step": offline_ns,
        "offline_over_kernel_speed": kernel_ns / offline_ns,
        "target_offline_over_kernel_speed": TARGET_OFFLINE_OVER_KERNEL,
        "plant_tick_compute_us": compute_json(&mid.compute),
        "plant_stages": in_process,
    });
    if !args.no_loop {
        // The plant's own defaults for each mode: what `surfvib run` does.
        let defaults = PlantOptions::default();
        let case = |lockstep: bool| TickCase {
            rate_hz: 1000.0,
            spin_guard_s: defaults.spin_us * 1e-6,
            wake_latency_us: WakeLatency::bound_us(defaults.wake_latency_us, lockstep),
        };
        // Real time without the wake-up latency bound (`--wake-latency-us
        // off`): CPUs halt between ticks, and what that does to the tick
        // compute is the gap the bound closes.
        let halting = TickCase {
            wake_latency_us: None,
            ..case(false)
        };
        // Alternating, so that a noisy minute of the host falls on every
        // kind alike; each kind's median run is compared.
        let kinds = [(case(true), true), (case(false), false), (halting, false)];
        let mut runs: [Vec<TickRun>; 3] = Default::default();
        for rep in 1..=args.loop_reps {
            errln!(
                "bench tick: process loop, repetition {rep}/{}: lockstep, real time ({loop_duration} s), real time without the wake-up latency bound ({loop_duration} s)",
                args.loop_reps
            );
            for ((c, lockstep), kind) in kinds.iter().zip(&mut runs) {
                kind.push(run_loop(*c, loop_duration, *lockstep).map_err(CliError::failed)?);
            }
        }
        let p50 = |r: &TickRun| r.compute.quantile_ns(0.5) as f64;
        let each_p50 =
            |runs: &[TickRun]| -> Vec<f64> { runs.iter().map(|r| p50(r) * 1e-3).collect() };
        let p50s = runs.each_ref().map(|k| each_p50(k));
        let [lock, rt, rt_halting] = runs.map(|mut k| {
            k.sort_by(|a, b| p50(a).total_cmp(&p50(b)));
            k.swap_remove(k.len() / 2)
        });
        let loop_json = |r: &super::latency::TickRun| {
            let whole: f64 = LOOP_STAGES
                .iter()
                .map(|&s| r.stages.total_ns(s) as f64 * 1e-9)
                .sum();
            json!({
                "ticks": r.ticks,
                "overruns": r.overruns,
                "tick_compute_us": compute_json(&r.compute),
                "stages": stages_json(&r.stages, &LOOP_STAGES, whole),
                "rt_setup": r.rt_setup,
            })
        };
        report["process_loop"] = json!({
            "lockstep": loop_json(&lock),
            "real_time": loop_json(&rt),
            "real_time_over_lockstep_compute_p50": p50(&rt) / p50(&lock).max(1.0),
            "real_time_no_wake_bound": loop_json(&rt_halting),
            "real_time_no_wake_bound_over_lockstep_compute_p50": p50(&rt_halting) / p50(&lock).max(1.0),
            // Without a cpuidle driver the bound changes nothing: the two
            // real-time kinds are then the same set-up.
            "cpu_idle_driver": surfvib_plant::rt::os::cpuidle_driver(),
            "target_real_time_over_lockstep": TARGET_REALTIME_OVER_LOCKSTEP,
            "repetitions": args.loop_reps,
            "statistic": "each kind's run with the median tick compute p50 of its repetitions, the kinds alternating",
            "tick_compute_p50_us_each": {
                "lockstep": p50s[0],
                "real_time": p50s[1],
                "real_time_no_wake_bound": p50s[2],
            },
        });
    }
    if !args.no_command {
        command.push_str(&format!(
            " --command-duration {} --command-reps {}",
            args.command_duration, args.command_reps
        ));
        report["provenance"] = provenance(&command);
        report["whole_command"] =
            whole_command(args.command_duration, args.command_reps).map_err(CliError::failed)?;
    } else {
        command.push_str(" --no-command");
        report["provenance"] = provenance(&command);
    }
    if args.json {
        print_json(&report);
    } else {
        out!("{}", text(&report));
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// What the two real-time kinds of the process-loop results `l` are, when
/// the kernel had no cpuidle driver (`None`: it had one).
fn no_cpuidle_driver(l: &Value) -> Option<String> {
    l.get("cpu_idle_driver").is_some_and(Value::is_null).then(|| format!(
        "this kernel has no cpuidle driver ({}: none): idle CPUs halt whatever the bound, so both real-time kinds ran the same set-up here",
        surfvib_plant::rt::os::CPUIDLE_DRIVER_FILE
    ))
}

/// One stage table: name, p50, p99, mean (us), share.
fn stage_table(stages: &Value, share_of: &str) -> String {
    let mut out = format!(
        "  {:<9} {:>9} {:>9} {:>9} {:>8}  {}\n",
        "stage", "p50 us", "p99 us", "mean us", "count", share_of
    );
    // In tick order (the JSON object's keys are sorted).
    for (name, s) in stages::ALL
        .iter()
        .filter_map(|st| Some((st.name(), stages.get(st.name())?)))
    {
        out.push_str(&format!(
            "  {:<9} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>6.1}%\n",
            name,
            f(&s["p50_us"]),
            f(&s["p99_us"]),
            f(&s["mean_us"]),
            s["count"],
            100.0 * f(&s["share"])
        ));
    }
    out
}

fn text(r: &Value) -> String {
    let mut out = format!(
        "plant tick against its kernel: {} nodes, dt {:.3e} s, {} steps per tick, {} ticks, law {}, {} (median of {} repetitions)\n",
        r["nodes"], f(&r["dt_s"]), r["steps_per_tick"], r["ticks"],
        r["law"].as_str().unwrap_or("?"), r["simd"].as_str().unwrap_or("?"), r["repetitions"]
    );
    out.push_str(&format!(
        "  kernel {:.2} ns per node-step, plant in lockstep {:.2} ns per node-step: plant at {:.3} of the kernel's speed (target >= {})\n",
        f(&r["kernel_ns_per_node_step"]),
        f(&r["plant_ns_per_node_step"]),
        f(&r["plant_over_kernel_speed"]),
        r["target_plant_over_kernel_speed"]
    ));
    out.push_str(&format!(
        "  offline runner (simulate's loop, statistics and a 1 ms time series) {:.2} ns per node-step: at {:.3} of the kernel's speed (target >= {})\n",
        f(&r["offline_ns_per_node_step"]),
        f(&r["offline_over_kernel_speed"]),
        r["target_offline_over_kernel_speed"]
    ));
    out.push_str(&format!(
        "  core tick compute p50 {:.2} us, p99 {:.2} us\n",
        f(&r["plant_tick_compute_us"]["p50_us"]),
        f(&r["plant_tick_compute_us"]["p99_us"])
    ));
    out.push_str(&stage_table(&r["plant_stages"], "of plant time"));
    if let Some(l) = r.get("process_loop") {
        for (key, title) in [
            ("lockstep", "process loop, lockstep (no controller)"),
            ("real_time", "process loop, real time 1 kHz (no controller)"),
            (
                "real_time_no_wake_bound",
                "process loop, real time 1 kHz, no wake-up latency bound (--wake-latency-us off; no controller)",
            ),
        ] {
            let Some(x) = l.get(key) else { continue };
            out.push_str(&format!(
                "{title}: {} ticks, tick compute p50 {:.2} us, p99 {:.2} us, {} overruns\n",
                x["ticks"],
                f(&x["tick_compute_us"]["p50_us"]),
                f(&x["tick_compute_us"]["p99_us"]),
                x["overruns"]
            ));
            out.push_str(&stage_table(&x["stages"], "of staged time"));
        }
        out.push_str(&format!(
            "  real time / lockstep tick compute p50: {:.2} (target <= {}); without the wake-up latency bound: {:.2}\n",
            f(&l["real_time_over_lockstep_compute_p50"]),
            l["target_real_time_over_lockstep"],
            f(&l["real_time_no_wake_bound_over_lockstep_compute_p50"])
        ));
        if let Some(same) = no_cpuidle_driver(l) {
            out.push_str(&format!("  {same}\n"));
        }
        if let Some(each) = l.get("tick_compute_p50_us_each") {
            let us = |v: &Value| {
                v.as_array()
                    .map(|a| {
                        a.iter()
                            .map(|x| format!("{:.2}", f(x)))
                            .collect::<Vec<_>>()
                            .join(" ")
                    })
                    .unwrap_or_default()
            };
            out.push_str(&format!(
                "  each kind's run with the median p50 of {} alternating repetitions; p50 us of each: lockstep {}, real time {}, no wake-up bound {}\n",
                l["repetitions"],
                us(&each["lockstep"]),
                us(&each["real_time"]),
                us(&each["real_time_no_wake_bound"])
            ));
        }
    }
    if let Some(w) = r.get("whole_command") {
        for v in [&w["first_run"], &w["repeat"]] {
            let t = &v["median_run_timing"];
            let baseline = if t["baseline_cached"].as_bool() == Some(true) {
                format!("baseline {:.3} from the cache", f(&t["baseline_s"]))
            } else {
                format!(
                    "baseline {:.3} beside the run (waited {:.3} after it)",
                    f(&t["baseline_s"]),
                    f(&t["baseline_wait_s"])
                )
            };
            out.push_str(&format!(
                "whole command `{}`, {} (median of {}, alternating with its kernel): {:.3} s against the kernel's {:.3} s for {:.3e} node-steps ({:.2} against {:.2} ns per node-step): at {:.3} of the kernel's speed (target >= {})\n",
                w["command"].as_str().unwrap_or("?"),
                v["what"].as_str().unwrap_or("?"),
                w["repetitions"],
                f(&v["command_s"]),
                f(&w["kernel_s"]),
                f(&w["node_steps"]),
                f(&v["command_ns_per_node_step"]),
                f(&w["kernel_ns_per_node_step"]),
                f(&v["command_over_kernel_speed"]),
                w["target_command_over_kernel_speed"]
            ));
            out.push_str(&format!(
                "  its own timing, s: start and stop {:.3}, plant run {:.3}, {baseline}, plots {:.3}, post-run {:.3} of {:.3}: {:.1}% (target < {:.0}%); outside it (launcher start, the report attached to the recording, exit) {:.3}\n",
                f(&t["start_stop_s"]),
                f(&t["run_s"]),
                f(&t["plots_s"]),
                f(&t["post_run_s"]),
                f(&t["total_s"]),
                100.0 * f(&v["post_run_share"]),
                100.0 * TARGET_POST_RUN_SHARE,
                f(&v["outside_timing_s"])
            ));
            out.push_str(&format!(
                "  the three processes' CPU time (user + system, median) {:.3} s: on {} cores no less than {:.3} s of wall time, so at most {:.3} of the kernel's speed\n",
                f(&v["cpu_s"]),
                v["cores"],
                f(&v["cpu_s"]) / f(&v["cores"]).max(1.0),
                f(&v["cpu_bound_over_kernel_speed"])
            ));
        }
    }
    out.push_str(&format!("{}\n", provenance_line(&r["provenance"])));
    out
}

/// The markdown section of `bench report`: the targets as a table, then the
/// stage breakdowns as printed.
pub fn markdown(r: &Value) -> String {
    let mut md = String::from("## Plant tick against its kernel\n\n");
    md.push_str(&format!("{}\n\n", provenance_line(&r["provenance"])));
    md.push_str("| target | measured | verdict |\n|---|---|---|\n");
    let speed = f(&r["plant_over_kernel_speed"]);
    md.push_str(&format!(
        "| the plant in lockstep with a built-in law ({}) at least {} of its kernel's speed, one thread, alternating | kernel {:.2} ns, plant {:.2} ns per node-step: {speed:.3} | {} |\n",
        r["law"].as_str().unwrap_or("?"),
        TARGET_PLANT_OVER_KERNEL,
        f(&r["kernel_ns_per_node_step"]),
        f(&r["plant_ns_per_node_step"]),
        if speed >= TARGET_PLANT_OVER_KERNEL { "met" } else { "missed" }
    ));
    let offline = f(&r["offline_over_kernel_speed"]);
    md.push_str(&format!(
        "| the offline runner (`simulate`'s loop) at least {} of its kernel's speed, same process, alternating | {:.2} ns per node-step: {offline:.3} | {} |\n",
        TARGET_OFFLINE_OVER_KERNEL,
        f(&r["offline_ns_per_node_step"]),
        if offline >= TARGET_OFFLINE_OVER_KERNEL { "met" } else { "missed" }
    ));
    if let Some(l) = r.get("process_loop") {
        let ratio = f(&l["real_time_over_lockstep_compute_p50"]);
        md.push_str(&format!(
            "| process loop: real-time tick compute median at most {} x the lockstep one (each the median run of {}, alternating) | {:.2} us against {:.2} us: {ratio:.2} | {} |\n",
            TARGET_REALTIME_OVER_LOCKSTEP,
            l.get("repetitions").and_then(Value::as_u64).unwrap_or(1),
            f(&l["real_time"]["tick_compute_us"]["p50_us"]),
            f(&l["lockstep"]["tick_compute_us"]["p50_us"]),
            if ratio <= TARGET_REALTIME_OVER_LOCKSTEP { "met" } else { "missed" }
        ));
        if let Some(halting) = l.get("real_time_no_wake_bound") {
            let ratio = f(&l["real_time_no_wake_bound_over_lockstep_compute_p50"]);
            let same = no_cpuidle_driver(l).map_or_else(String::new, |s| format!(" ({s})"));
            md.push_str(&format!(
                "| the same without the plant's CPU wake-up latency bound (`--wake-latency-us off`: a CPU halts between ticks){same} | {:.2} us against {:.2} us: {ratio:.2} | {} |\n",
                f(&halting["tick_compute_us"]["p50_us"]),
                f(&l["lockstep"]["tick_compute_us"]["p50_us"]),
                if ratio <= TARGET_REALTIME_OVER_LOCKSTEP { "met" } else { "missed" }
            ));
        }
    }
    if let Some(w) = r.get("whole_command") {
        for (v, label) in [
            (&w["first_run"], "a config's first run"),
            (&w["repeat"], "a repeat (baseline cached)"),
        ] {
            let speed = f(&v["command_over_kernel_speed"]);
            md.push_str(&format!(
                "| the whole `{}` command (processes, recording, baseline, plots, report), {label}, at least {} of its kernel's speed, alternating | {:.3} s against {:.3} s: {speed:.3} | {} |\n",
                w["command"].as_str().unwrap_or("?"),
                TARGET_COMMAND_OVER_KERNEL,
                f(&v["command_s"]),
                f(&w["kernel_s"]),
                if speed >= TARGET_COMMAND_OVER_KERNEL { "met" } else { "missed" }
            ));
            let share = f(&v["post_run_share"]);
            // Counting all that is outside the run's own timing as post-run
            // work (most of it is the report's attachment): the strict share.
            let t = &v["median_run_timing"];
            let strict = (f(&t["post_run_s"]) + f(&v["outside_timing_s"])) / f(&v["command_s"]);
            md.push_str(&format!(
                "| its post-run work, {label}, under {:.0}% of its wall time (the median run's own timing; with what is outside it, the report's attachment, launcher start and exit, as post-run work) | {:.1}% ({:.1}%) | {} |\n",
                100.0 * TARGET_POST_RUN_SHARE,
                100.0 * share,
                100.0 * strict,
                if share.max(strict) < TARGET_POST_RUN_SHARE { "met" } else { "missed" }
            ));
        }
    }
    md.push_str("\n```text\n");
    md.push_str(&text(r));
    md.push_str("```\n");
    md
}
