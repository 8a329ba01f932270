//! The tune loop: every evaluation is a one-configuration sweep ([`Plan`]) run by the sweep
//! engine into its own directory, so a tune resumes run by run (and could be sharded) like a
//! sweep; the optimizers are replayed from the evaluations found done.
//!
//! Directory layout under the output directory:
//!
//! | directory | runs |
//! |---|---|
//! | `evals/cma-es-NNNN/`, `evals/random-NNNN/` | candidate NNNN on the training layouts |
//! | `reevaluate/OPT-NNNN/` | the best candidates again, on the re-evaluation layouts |
//! | `held-out/base/`, `held-out/OPT-NNNN/` | the base parameters and each optimizer's choice on the held-out layouts |

use crate::file::{Baseline, Seeds, TuneFile};
use crate::objective::{RunScale, Value};
use crate::search::{self, CmaSettings, Space};
use phaseswarm_runs::sweep::exec::{self, Shard};
use phaseswarm_runs::sweep::file::{Mode, Scalar, Seeding, Setting, SweepError, SweepFile};
use phaseswarm_runs::sweep::plan::Plan;
use phaseswarm_runs::{Context, Result, bad};
use phaseswarm_scenario::ScenarioSpec;
use std::fs;
use std::path::{Path, PathBuf};

/// The marker file of a tune directory: the resolved tune file.
pub const RESOLVED: &str = "tune.resolved.toml";

/// Runs a plan into a directory (the caller supplies one, e.g. with a progress display:
/// [`SweepRunner`] runs it with the sweep engine).
pub trait Runner {
    /// Run the runs of `plan` that `dir` does not hold yet; return how many were run now.
    fn run(&self, plan: &Plan, dir: &Path, label: &str) -> Result<u64>;
}

/// A [`Runner`] that runs each evaluation with the sweep engine (parallel runs, `runs.csv`
/// appended and flushed run by run), reporting to the progress display `progress` makes for
/// the evaluation's label.
pub struct SweepRunner<F> {
    /// Runs in parallel.
    pub jobs: usize,
    /// The progress display of one evaluation, from its label.
    pub progress: F,
}

impl<F, P> Runner for SweepRunner<F>
where
    F: Fn(&str) -> P,
    P: phaseswarm_runs::Progress,
{
    fn run(&self, plan: &Plan, dir: &Path, label: &str) -> Result<u64> {
        Ok(exec::execute(plan, dir, Shard::ALL, self.jobs, &(self.progress)(label))?.ran)
    }
}

/// An optimizer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Optimizer {
    /// CMA-ES.
    Cma,
    /// Uniform random search.
    Random,
}

impl Optimizer {
    /// The name in file names and tables.
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Cma => "cma-es",
            Optimizer::Random => "random",
        }
    }
}

/// Which layouts an evaluation ran on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The training layouts.
    Training,
    /// The re-evaluation layouts.
    Reevaluate,
    /// The held-out layouts.
    HeldOut,
}

impl Phase {
    /// The name in `tune.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Training => "training",
            Phase::Reevaluate => "reevaluate",
            Phase::HeldOut => "held-out",
        }
    }
}

/// One evaluation: a parameter set on a block of layouts.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Which optimizer proposed it (`None`: the base parameters).
    pub optimizer: Option<Optimizer>,
    /// Candidate index within its optimizer.
    pub index: u64,
    /// Which layouts.
    pub phase: Phase,
    /// The layouts' seeds.
    pub seeds: Seeds,
    /// The searched settings' values.
    pub values: Vec<f64>,
    /// The objective.
    pub value: Value,
    /// Its directory, relative to the output directory.
    pub dir: String,
}

impl Evaluation {
    /// `cma-es #12`, `random #3`, `base`.
    pub fn label(&self) -> String {
        match self.optimizer {
            Some(o) => format!("{} #{}", o.name(), self.index),
            None => "base".into(),
        }
    }
}

/// Everything a tune produced.
#[derive(Debug, Clone)]
pub struct TuneResult {
    /// Training evaluations of CMA-ES, in order.
    pub cma: Vec<Evaluation>,
    /// Training evaluations of random search, in order (empty without a baseline).
    pub random: Vec<Evaluation>,
    /// Re-evaluations (the best candidates of each optimizer).
    pub reevaluated: Vec<Evaluation>,
    /// Held-out evaluations: base first, then CMA-ES's choice, then random search's.
    pub held_out: Vec<Evaluation>,
    /// The base parameters' values of the searched settings.
    pub base_values: Vec<f64>,
    /// CMA-ES's choice (an entry of `cma`).
    pub chosen: usize,
    /// Random search's choice (an entry of `random`).
    pub random_chosen: Option<usize>,
    /// The chosen configuration's scenario (before jitter).
    pub chosen_spec: ScenarioSpec,
    /// Runs in all, and runs run now.
    pub runs: (u64, u64),
}

