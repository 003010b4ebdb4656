//! `surfvib bench`: benchmarks users run to compare control laws
//! (`control`, `merge`), to measure transport and tick latency (`latency`),
//! solver throughput (`solver`) and where a plant tick's time goes against
//! its kernel (`tick`), and the speed targets per machine (`machine`).
//! Every subcommand reports medians or
//! percentiles and can print JSON.

pub mod control;
pub mod latency;
pub mod machine;
pub mod merge;
pub mod paper;
pub mod report;
pub mod solver;
pub mod tick;

use crate::error::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub which: Which,
}

#[derive(clap::Subcommand, Debug)]
pub enum Which {
    /// Score every control law on the scenario library against the best safe fixed setting.
    Control(control::Args),
    /// Combine `bench control --shard I/N --json` outputs into one table.
    Merge(merge::Args),
    /// Transport latency (iceoryx2, Unix socket, UDP, Modbus TCP) and plant tick lateness.
    Latency(latency::Args),
    /// Solver ns per node-step and real-time factor, 1k to 50k nodes.
    Solver(solver::Args),
    /// A plant tick's time per stage, and the lockstep plant's speed against its solver kernel.
    Tick(tick::Args),
    /// Run every benchmark and regenerate docs/benchmarks.md with its pictures.
    Report(report::Args),
    /// The speed targets on this machine, added to docs/machines.md beside every other machine's.
    Machine(machine::Args),
}

pub fn run(args: Args) -> CliResult {
    match args.which {
        Which::Control(a) => control::run(a),
        Which::Merge(a) => merge::run(a),
        Which::Latency(a) => latency::run(a),
        Which::Solver(a) => solver::run(a),
        Which::Tick(a) => tick::run(a),
        Which::Report(a) => report::run(a),
        Which::Machine(a) => machine::run(a),
    }
}

/// The first `name : value` line of /proc/cpuinfo's text named `name`.
pub fn cpuinfo_field(cpuinfo: &str, name: &str) -> Option<String> {
    cpuinfo.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        (k.trim() == name).then(|| v.trim().to_string())
    })
}

/// A number of a benchmark's JSON output (NaN where there is none).
pub fn f64_of(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// Where and when a benchmark ran, stamped into every JSON report and
/// markdown section so each number names its machine and date.
pub fn provenance(command: &str) -> serde_json::Value {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let cpu = cpuinfo_field(&read("/proc/cpuinfo"), "model name")
        .unwrap_or_else(|| "unknown CPU".to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mem_gib = read("/proc/meminfo")
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map(|kib| kib / 1024.0 / 1024.0);
    let git = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    serde_json::json!({
        "command": command,
        "date_utc": utc_date_time(),
        "cpu": cpu,
        "cores": cores,
        "memory_gib": mem_gib.map(|g| (g * 10.0).round() / 10.0),
        "kernel": read("/proc/sys/kernel/osrelease").trim(),
        "surfvib_version": env!("CARGO_PKG_VERSION"),
        "git_commit": git,
    })
}

/// One line naming the command, machine and date of a report, for markdown.
pub fn provenance_line(p: &serde_json::Value) -> String {
    format!(
        "Command: `{}`; measured {} on {} ({} cores, {} GiB, Linux {}), surfvib {}{}.",
        p["command"].as_str().unwrap_or("?"),
        p["date_utc"].as_str().unwrap_or("?"),
        p["cpu"].as_str().unwrap_or("?"),
        p["cores"],
        p["memory_gib"],
        p["kernel"].as_str().unwrap_or("?"),
        p["surfvib_version"].as_str().unwrap_or("?"),
        p["git_commit"]
            .as_str()
            .map_or_else(String::new, |c| format!(" at {c}")),
    )
}

/// `YYYY-MM-DD HH:MM UTC` from the system clock (civil-from-days, no time zone database needed).
fn utc_date_time() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn provenance_names_command_and_date() {
        let p = super::provenance("surfvib bench solver");
        assert_eq!(p["command"], "surfvib bench solver");
        let date = p["date_utc"].as_str().unwrap();
        assert!(date.ends_with(" UTC") && date.len() == 20, "{date}");
        assert!(super::provenance_line(&p).contains("surfvib bench solver"));
    }
}
