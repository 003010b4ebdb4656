//! The settings of a benchmark, its jobs in a fixed order, shards of them,
//! and the runs as JSON records (units at the edge: kN, m/h, g).
//!
//! The job list depends only on the settings: scenarios in the order given,
//! and for each, the no-vibration baseline, the grid of fixed settings
//! (amplitude-major), then the laws; each of those for every seed of a
//! noisy scenario. Shard I/N takes the jobs whose position p has
//! p mod N = I - 1, so shards are disjoint, cover every job and balance
//! the expensive scenarios across machines.

use serde::{Deserialize, Serialize};
use surfvib_shared::units::{kn_to_n, m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};

use super::RunMetrics;

/// One scenario of a benchmark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioEntry {
    /// The file as given on the command line.
    pub file: String,
    /// `[scenario] name`.
    pub name: String,
    /// Simulated time of each run, s.
    pub duration_s: f64,
    /// It has seeded noise (a `sensor_fault` with `fault = "noise"`): it runs once per seed.
    pub noisy: bool,
    /// FNV-1a of the resolved config (TOML), so shards can prove they ran the same thing.
    pub config_digest: String,
    /// It has controller events (`controller_kill`, `controller_hang`),
    /// which the launcher cannot apply to an external controller: the
    /// external law does not run on it.
    #[serde(default)]
    pub controller_events: bool,
}

/// Everything that decides the job list and the runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub scenarios: Vec<ScenarioEntry>,
    /// The laws scored (built-in names, and `external` with `--external`).
    pub laws: Vec<String>,
    /// `--external`: the shell command that starts the external controller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<String>,
    /// The oracle's sweep grid.
    pub amplitudes_kn: Vec<f64>,
    pub frequencies_hz: Vec<f64>,
    /// Seeds per noisy scenario: seed i adds i to each noise fault's seed
    /// (seed 0 is the file's own).
    pub seeds: u64,
    /// Plant tick and control period, ms.
    pub tick_ms: f64,
    pub period_ms: f64,
}

/// What a job runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "case", rename_all = "snake_case")]
pub enum Case {
    /// No vibration (the fixed law at amplitude 0).
    Baseline,
    /// A fixed setting of the oracle's grid.
    Grid {
        amplitude_kn: f64,
        frequency_hz: f64,
    },
    /// A law as shipped (its defaults; `fixed` at 20 kN, 10 Hz).
    Law { law: String },
}

/// One run of the benchmark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// Index into [`Settings::scenarios`].
    pub scenario: usize,
    #[serde(flatten)]
    pub case: Case,
    /// The seed of a noisy scenario, else None.
    pub seed: Option<u64>,
}

impl Job {
    /// The law and fixed setting (N, Hz) it runs.
    pub fn law(&self) -> (&str, Option<f64>, Option<f64>) {
        match &self.case {
            Case::Baseline => ("fixed", Some(0.0), None),
            Case::Grid {
                amplitude_kn,
                frequency_hz,
            } => ("fixed", Some(kn_to_n(*amplitude_kn)), Some(*frequency_hz)),
            Case::Law { law } => (law.as_str(), None, None),
        }
    }
}

/// Every job of `s`, in the fixed order.
pub fn jobs(s: &Settings) -> Vec<Job> {
    let mut out = Vec::new();
    for (i, sc) in s.scenarios.iter().enumerate() {
        let mut cases = vec![Case::Baseline];
        for &a in &s.amplitudes_kn {
            for &f in &s.frequencies_hz {
                cases.push(Case::Grid {
                    amplitude_kn: a,
                    frequency_hz: f,
                });
            }
        }
        cases.extend(
            s.laws
                .iter()
                .filter(|l| !(sc.controller_events && l.as_str() == super::external::LAW))
                .map(|l| Case::Law { law: l.clone() }),
        );
        let seeds: Vec<Option<u64>> = if sc.noisy {
            (0..s.seeds.max(1)).map(Some).collect()
        } else {
            vec![None]
        };
        for case in cases {
            for &seed in &seeds {
                out.push(Job {
                    scenario: i,
                    case: case.clone(),
                    seed,
                });
            }
        }
    }
    out
}