/// The value of setting `name` in a configuration's scenario.
pub fn setting_value(spec: &ScenarioSpec, name: &str) -> Option<f64> {
    match name {
        "cruise_speed" => Some(spec.base.cruise_speed),
        "duration" => Some(spec.base.duration),
        "jitter" => Some(spec.jitter),
        _ => spec.base.params.get(name),
    }
}

/// A prepared tune: the file, its search space and the base configuration.
pub struct Tune {
    /// The tune file.
    pub file: TuneFile,
    /// The search space.
    pub space: Space,
    /// The base configuration's scenario.
    pub base: ScenarioSpec,
    /// The text of [`RESOLVED`].
    pub resolved: String,
    scale: RunScale,
}

impl Tune {
    /// Check everything that can be checked before running: the base scenario, the fixed
    /// settings, each bound of each searched setting (with the others at their base values).
    pub fn new(file: TuneFile) -> Result<Tune, SweepError> {
        let space = Space {
            params: file.search.clone(),
        };
        let plan = plan_for(&file, None, file.training, "base")?;
        let base = plan.configs[0].spec.clone().map_err(|reason| SweepError {
            origin: file.origin.clone(),
            line: None,
            key: Some("fixed".into()),
            reason: format!("the base configuration is rejected: {reason}"),
        })?;
        for p in &file.search {
            for (end, x) in [("min", p.min), ("max", p.max)] {
                let mut f = file.clone();
                f.fixed.push(Setting {
                    name: p.name.clone(),
                    value: Scalar::Number(x),
                });
                let plan = plan_for(&f, None, f.training, "bound")?;
                if let Err(reason) = &plan.configs[0].spec {
                    return Err(SweepError {
                        origin: file.origin.clone(),
                        line: p.line,
                        key: Some(format!("search.{}.{end}", p.name)),
                        reason: format!(
                            "{} = {x} (the others at their base values) is rejected: {reason}",
                            p.name
                        ),
                    });
                }
            }
        }
        let scenario_value = match &file.scenario {
            phaseswarm_runs::sweep::file::ScenarioRef::Builtin => {
                phaseswarm_runs::sweep::file::BUILTIN.to_string()
            }
            phaseswarm_runs::sweep::file::ScenarioRef::File { path, .. } => {
                path.display().to_string()
            }
        };
        let scale = RunScale {
            duration: base.base.duration,
            r_s: base.base.params.safety_distance,
            r_so: base.base.params.obstacle_safety_distance,
            r_v: base.base.params.visible_range,
        };
        Ok(Tune {
            resolved: file.resolved_text(&scenario_value),
            file,
            space,
            base,
            scale,
        })
    }

    /// Read the tune file `path` ([`crate::file::load`]) and check it ([`Tune::new`]), each
    /// error as the message a user reads.
    pub fn load(path: &Path) -> Result<Tune> {
        let f = crate::file::load(path).map_err(|e| bad(e.to_string()))?;
        Tune::new(f).map_err(|e| bad(e.to_string()))
    }

    /// The base values of the searched settings.
    pub fn base_values(&self) -> Vec<f64> {
        self.file
            .search
            .iter()
            .map(|p| setting_value(&self.base, &p.name).unwrap_or(p.min))
            .collect()
    }
}

/// The sweep of one evaluation: the tune's fixed settings plus `values` of the searched ones,
/// one configuration, the layouts of `seeds` (seed = first + replicate).
pub fn plan_for(
    tune: &TuneFile,
    values: Option<&[f64]>,
    seeds: Seeds,
    name: &str,
) -> Result<Plan, SweepError> {
    let mut fixed = tune.fixed.clone();
    if let Some(v) = values {
        for (p, &x) in tune.search.iter().zip(v) {
            fixed.push(Setting {
                name: p.name.clone(),
                value: Scalar::Number(x),
            });
        }
    }
    Plan::new(SweepFile {
        origin: tune.origin.clone(),
        name: format!("{}/{name}", tune.name),
        description: None,
        scenario: tune.scenario.clone(),
        mode: Mode::Grid,
        replicates: seeds.count,
        seed: seeds.first,
        seeding: Seeding::PerReplicate,
        // Every evaluation runs its whole duration: the objectives read the measures of the
        // whole run (its safety over the duration), as before runs could end early.
        stop_when_decided: false,
        fixed,
        axes: Vec::new(),
        exclude: Vec::new(),
    })
}

