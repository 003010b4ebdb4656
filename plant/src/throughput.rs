//! Solver throughput: ns per node-step and real-time factor of the model on
//! the paper's well at a given grid size, friction model and time step.
//!
//! One implementation for both `cargo bench -p surfvib-plant` and
//! `surfvib bench solver`. Each case is timed in several repetitions and the
//! median is kept, because the machines it runs on are shared and noisy.
//!
//! The paper's time step (5e-5 s) is only stable down to a cell length of
//! about c * 5e-5 s (~0.26 m); on finer grids the case runs at the default
//! step instead (a fraction of the stability limit) and says so in
//! [`Measurement::dt_note`].

use std::time::Instant;

use surfvib_shared::config::{Config, FrictionModel};

use crate::model::solver::Simd;
use crate::model::{Model, ModelError, ModelSpec};

/// The paper's time step, s.
pub const PAPER_DT: f64 = 5e-5;

/// Which time step a case asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// The paper's [`PAPER_DT`], or the default where that is unstable.
    Paper,
    /// The default: a fraction of the stability limit dividing the 1 ms tick.
    Default,
}

impl Step {
    pub fn name(self) -> &'static str {
        match self {
            Step::Paper => "paper",
            Step::Default => "default",
        }
    }
}

/// One benchmark case on the paper's well (4200 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    pub friction: FrictionModel,
    /// Grid nodes wanted (the grid has about this many).
    pub nodes: usize,
    pub step: Step,
}

/// How much work per case: node-steps per repetition and repetitions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Work {
    pub node_steps_per_rep: f64,
    pub reps: usize,
}

impl Work {
    /// A short run (seconds in all) for smoke checks.
    pub const QUICK: Work = Work {
        node_steps_per_rep: 2e7,
        reps: 3,
    };
    /// The default: medians of 5 repetitions of 5e7 node-steps.
    pub const FULL: Work = Work {
        node_steps_per_rep: 5e7,
        reps: 5,
    };
}

/// What one case measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub case: Case,
    /// Nodes of the grid actually built.
    pub nodes: usize,
    /// Cell length, m.
    pub dx_m: f64,
    /// Time step run, s.
    pub dt_s: f64,
    /// Stability limit of the grid, s.
    pub stability_limit_s: f64,
    /// The paper's dt was asked for but is unstable on this grid, so the
    /// default step ran instead.
    pub paper_dt_unstable: bool,
    /// Median wall time per node and step, ns.
    pub ns_per_node_step: f64,
    /// Simulated seconds per wall-clock second (median).
    pub realtime_factor: f64,
    pub repetitions: usize,
    /// Steps per repetition.
    pub steps: u64,
    pub simd: Simd,
}

impl Measurement {
    /// Plain words on the time step, for tables.
    pub fn dt_note(&self) -> String {
        if self.paper_dt_unstable {
            format!(
                "paper dt {PAPER_DT:e} s unstable here (limit {:.2e} s): default dt",
                self.stability_limit_s
            )
        } else {
            String::new()
        }
    }
}

/// The paper's well with the friction model, grid and (optional) dt of a case.
fn spec(friction: FrictionModel, nodes: usize, dt: Option<f64>) -> Result<ModelSpec, String> {
    let mut cfg = Config::paper_default();
    cfg.friction.model = friction;
    cfg.numerics.dx_m = 4200.0 / (nodes.max(2) - 1) as f64;
    cfg.numerics.dt_s = dt;
    // Vibrating, so the friction models see sliding and sticking.
    cfg.operation.amplitude_kn = 20.0;
    cfg.operation.frequency_hz = 10.0;
    ModelSpec::from_config(&cfg, None).map_err(|e| e.to_string())
}