/// `--shard I/N` (1 <= I <= N).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// Parses `I/N`; the error says what is allowed.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || {
            format!("--shard {text:?} is not allowed: use I/N with whole numbers 1 <= I <= N (e.g. 1/4)")
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<u64>().map_err(|_| bad())?,
            n.trim().parse::<u64>().map_err(|_| bad())?,
        );
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The positions of the jobs (of `total`) this shard runs.
    pub fn positions(&self, total: usize) -> Vec<usize> {
        (0..total)
            .filter(|p| *p as u64 % self.count == self.index - 1)
            .collect()
    }
}

/// How a run ended: `ok` (measured and scored) or `failed` (its error
/// kept, nothing measured, counted in no aggregate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Absent in shards written before failed runs were kept: all were ok.
    #[default]
    Ok,
    Failed,
}

/// A run as JSON: the job, how it ended, and (when it ran to its end)
/// what it measured, in labelled units. A failed run is a record too, so
/// one failure costs that run only, never the others.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    #[serde(flatten)]
    pub job: Job,
    #[serde(default)]
    pub status: RunStatus,
    /// Why a failed run failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// None for a failed run.
    #[serde(flatten)]
    pub measured: Option<Measured>,
}

/// What a run that ran to its end measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    pub sim_time_s: f64,
    pub wob_mean_kn: f64,
    pub rop_mean_m_per_h: f64,
    pub time_in_grade_s: Vec<f64>,
    pub rms_peak_g: f64,
    /// Mean WOB per block (`block_s`) from t = 0, kN.
    pub wob_blocks_kn: Vec<f64>,
    pub block_s: f64,
    pub commands: u64,
    pub tv_amplitude_kn: f64,
    pub tv_frequency_hz: f64,
    pub watchdog_trips: u64,
    /// Time the vibrator's envelope cut the force, s (absent in shards
    /// written before the envelope existed: 0).
    #[serde(default)]
    pub envelope_bound_s: f64,
}

impl RunRecord {
    pub fn new(job: Job, m: &RunMetrics, block_s: f64) -> RunRecord {
        RunRecord {
            job,
            status: RunStatus::Ok,
            error: None,
            measured: Some(Measured {
                sim_time_s: m.sim_time_s,
                wob_mean_kn: n_to_kn(m.wob_mean_n),
                rop_mean_m_per_h: m_per_s_to_m_per_h(m.rop_mean_m_s),
                time_in_grade_s: m.time_in_grade_s.clone(),
                rms_peak_g: m_per_s2_to_g(m.rms_peak_m_s2),
                wob_blocks_kn: m.wob_blocks_n.iter().map(|&w| n_to_kn(w)).collect(),
                block_s,
                commands: m.commands,
                tv_amplitude_kn: n_to_kn(m.tv_amplitude_n),
                tv_frequency_hz: m.tv_frequency_hz,
                watchdog_trips: m.watchdog_trips,
                envelope_bound_s: m.envelope_bound_s,
            }),
        }
    }

    /// A run that did not finish: only the job and why.
    pub fn failed(job: Job, error: String) -> RunRecord {
        RunRecord {
            job,
            status: RunStatus::Failed,
            error: Some(error),
            measured: None,
        }
    }