/// Check that `dir` holds this tune (or nothing), and mark it as this tune's.
fn prepare(dir: &Path, tune: &Tune) -> Result<()> {
    let marker = dir.join(RESOLVED);
    if marker.exists() {
        let have = fs::read_to_string(&marker)
            .with_context(|| format!("cannot read {}", marker.display()))?;
        if have != tune.resolved {
            return Err(bad(format!(
                "{} holds the results of a different tune ({RESOLVED} differs); use another --out, or remove the directory to start over",
                dir.display()
            )));
        }
        return Ok(());
    }
    if !phaseswarm_runs::outdir::is_free(dir)? {
        return Err(bad(format!(
            "{} exists and is not a tune's output directory (no {RESOLVED}); choose another --out",
            dir.display()
        )));
    }
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    phaseswarm_runs::atomic::write_atomic(&marker, tune.resolved.as_bytes())
}

/// Whether `dir` holds every run of `plan` already.
fn complete(plan: &Plan, dir: &Path) -> bool {
    let same = fs::read_to_string(dir.join(exec::RESOLVED)).is_ok_and(|t| t == plan.resolved);
    same && exec::read_runs(&dir.join(exec::RUNS), plan, Shard::ALL)
        .is_ok_and(|e| !e.partial_tail && e.rows.len() as u64 == plan.total)
}

struct Ctx<'a> {
    tune: &'a Tune,
    out: &'a Path,
    runner: &'a dyn Runner,
    runs: u64,
    ran: u64,
}

impl Ctx<'_> {
    fn evaluate(
        &mut self,
        optimizer: Option<Optimizer>,
        index: u64,
        phase: Phase,
        values: Vec<f64>,
    ) -> Result<Evaluation> {
        let f = &self.tune.file;
        let seeds = match phase {
            Phase::Training => f.training,
            Phase::Reevaluate => f.reevaluate,
            Phase::HeldOut => f.held_out,
        };
        let stem = match optimizer {
            Some(o) => format!("{}-{index:04}", o.name()),
            None => "base".into(),
        };
        let sub = match phase {
            Phase::Training => "evals",
            Phase::Reevaluate => "reevaluate",
            Phase::HeldOut => "held-out",
        };
        let rel = format!("{sub}/{stem}");
        let given = optimizer.map(|_| values.as_slice());
        let plan = plan_for(f, given, seeds, &rel).map_err(|e| bad(format!("{e}")))?;
        let dir = self.out.join(&rel);
        if !complete(&plan, &dir) {
            let label = format!("tune {}: {} {rel}", f.name, phase.name());
            self.ran += self.runner.run(&plan, &dir, &label)?;
        }
        self.runs += plan.total;
        let existing = exec::read_runs(&dir.join(exec::RUNS), &plan, Shard::ALL)?;
        // The safety distances of this configuration (a tune may search r_s or r_so).
        let (r_s, r_so) = plan.configs[0].spec.as_ref().map_or(
            (self.tune.scale.r_s, self.tune.scale.r_so),
            |s| {
                (
                    s.base.params.safety_distance,
                    s.base.params.obstacle_safety_distance,
                )
            },
        );
        let outcomes: Vec<_> = existing
            .rows
            .values()
            .map(|(_, r)| f.objective.outcome(r, r_s, r_so))
            .collect();
        if outcomes.len() as u64 != plan.total {
            return Err(bad(format!(
                "{}: {} of {} runs found after running",
                dir.display(),
                outcomes.len(),
                plan.total
            )));
        }
        Ok(Evaluation {
            optimizer,
            index,
            phase,
            seeds,
            values,
            value: f.objective.evaluate(&outcomes, self.tune.scale),
            dir: rel,
        })
    }

    /// The `best` candidates of `evals` by training value (earlier first at equal values),
    /// re-evaluated; returns the index (into `evals`) of the one chosen.
    fn choose(&mut self, evals: &[Evaluation], into: &mut Vec<Evaluation>) -> Result<usize> {
        let o = &self.tune.file.objective;
        let mut order: Vec<usize> = (0..evals.len()).collect();
        order.sort_by(|&a, &b| {
            let (x, y) = (evals[a].value.value, evals[b].value.value);
            let c = if o.maximize() {
                y.total_cmp(&x)
            } else {
                x.total_cmp(&y)
            };
            c.then(a.cmp(&b))
        });
        let best = self.tune.file.reevaluate_best as usize;
        if best == 0 {
            return Ok(order[0]);
        }
        // Distinct parameter sets only (clamping can propose one point twice).
        let mut picked: Vec<usize> = Vec::new();
        for &i in &order {
            if picked.len() == best {
                break;
            }
            if picked.iter().all(|&j| evals[j].values != evals[i].values) {
                picked.push(i);
            }
        }
        let mut chosen: Option<(usize, f64)> = None;
        for &i in &picked {
            let e = &evals[i];
            let r = self.evaluate(e.optimizer, e.index, Phase::Reevaluate, e.values.clone())?;
            let v = r.value.value;
            into.push(r);
            if chosen.is_none_or(|(_, b)| o.better(v, b)) {
                chosen = Some((i, v));
            }
        }
        Ok(chosen.map_or(order[0], |c| c.0))
    }
}

