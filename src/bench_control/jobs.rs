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

/// The variable a Kubernetes Indexed Job's manifest sets to its
/// `completions`, for `--shard auto`.
pub const COUNT_VAR: &str = "SURFVIB_SHARD_COUNT";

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
            format!("--shard {text:?} is not allowed: use I/N with whole numbers 1 <= I <= N (e.g. 1/4), or auto (from a Slurm array or a Kubernetes Indexed Job)")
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

    /// `--shard auto`: the shard a batch scheduler gave this process, from
    /// its environment (`var` looks a variable up):
    ///
    /// - a Slurm job array: `SLURM_ARRAY_TASK_ID` among `SLURM_ARRAY_TASK_MIN`
    ///   to `SLURM_ARRAY_TASK_MAX` by `SLURM_ARRAY_TASK_STEP` (1 if unset),
    ///   `SLURM_ARRAY_TASK_COUNT` tasks in all, so `--array=0-3` and
    ///   `--array=1-4` both give shards 1/4 to 4/4; an array with gaps
    ///   (`--array=1,3,8`) is refused, its tasks' order being unknown;
    /// - a Kubernetes Indexed Job: `JOB_COMPLETION_INDEX` (0-based) and the
    ///   count from [`COUNT_VAR`], which the manifest sets to its
    ///   `completions` (Kubernetes does not export that itself).
    ///
    /// Neither or both set is an error that says what to give instead.
    pub fn from_env(var: &dyn Fn(&str) -> Option<String>) -> Result<(Shard, String), String> {
        let slurm = var("SLURM_ARRAY_TASK_ID");
        let k8s = var("JOB_COMPLETION_INDEX");
        match (slurm, k8s) {
            (Some(_), Some(_)) => Err(
                "--shard auto: both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set, so the scheduler is ambiguous: give --shard I/N".into(),
            ),
            (None, None) => Err(format!(
                "--shard auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array, sbatch --array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job, with {COUNT_VAR}) is set: run it as an array task or give --shard I/N"
            )),
            (Some(_), None) => {
                let num = |name: &str, default: Option<u64>| -> Result<u64, String> {
                    match var(name) {
                        Some(v) => v.trim().parse::<u64>().map_err(|_| {
                            format!("--shard auto: {name}={v:?} is not a whole number")
                        }),
                        None => default.ok_or_else(|| {
                            format!("--shard auto: SLURM_ARRAY_TASK_ID is set but {name} is not (Slurm sets both for a job array)")
                        }),
                    }
                };
                let id_n = num("SLURM_ARRAY_TASK_ID", None)?;
                let count = num("SLURM_ARRAY_TASK_COUNT", None)?;
                let min = num("SLURM_ARRAY_TASK_MIN", None)?;
                let max = num("SLURM_ARRAY_TASK_MAX", Some(min))?;
                let step = num("SLURM_ARRAY_TASK_STEP", Some(1))?.max(1);
                let contiguous = max >= min && (max - min) / step + 1 == count && (max - min) % step == 0;
                if !contiguous {
                    return Err(format!(
                        "--shard auto: the Slurm array {min}-{max}:{step} does not hold {count} evenly spaced tasks (an array with gaps, e.g. --array=1,3,8?): use --array=0-{} or give --shard I/N",
                        count.saturating_sub(1)
                    ));
                }
                if id_n < min || id_n > max || (id_n - min) % step != 0 {
                    return Err(format!(
                        "--shard auto: SLURM_ARRAY_TASK_ID={id_n} is not a task of the array {min}-{max}:{step}"
                    ));
                }
                let shard = Shard { index: (id_n - min) / step + 1, count };
                Ok((shard, format!("SLURM_ARRAY_TASK_ID={id_n} of the array {min}-{max}:{step}")))
            }
            (None, Some(index)) => {
                let i: u64 = index.trim().parse().map_err(|_| {
                    format!("--shard auto: JOB_COMPLETION_INDEX={index:?} is not a whole number")
                })?;
                let count = var(COUNT_VAR).ok_or_else(|| {
                    format!("--shard auto: JOB_COMPLETION_INDEX is set but {COUNT_VAR} is not: set it to the Indexed Job's completions (docs/cluster.md)")
                })?;
                let n: u64 = count.trim().parse().ok().filter(|n| *n > 0).ok_or_else(|| {
                    format!("--shard auto: {COUNT_VAR}={count:?} is not allowed: a whole number >= 1 (the Indexed Job's completions)")
                })?;
                if i >= n {
                    return Err(format!(
                        "--shard auto: JOB_COMPLETION_INDEX={i} is not below {COUNT_VAR}={n} (the index is 0-based)"
                    ));
                }
                Ok((Shard { index: i + 1, count: n }, format!("JOB_COMPLETION_INDEX={i} of {COUNT_VAR}={n}")))
            }
        }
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

    /// `Shard::from_env` over the variables `vars` only.
    fn from(vars: &[(&str, &str)]) -> Result<(Shard, String), String> {
        let owned: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Shard::from_env(&|name| {
            owned
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
        })
    }

    fn slurm(id: &str, min: &str, max: &str, count: &str) -> Vec<(&'static str, String)> {
        vec![
            ("SLURM_ARRAY_TASK_ID", id.into()),
            ("SLURM_ARRAY_TASK_MIN", min.into()),
            ("SLURM_ARRAY_TASK_MAX", max.into()),
            ("SLURM_ARRAY_TASK_COUNT", count.into()),
        ]
    }

    fn shard_of(vars: &[(&'static str, String)]) -> Result<Shard, String> {
        let v: Vec<(&str, &str)> = vars.iter().map(|(k, v)| (*k, v.as_str())).collect();
        from(&v).map(|(s, _)| s)
    }

    #[test]
    fn a_slurm_array_task_is_its_place_in_the_array_1_based() {
        let sh = |index, count| Ok(Shard { index, count });
        // --array=0-3 and --array=1-4 are the same four shards.
        for (id, want) in [("0", 1), ("1", 2), ("3", 4)] {
            assert_eq!(shard_of(&slurm(id, "0", "3", "4")), sh(want, 4));
        }
        for (id, want) in [("1", 1), ("4", 4)] {
            assert_eq!(shard_of(&slurm(id, "1", "4", "4")), sh(want, 4));
        }
        // --array=10-16:3 is tasks 10, 13, 16.
        let mut stepped = slurm("13", "10", "16", "3");
        stepped.push(("SLURM_ARRAY_TASK_STEP", "3".into()));
        assert_eq!(shard_of(&stepped), sh(2, 3));
        // A single task array.
        assert_eq!(shard_of(&slurm("7", "7", "7", "1")), sh(1, 1));
        let (_, source) = from(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ])
        .unwrap();
        assert_eq!(source, "SLURM_ARRAY_TASK_ID=2 of the array 0-3:1");
    }

    #[test]
    fn a_slurm_array_with_gaps_or_a_stray_id_is_refused() {
        // --array=1,3,8: min 1, max 8, 3 tasks, not evenly spaced.
        let e = shard_of(&slurm("3", "1", "8", "3")).unwrap_err();
        assert!(e.contains("gaps") && e.contains("--array=0-2"), "{e}");
        let e = shard_of(&slurm("9", "0", "3", "4")).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_ID=9 is not a task"), "{e}");
        let e = shard_of(&slurm("x", "0", "3", "4")).unwrap_err();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID=\"x\" is not a whole number"),
            "{e}"
        );
        let e = from(&[("SLURM_ARRAY_TASK_ID", "1")]).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT is not"), "{e}");
    }

    #[test]
    fn a_kubernetes_completion_index_is_0_based_with_an_explicit_count() {
        let k8s = |i: &str, n: &str| from(&[("JOB_COMPLETION_INDEX", i), (COUNT_VAR, n)]);
        assert_eq!(k8s("0", "4").unwrap().0, Shard { index: 1, count: 4 });
        assert_eq!(k8s("3", "4").unwrap().0, Shard { index: 4, count: 4 });
        assert!(k8s("4", "4").unwrap_err().contains("0-based"));
        assert!(k8s("0", "0").unwrap_err().contains(">= 1"));
        let e = from(&[("JOB_COMPLETION_INDEX", "0")]).unwrap_err();
        assert!(e.contains(COUNT_VAR) && e.contains("completions"), "{e}");
    }

    #[test]
    fn no_scheduler_or_two_of_them_is_refused_naming_the_variables() {
        let e = from(&[]).unwrap_err();
        for name in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "--shard I/N"] {
            assert!(e.contains(name), "{e}");
        }
        let e = from(&[("SLURM_ARRAY_TASK_ID", "0"), ("JOB_COMPLETION_INDEX", "0")]).unwrap_err();
        assert!(e.contains("both"), "{e}");
    }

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