    /// Back to SI for scoring; None for a failed run.
    pub fn metrics(&self) -> Option<RunMetrics> {
        let m = self
            .measured
            .as_ref()
            .filter(|_| self.status == RunStatus::Ok)?;
        Some(RunMetrics {
            sim_time_s: m.sim_time_s,
            wob_mean_n: kn_to_n(m.wob_mean_kn),
            rop_mean_m_s: m.rop_mean_m_per_h / 3600.0,
            time_in_grade_s: m.time_in_grade_s.clone(),
            rms_peak_m_s2: surfvib_shared::units::g_to_m_per_s2(m.rms_peak_g),
            wob_blocks_n: m.wob_blocks_kn.iter().map(|&w| kn_to_n(w)).collect(),
            commands: m.commands,
            tv_amplitude_n: kn_to_n(m.tv_amplitude_kn),
            tv_frequency_hz: m.tv_frequency_hz,
            watchdog_trips: m.watchdog_trips,
            envelope_bound_s: m.envelope_bound_s,
        })
    }

    /// The block length of a measured run, s.
    pub fn block_s(&self) -> Option<f64> {
        self.measured.as_ref().map(|m| m.block_s)
    }
}

/// "N of M runs failed: first <job>: <error>; ..." naming up to `shown`
/// of them; None when every run is ok.
pub fn failure_summary(settings: &Settings, runs: &[RunRecord], shown: usize) -> Option<String> {
    let failed: Vec<&RunRecord> = runs
        .iter()
        .filter(|r| r.status == RunStatus::Failed)
        .collect();
    if failed.is_empty() {
        return None;
    }
    let named: Vec<String> = failed
        .iter()
        .take(shown)
        .map(|r| {
            format!(
                "{}: {}",
                describe(settings, &r.job),
                r.error.as_deref().unwrap_or("no error recorded")
            )
        })
        .collect();
    Some(format!(
        "{} of {} runs failed (rows with status \"failed\", not scored; every other run is in the results): {}{}",
        failed.len(),
        runs.len(),
        named.join("; "),
        if failed.len() > shown {
            format!("; and {} more", failed.len() - shown)
        } else {
            String::new()
        }
    ))
}

/// The runs of one or more shards, checked against the job list of
/// `settings`: every job exactly once. Returns them in job order.
pub fn complete(settings: &Settings, runs: Vec<RunRecord>) -> Result<Vec<RunRecord>, String> {
    let all = jobs(settings);
    let mut slots: Vec<Option<RunRecord>> = vec![None; all.len()];
    for r in runs {
        let Some(p) = all.iter().position(|j| *j == r.job) else {
            return Err(format!(
                "a run for {} is not a job of these settings",
                describe(settings, &r.job)
            ));
        };
        if slots[p].is_some() {
            return Err(format!(
                "the run for {} appears twice (the same shard given twice?)",
                describe(settings, &r.job)
            ));
        }
        slots[p] = Some(r);
    }
    let missing: Vec<String> = slots
        .iter()
        .zip(&all)
        .filter(|(s, _)| s.is_none())
        .map(|(_, j)| describe(settings, j))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "{} of {} runs are missing (a shard not given?), first {}",
            missing.len(),
            all.len(),
            missing[0]
        ));
    }
    Ok(slots.into_iter().flatten().collect())
}

/// A job in words, for messages.
pub fn describe(settings: &Settings, j: &Job) -> String {
    let scenario = settings
        .scenarios
        .get(j.scenario)
        .map_or("?", |s| s.name.as_str());
    let seed = j.seed.map_or(String::new(), |s| format!(", seed {s}"));
    format!("scenario {scenario}, {}{seed}", case_words(&j.case))
}