/// Run (or resume) the tune into `out` with `budget` evaluations per optimizer.
pub fn run_tune(tune: &Tune, out: &Path, budget: u64, runner: &dyn Runner) -> Result<TuneResult> {
    prepare(out, tune)?;
    let mut ctx = Ctx {
        tune,
        out,
        runner,
        runs: 0,
        ran: 0,
    };
    let f = &tune.file;
    let base_values = tune.base_values();
    let settings = CmaSettings {
        mean: tune.space.point(&base_values),
        sigma: f.sigma,
        population: f.population(),
        seed: f.seed,
    };
    let mut cma: Vec<Evaluation> = Vec::new();
    let mut losses = Vec::new();
    for k in 0..budget {
        let z = search::cma_candidate(&settings, &losses).map_err(bad)?;
        let e = ctx.evaluate(
            Some(Optimizer::Cma),
            k,
            Phase::Training,
            tune.space.values(&z),
        )?;
        losses.push(f.objective.loss(&e.value, tune.scale));
        cma.push(e);
    }
    let mut random = Vec::new();
    if f.baseline == Baseline::Random {
        for k in 0..budget {
            let z = search::random_candidate(tune.space.dim(), f.seed, k);
            random.push(ctx.evaluate(
                Some(Optimizer::Random),
                k,
                Phase::Training,
                tune.space.values(&z),
            )?);
        }
    }
    let mut reevaluated = Vec::new();
    let chosen = ctx.choose(&cma, &mut reevaluated)?;
    let random_chosen = if random.is_empty() {
        None
    } else {
        Some(ctx.choose(&random, &mut reevaluated)?)
    };
    let mut held_out = vec![ctx.evaluate(None, 0, Phase::HeldOut, base_values.clone())?];
    let c = &cma[chosen];
    held_out.push(ctx.evaluate(c.optimizer, c.index, Phase::HeldOut, c.values.clone())?);
    if let Some(r) = random_chosen {
        let c = &random[r];
        held_out.push(ctx.evaluate(c.optimizer, c.index, Phase::HeldOut, c.values.clone())?);
    }
    let chosen_spec = plan_for(f, Some(&cma[chosen].values), f.held_out, "chosen")
        .map_err(|e| bad(format!("{e}")))?
        .configs[0]
        .spec
        .clone()
        .map_err(|e| bad(format!("the chosen parameters are rejected: {e}")))?;
    Ok(TuneResult {
        cma,
        random,
        reevaluated,
        held_out,
        base_values,
        chosen,
        random_chosen,
        chosen_spec,
        runs: (ctx.runs, ctx.ran),
    })
}

/// The default output directory of a tune named `name`.
pub fn default_out(name: &str) -> PathBuf {
    PathBuf::from("out")
        .join("tune")
        .join(phaseswarm_runs::sweep::exec::safe_name(name))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_shipped_tune_file_is_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies/tune");
        let t = crate::file::load(&dir.join("cbf-cos.toml")).unwrap();
        let names: Vec<String> = t.search.iter().map(|s| s.name.clone()).collect();
        assert_eq!(names, ["c", "kappa", "k_p", "k_f", "gamma", "omega_l"]);
        assert_eq!(
            (t.budget, t.training.count, t.held_out.count),
            (60, 50, 200)
        );
        let tune = Tune::new(t).unwrap();
        // The search starts from Table 1.
        let table1: Vec<f64> = names
            .iter()
            .map(|n| phaseswarm_core::ModelParams::info(n).unwrap().default)
            .collect();
        assert_eq!(tune.base_values(), table1);
    }
}