/// Builds the case's model; the paper's dt falls back to the default where
/// the grid makes it unstable.
fn build(case: &Case) -> Result<(Model, bool), String> {
    let want = match case.step {
        Step::Paper => Some(PAPER_DT),
        Step::Default => None,
    };
    match Model::new(&spec(case.friction, case.nodes, want)?) {
        Ok(m) => Ok((m, false)),
        Err(ModelError::Unstable { .. }) if case.step == Step::Paper => {
            let m =
                Model::new(&spec(case.friction, case.nodes, None)?).map_err(|e| e.to_string())?;
            Ok((m, true))
        }
        Err(e) => Err(e.to_string()),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Times one case: a warm-up, then `work.reps` repetitions; medians.
pub fn measure(case: &Case, work: Work, simd: Simd) -> Result<Measurement, String> {
    let mut m = measure_side_by_side(case, work, &[simd])?;
    Ok(m.remove(0))
}

/// Times one case on several compiled copies of the node loop, side by
/// side: a model per copy, all warmed up, then each repetition runs every
/// copy in turn, so a slow spell of a shared machine falls on all of them
/// alike. One measurement per copy, in the order given. A copy the CPU
/// cannot run is measured as the best one it can ([`Model::set_simd`]);
/// ask for [`Simd::available`] ones.
pub fn measure_side_by_side(
    case: &Case,
    work: Work,
    simds: &[Simd],
) -> Result<Vec<Measurement>, String> {
    let mut models = Vec::with_capacity(simds.len());
    for &simd in simds {
        let (mut model, paper_dt_unstable) = build(case)?;
        model.set_simd(simd);
        models.push((model, paper_dt_unstable, Vec::new()));
    }
    let Some((first, ..)) = models.first() else {
        return Err("no copy of the node loop to time".into());
    };
    let n = first.nodes();
    let steps = (work.node_steps_per_rep / n as f64).ceil().max(10.0) as u64;
    for (model, ..) in &mut models {
        model.run_steps(steps / 4 + 1); // warm caches and branch predictors
    }
    for _ in 0..work.reps.max(1) {
        for (model, _, times) in &mut models {
            let t = Instant::now();
            model.run_steps(steps);
            times.push(t.elapsed().as_secs_f64().max(1e-12));
        }
    }
    Ok(models
        .into_iter()
        .zip(simds)
        .map(|((model, paper_dt_unstable, times), &simd)| {
            let repetitions = times.len();
            let wall = median(times);
            Measurement {
                case: *case,
                nodes: n,
                dx_m: model.grid().h,
                dt_s: model.dt(),
                stability_limit_s: model.stability_limit(),
                paper_dt_unstable,
                ns_per_node_step: wall * 1e9 / (steps as f64 * n as f64),
                realtime_factor: steps as f64 * model.dt() / wall,
                repetitions,
                steps,
                simd,
            }
        })
        .collect())
}

/// Grid sizes of the standard table.
pub const NODES: [usize; 4] = [1_000, 5_000, 20_000, 50_000];

/// Every friction model, with its config name.
pub const FRICTION: [(FrictionModel, &str); 5] = [
    (FrictionModel::Elastoplastic, "elastoplastic"),
    (FrictionModel::Paper, "paper"),
    (FrictionModel::Dahl, "dahl"),
    (FrictionModel::Lugre, "lugre"),
    (FrictionModel::Coulomb, "coulomb"),
];

/// The config name of a friction model.
pub fn friction_name(f: FrictionModel) -> &'static str {
    FRICTION
        .iter()
        .find(|(m, _)| *m == f)
        .map_or("?", |(_, n)| n)
}

/// The standard table: every size x friction model x {paper, default} dt.
pub fn standard_cases(nodes: &[usize]) -> Vec<Case> {
    let mut cases = Vec::new();
    for &n in nodes {
        for (friction, _) in FRICTION {
            for step in [Step::Paper, Step::Default] {
                cases.push(Case {
                    friction,
                    nodes: n,
                    step,
                });
            }
        }
    }
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: Work = Work {
        node_steps_per_rep: 2e5,
        reps: 1,
    };

    #[test]
    fn a_small_case_measures_positive_numbers() {
        let case = Case {
            friction: FrictionModel::Dahl,
            nodes: 1000,
            step: Step::Paper,
        };
        let m = measure(&case, TINY, Simd::detect()).unwrap();
        assert!((m.nodes as i64 - 1000).abs() <= 1, "{} nodes", m.nodes);
        assert_eq!(m.dt_s, PAPER_DT);
        assert!(!m.paper_dt_unstable);
        assert!(m.ns_per_node_step > 0.0 && m.realtime_factor > 0.0);
    }

    #[test]
    fn copies_side_by_side_run_the_same_work() {
        let case = Case {
            friction: FrictionModel::Elastoplastic,
            nodes: 500,
            step: Step::Default,
        };
        let all = Simd::available();
        let m = measure_side_by_side(&case, TINY, &all).unwrap();
        assert_eq!(m.len(), all.len());
        for (x, simd) in m.iter().zip(&all) {
            assert_eq!(x.simd, *simd);
            assert_eq!(
                (x.steps, x.nodes, x.dt_s),
                (m[0].steps, m[0].nodes, m[0].dt_s)
            );
            assert!(x.ns_per_node_step > 0.0);
        }
        assert!(measure_side_by_side(&case, TINY, &[]).is_err());
    }

    #[test]
    fn the_paper_dt_falls_back_where_the_grid_makes_it_unstable() {
        // 50k nodes on 4200 m: dx ~ 0.08 m, far below c * 5e-5 s.
        let (m, unstable) = build(&Case {
            friction: FrictionModel::Coulomb,
            nodes: 50_000,
            step: Step::Paper,
        })
        .unwrap();
        assert!(unstable);
        assert!(m.dt() < PAPER_DT && m.dt() <= m.stability_limit());
    }

    #[test]
    fn the_standard_table_covers_every_model_and_step() {
        let cases = standard_cases(&NODES);
        assert_eq!(cases.len(), NODES.len() * FRICTION.len() * 2);
        assert_eq!(friction_name(FrictionModel::Lugre), "lugre");
    }
}