/// A case in words: "no vibration", "fixed 20 kN at 10 Hz", "law adaptive".
pub fn case_words(case: &Case) -> String {
    match case {
        Case::Baseline => "no vibration".to_string(),
        Case::Grid {
            amplitude_kn,
            frequency_hz,
        } => format!("fixed {amplitude_kn} kN at {frequency_hz} Hz"),
        Case::Law { law } => format!("law {law}"),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Scenario a, and b with seeded noise; laws fixed and adaptive; a grid
    /// of 10 and 20 kN at 5 Hz.
    pub(crate) fn settings() -> Settings {
        let sc = |name: &str, noisy| ScenarioEntry {
            file: format!("{name}.toml"),
            name: name.into(),
            duration_s: 1.0,
            noisy,
            config_digest: "0".into(),
            controller_events: false,
        };
        Settings {
            scenarios: vec![sc("a", false), sc("b", true)],
            laws: vec!["fixed".into(), "adaptive".into()],
            external: None,
            amplitudes_kn: vec![10.0, 20.0],
            frequencies_hz: vec![5.0],
            seeds: 3,
            tick_ms: 1.0,
            period_ms: 100.0,
        }
    }

    #[test]
    fn jobs_cover_cases_and_seeds_of_noisy_scenarios_only() {
        let j = jobs(&settings());
        // 1 baseline + 2 grid + 2 laws = 5 cases; scenario b has 3 seeds.
        assert_eq!(j.len(), 5 + 5 * 3);
        assert!(j[..5].iter().all(|j| j.seed.is_none()));
        assert_eq!(j[5].seed, Some(0));
        assert_eq!(j[7].seed, Some(2));
    }

    #[test]
    fn shards_are_disjoint_and_cover_every_job() {
        let total = jobs(&settings()).len();
        let mut seen: Vec<usize> = (1..=3)
            .flat_map(|i| Shard { index: i, count: 3 }.positions(total))
            .collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..total).collect::<Vec<_>>());
    }

    #[test]
    fn bad_shards_are_refused_by_name() {
        for bad in ["3/2", "0/2", "1/0", "1", "a/b", "1/2/3"] {
            let e = Shard::parse(bad).unwrap_err();
            assert!(e.contains("--shard") && e.contains("1 <= I <= N"), "{e}");
        }
        assert_eq!(Shard::parse("2/2"), Ok(Shard { index: 2, count: 2 }));
    }

    #[test]
    fn complete_wants_every_job_once() {
        let s = settings();
        let rec = |j: Job| RunRecord::new(j, &RunMetrics::default(), 1.0);
        let all: Vec<RunRecord> = jobs(&s).into_iter().map(rec).collect();
        assert_eq!(complete(&s, all.clone()).unwrap().len(), all.len());
        let e = complete(&s, all[1..].to_vec()).unwrap_err();
        assert!(e.contains("1 of 20 runs are missing"), "{e}");
        let mut twice = all.clone();
        twice.push(all[0].clone());
        assert!(complete(&s, twice).unwrap_err().contains("twice"));
    }

    #[test]
    fn a_failed_run_survives_json_and_is_named_in_the_summary() {
        let s = settings();
        let all = jobs(&s);
        let ok = RunRecord::new(all[0].clone(), &RunMetrics::default(), 1.0);
        let bad = RunRecord::failed(all[1].clone(), "the model diverged".into());
        for r in [&ok, &bad] {
            let text = serde_json::to_string(r).unwrap();
            let back: RunRecord = serde_json::from_str(&text).unwrap();
            assert_eq!(&back, r, "{text}");
        }
        let text = serde_json::to_string(&bad).unwrap();
        assert!(
            text.contains("\"status\":\"failed\"") && !text.contains("wob_mean_kn"),
            "{text}"
        );
        assert!(bad.metrics().is_none() && ok.metrics().is_some());
        // A record of a shard from before failures were kept reads as ok.
        let mut old = serde_json::to_value(&ok).unwrap();
        old.as_object_mut().unwrap().remove("status");
        let old: RunRecord = serde_json::from_value(old).unwrap();
        assert_eq!(old.status, RunStatus::Ok);
        let runs = vec![ok.clone(), bad.clone()];
        let msg = failure_summary(&s, &runs, 3).unwrap();
        assert!(
            msg.starts_with("1 of 2 runs failed")
                && msg.contains("fixed 10 kN at 5 Hz: the model diverged"),
            "{msg}"
        );
        assert!(failure_summary(&s, &runs[..1], 3).is_none());
    }
}
