//! Tune files (TOML, version 1): reading with the sweep files' error style (file, line, key,
//! reason) and the resolved form written next to the results.
//!
//! The format is documented in `docs/tune.md`; in short:
//!
//! ```toml
//! version = 1
//! name = "cbf-cos"                     # default: the file name without extension
//! scenario = "builtin:narrow-passage"  # or a scenario file, relative to this file
//! budget = 60                          # evaluations per optimizer
//! seed = 0                             # optimizer seed (CMA-ES and random search)
//! baseline = "random"                  # random (same budget, same seeds) | none
//!
//! [fixed]                              # settings of every run, as in sweep files
//! method = "cbf-cos"
//! jitter = 0.1
//!
//! [search]                             # searched settings with their bounds
//! c = { min = 0.0, max = 3.0 }         # scale = "linear" (default) | "log"
//! kappa = { min = 1.0, max = 40.0, scale = "log" }
//!
//! [objective]
//! kind = "success"                     # success | time | weighted
//!
//! [training]                           # layouts of every evaluation (common random numbers)
//! layouts = 50
//! first_seed = 0
//! ```

use crate::objective::{Criterion, Objective, ObjectiveKind};
use phaseswarm_runs::sweep::file::{Kind, ScenarioRef, Setting, SweepError};
use phaseswarm_scenario::reader::{Document, Reader, Value};
use phaseswarm_scenario::{toml_float, toml_string};
use std::fmt::Write as _;
use std::path::Path;

/// The only tune-file version this build reads.
pub const TUNE_VERSION: u64 = 1;

/// Most evaluations one optimizer may spend.
pub const MAX_BUDGET: u64 = 100_000;

/// Most layouts one evaluation may use.
pub const MAX_LAYOUTS: u64 = 1_000_000;

const TOP_KEYS: &[&str] = &[
    "version",
    "name",
    "description",
    "scenario",
    "budget",
    "seed",
    "baseline",
    "fixed",
    "search",
    "objective",
    "training",
    "reevaluate",
    "held_out",
    "cma",
];

/// How a searched setting is mapped onto the optimizer's unit interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Evenly: `x = min + u (max − min)`.
    Linear,
    /// Evenly in the logarithm: `x = min (max/min)^u` (needs `min > 0`).
    Log,
}

impl Scale {
    /// The name in tune files.
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// A searched setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchParam {
    /// Setting name (a model parameter or a numeric sweep setting).
    pub name: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Scale.
    pub scale: Scale,
    /// Line of its key in the tune file (for errors found later).
    pub line: Option<usize>,
}

/// A contiguous block of seeds: `first, first + 1, …, first + count − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seeds {
    /// First seed.
    pub first: u64,
    /// How many.
    pub count: u64,
}

impl Seeds {
    /// Whether two blocks share a seed.
    pub fn overlaps(&self, o: &Seeds) -> bool {
        let (a0, a1) = (
            u128::from(self.first),
            u128::from(self.first) + u128::from(self.count),
        );
        let (b0, b1) = (
            u128::from(o.first),
            u128::from(o.first) + u128::from(o.count),
        );
        a0 < b1 && b0 < a1
    }

    /// The last seed.
    pub fn last(&self) -> u128 {
        u128::from(self.first) + u128::from(self.count) - 1
    }
}

/// Which baseline runs next to CMA-ES.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    /// Uniform random search in the (scaled) box with the same budget and the same seeds.
    Random,
    /// No baseline.
    None,
}

/// A parsed, checked tune file.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneFile {
    /// Where it was read from (for messages).
    pub origin: String,
    /// Name.
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// Base scenario.
    pub scenario: ScenarioRef,
    /// Evaluations per optimizer.
    pub budget: u64,
    /// Optimizer seed.
    pub seed: u64,
    /// Baseline optimizer.
    pub baseline: Baseline,
    /// Settings of every run.
    pub fixed: Vec<Setting>,
    /// Searched settings, in file order.
    pub search: Vec<SearchParam>,
    /// What is optimized.
    pub objective: Objective,
    /// Layouts of every evaluation.
    pub training: Seeds,
    /// How many of the best candidates are re-evaluated (0: none).
    pub reevaluate_best: u64,
    /// Their layouts.
    pub reevaluate: Seeds,
    /// Layouts of the held-out comparison.
    pub held_out: Seeds,
    /// CMA-ES population (`None`: the default 4 + ⌊3 ln d⌋).
    pub population: Option<u64>,
    /// CMA-ES initial step size on the unit box.
    pub sigma: f64,
}

impl TuneFile {
    /// CMA-ES population.
    pub fn population(&self) -> usize {
        match self.population {
            Some(p) => p as usize,
            None => 4 + (3.0 * (self.search.len() as f64).ln()).floor() as usize,
        }
    }

    /// The resolved tune file: every default explicit, the scenario as `scenario`; the budget
    /// is left out (a tune may be extended with a larger `--budget` into the same directory).
    pub fn resolved_text(&self, scenario: &str) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "# The resolved tune file (phaseswarm {}): every default explicit. The budget is not part\n\
             # of it: running again with a larger --budget extends the search.",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(o, "version = {TUNE_VERSION}");
        let _ = writeln!(o, "name = {}", toml_string(&self.name));
        if let Some(d) = &self.description {
            let _ = writeln!(o, "description = {}", toml_string(d));
        }
        let _ = writeln!(o, "scenario = {}", toml_string(scenario));
        let _ = writeln!(o, "seed = {}", self.seed);
        let _ = writeln!(
            o,
            "baseline = \"{}\"",
            match self.baseline {
                Baseline::Random => "random",
                Baseline::None => "none",
            }
        );
        let _ = writeln!(o, "\n[fixed]");
        for s in &self.fixed {
            let _ = writeln!(o, "{} = {}", s.name, s.value.toml());
        }
        let _ = writeln!(o, "\n[search]");
        for p in &self.search {
            let _ = writeln!(
                o,
                "{} = {{ min = {}, max = {}, scale = \"{}\" }}",
                p.name,
                toml_float(p.min),
                toml_float(p.max),
                p.scale.name()
            );
        }
        let _ = writeln!(o, "\n[objective]");
        let _ = writeln!(o, "kind = \"{}\"", self.objective.kind.name());
        let _ = writeln!(o, "success = \"{}\"", self.objective.criterion.name());
        if let ObjectiveKind::Weighted {
            w_success,
            w_time,
            w_distance,
        } = self.objective.kind
        {
            let _ = writeln!(o, "w_success = {}", toml_float(w_success));
            let _ = writeln!(o, "w_time = {}", toml_float(w_time));
            let _ = writeln!(o, "w_distance = {}", toml_float(w_distance));
        }
        for (t, s) in [("training", self.training), ("held_out", self.held_out)] {
            let _ = writeln!(
                o,
                "\n[{t}]\nlayouts = {}\nfirst_seed = {}",
                s.count, s.first
            );
        }
        let _ = writeln!(
            o,
            "\n[reevaluate]\nbest = {}\nlayouts = {}\nfirst_seed = {}",
            self.reevaluate_best, self.reevaluate.count, self.reevaluate.first
        );
        let _ = writeln!(o, "\n[cma]");
        let _ = writeln!(o, "population = {}", self.population());
        let _ = writeln!(o, "sigma = {}", toml_float(self.sigma));
        o
    }
}

/// The settings a tune file may search: the numeric ones (model parameters and the numeric
/// sweep settings, e.g. `cruise_speed`).
fn searchable(name: &str) -> bool {
    name != "gap" && phaseswarm_runs::sweep::file::kind_of(name) == Some(Kind::Number)
}

/// A sub-table's entries, rejecting keys not in `allowed`.
fn sub_table<'t, 'i>(
    r: &Reader<'_>,
    key: &str,
    v: &'t Value<'i>,
    allowed: &[&str],
) -> Result<Vec<(String, &'t Value<'i>)>, SweepError> {
    let mut out = Vec::new();
    for (k, item) in r.table(key, v)? {
        let name = k.get_ref().as_ref();
        if !allowed.contains(&name) {
            return Err(r.err(
                &format!("{key}.{name}"),
                &k.span(),
                format!(
                    "unknown key `{name}` in [{key}] (allowed: {})",
                    allowed.join(", ")
                ),
            ));
        }
        out.push((name.to_string(), item));
    }
    Ok(out)
}

fn layouts(r: &Reader<'_>, key: &str, v: &Value<'_>) -> Result<u64, SweepError> {
    let n = r.count(key, v)?;
    if n > MAX_LAYOUTS {
        return Err(r.err(
            key,
            &v.span(),
            format!("must be at most {MAX_LAYOUTS}, got {n}"),
        ));
    }
    Ok(n)
}

fn seeds(
    r: &Reader<'_>,
    key: &str,
    v: Option<&Value<'_>>,
    default: Seeds,
    extra: &[&str],
) -> Result<(Seeds, Vec<(String, u64)>), SweepError> {
    let mut s = default;
    let mut more = Vec::new();
    let Some(v) = v else {
        return Ok((s, more));
    };
    let mut allowed = vec!["layouts", "first_seed"];
    allowed.extend_from_slice(extra);
    for (name, item) in sub_table(r, key, v, &allowed)? {
        let sub = format!("{key}.{name}");
        match name.as_str() {
            "layouts" => s.count = layouts(r, &sub, item)?,
            "first_seed" => s.first = r.unsigned(&sub, item)?,
            _ => more.push((name, r.unsigned(&sub, item)?)),
        }
    }
    if s.last() > u128::from(u64::MAX) {
        return Err(r.err(
            key,
            &v.span(),
            format!("the seeds {} + {} run past {}", s.first, s.count, u64::MAX),
        ));
    }
    Ok((s, more))
}

/// The `[search]` table: the settings to search, each numeric, not fixed, with a range.
fn read_search(
    r: &Reader<'_>,
    search_table: &Value<'_>,
    fixed: &[Setting],
) -> Result<Vec<SearchParam>, SweepError> {
    let mut search = Vec::new();
    for (k, v) in r.table("search", search_table)? {
        let name = k.get_ref().to_string();
        let key = format!("search.{name}");
        r.setting_kind("search", &name, &k.span())?;
        if !searchable(&name) {
            return Err(r.err(
                &key,
                &k.span(),
                if name == "gap" {
                    "`gap` changes the scene's geometry; sweep it (phaseswarm sweep) rather than tune it".to_string()
                } else {
                    format!("`{name}` is not a number; only numeric settings can be searched")
                },
            ));
        }
        if fixed.iter().any(|s| s.name == name) {
            return Err(r.err(
                &key,
                &k.span(),
                format!("`{name}` is both fixed ([fixed]) and searched ([search]); keep one"),
            ));
        }
        let (mut min, mut max, mut scale) = (None, None, Scale::Linear);
        for (sub, item) in sub_table(r, &key, v, &["min", "max", "scale"])? {
            let sk = format!("{key}.{sub}");
            match sub.as_str() {
                "min" => min = Some(r.finite_number(&sk, item)?),
                "max" => max = Some(r.finite_number(&sk, item)?),
                _ => {
                    scale = r.choice(
                        &sk,
                        item,
                        "value",
                        &[("linear", Scale::Linear), ("log", Scale::Log)],
                    )?
                }
            }
        }
        let (Some(min), Some(max)) = (min, max) else {
            return Err(r.err(
                &key,
                &v.span(),
                "a searched setting needs `min` and `max`, e.g. { min = 0.0, max = 3.0 }",
            ));
        };
        if min >= max {
            return Err(r.err(
                &key,
                &v.span(),
                format!("min = {min} must be smaller than max = {max}"),
            ));
        }
        if scale == Scale::Log && min <= 0.0 {
            return Err(r.err(
                &key,
                &v.span(),
                format!("scale = \"log\" needs min > 0, got {min}"),
            ));
        }
        if phaseswarm_core::ModelParams::info(&name).is_some() {
            for (end, x) in [("min", min), ("max", max)] {
                if let Err(e) = phaseswarm_core::ModelParams::default().set(&name, x) {
                    return Err(r.err(&format!("{key}.{end}"), &v.span(), e.to_string()));
                }
            }
        }
        search.push(SearchParam {
            name,
            min,
            max,
            scale,
            line: Some(r.lines.line(&k.span())),
        });
    }
    if search.is_empty() {
        return Err(r.err(
            "search",
            &search_table.span(),
            "needs at least one setting to search",
        ));
    }
    Ok(search)
}

/// The `[objective]` table (default: the success rate, success = reached the target).
fn read_objective(r: &Reader<'_>, t: Option<&Value<'_>>) -> Result<Objective, SweepError> {
    let mut objective = Objective {
        kind: ObjectiveKind::Success,
        criterion: Criterion::Reached,
    };
    if let Some(t) = t {
        let items = sub_table(
            r,
            "objective",
            t,
            &["kind", "success", "w_success", "w_time", "w_distance"],
        )?;
        let (mut ws, mut wt, mut wd) = (None, None, None);
        let mut kind_name = None;
        for (sub, item) in &items {
            let sk = format!("objective.{sub}");
            match sub.as_str() {
                "kind" => {
                    kind_name = Some(r.choice(
                        &sk,
                        item,
                        "value",
                        &[("success", 0u8), ("time", 1), ("weighted", 2)],
                    )?)
                }
                "success" => {
                    let options: Vec<(&str, Criterion)> =
                        Criterion::ALL.iter().map(|c| (c.name(), *c)).collect();
                    objective.criterion = r.choice(&sk, item, "value", &options)?;
                }
                "w_success" => ws = Some((r.finite_number(&sk, item)?, item.span())),
                "w_time" => wt = Some((r.finite_number(&sk, item)?, item.span())),
                _ => wd = Some((r.finite_number(&sk, item)?, item.span())),
            }
        }
        objective.kind = match kind_name.unwrap_or(0) {
            0 | 1 => {
                if let Some((_, span)) = ws.as_ref().or(wt.as_ref()).or(wd.as_ref()) {
                    return Err(r.err(
                        "objective",
                        span,
                        "weights (w_success, w_time, w_distance) belong to kind = \"weighted\"",
                    ));
                }
                if kind_name == Some(1) {
                    ObjectiveKind::Time
                } else {
                    ObjectiveKind::Success
                }
            }
            _ => {
                let w_success = ws.map_or(1.0, |w| w.0);
                let w_time = wt.map_or(0.0, |w| w.0);
                let w_distance = wd.map_or(0.0, |w| w.0);
                if w_success == 0.0 && w_time == 0.0 && w_distance == 0.0 {
                    return Err(r.err(
                        "objective",
                        &t.span(),
                        "kind = \"weighted\" needs a non-zero weight",
                    ));
                }
                ObjectiveKind::Weighted {
                    w_success,
                    w_time,
                    w_distance,
                }
            }
        };
    }
    Ok(objective)
}

/// The `[cma]` table: CMA-ES population (default: the `cmaes` crate's) and initial step.
fn read_cma(r: &Reader<'_>, t: Option<&Value<'_>>) -> Result<(Option<u64>, f64), SweepError> {
    let mut population = None;
    let mut sigma = 0.3;
    if let Some(t) = t {
        for (sub, item) in sub_table(r, "cma", t, &["population", "sigma"])? {
            let sk = format!("cma.{sub}");
            if sub == "population" {
                let p = r.count(&sk, item)?;
                if !(2..=10_000).contains(&p) {
                    return Err(r.err(
                        &sk,
                        &item.span(),
                        format!("must be from 2 to 10000, got {p}"),
                    ));
                }
                population = Some(p);
            } else {
                let s = r.finite_number(&sk, item)?;
                if !(s > 0.0 && s <= 1.0) {
                    return Err(r.err(
                        &sk,
                        &item.span(),
                        format!("the initial step on the unit box must be in (0, 1], got {s}"),
                    ));
                }
                sigma = s;
            }
        }
    }
    Ok((population, sigma))
}

/// Parse a tune file's text. `origin` names it in errors (and its file stem is the default
/// name); a relative `scenario` path is resolved against `base_dir`.
pub fn parse(text: &str, origin: &str, base_dir: &Path) -> Result<TuneFile, SweepError> {
    let doc = Document::parse(text, origin, TOP_KEYS)?;
    let r = &doc.reader;
    let get = |name: &str| doc.get(name);
    let top_err = |key: &str, reason: &str| r.top_err(key, reason);
    doc.version("tune", TUNE_VERSION)?;
    let name = doc.name("tune")?;
    let description = doc.optional_string("description")?;
    let scenario = match get("scenario") {
        None => ScenarioRef::Builtin,
        Some(v) => r.scenario_ref("scenario", v, base_dir)?,
    };
    let budget = match get("budget") {
        None => 60,
        Some(v) => {
            let b = r.count("budget", v)?;
            if b > MAX_BUDGET {
                return Err(r.err(
                    "budget",
                    &v.span(),
                    format!("must be at most {MAX_BUDGET}, got {b}"),
                ));
            }
            b
        }
    };
    let seed = doc.unsigned_or("seed", 0)?;
    let baseline = get("baseline")
        .map(|v| {
            r.choice(
                "baseline",
                v,
                "value",
                &[("random", Baseline::Random), ("none", Baseline::None)],
            )
        })
        .transpose()?
        .unwrap_or(Baseline::Random);

    let fixed: Vec<Setting> = match get("fixed") {
        Some(t) => r
            .fixed(
                t,
                "`replicates` is not a tune setting: the layouts are [training] layouts = N",
            )?
            .into_iter()
            .map(|(s, _)| s)
            .collect(),
        None => Vec::new(),
    };

    let Some(search_table) = get("search") else {
        return Err(top_err(
            "search",
            "missing required table: at least one setting to search, e.g. `[search]` `c = { min = 0.0, max = 3.0 }`",
        ));
    };
    let search = read_search(r, search_table, &fixed)?;

    let objective = read_objective(r, get("objective"))?;

    let (training, _) = seeds(
        r,
        "training",
        get("training"),
        Seeds {
            first: 0,
            count: 50,
        },
        &[],
    )?;
    let (reevaluate, best) = seeds(
        r,
        "reevaluate",
        get("reevaluate"),
        Seeds {
            first: 500,
            count: 100,
        },
        &["best"],
    )?;
    let reevaluate_best = best.first().map_or(3, |b| b.1);
    let (held_out, _) = seeds(
        r,
        "held_out",
        get("held_out"),
        Seeds {
            first: 1000,
            count: 200,
        },
        &[],
    )?;
    let blocks = [
        ("training", training),
        ("reevaluate", reevaluate),
        ("held_out", held_out),
    ];
    for (i, (a, sa)) in blocks.iter().enumerate() {
        for (b, sb) in &blocks[i + 1..] {
            if *a == "reevaluate" && reevaluate_best == 0 {
                continue;
            }
            if sa.overlaps(sb) {
                let span = get(b).map(|v| v.span()).unwrap_or(0..0);
                return Err(r.err(
                    b,
                    &span,
                    format!(
                        "its seeds {}..={} overlap the [{a}] seeds {}..={}; held-out and re-evaluation seeds must never be used in training",
                        sb.first,
                        sb.last(),
                        sa.first,
                        sa.last()
                    ),
                ));
            }
        }
    }

    let (population, sigma) = read_cma(r, get("cma"))?;
    Ok(TuneFile {
        origin: origin.to_string(),
        name,
        description,
        scenario,
        budget,
        seed,
        baseline,
        fixed,
        search,
        objective,
        training,
        reevaluate_best,
        reevaluate,
        held_out,
        population,
        sigma,
    })
}

/// Read and parse the tune file at `path`.
pub fn load(path: &Path) -> Result<TuneFile, SweepError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SweepError {
        origin: origin.clone(),
        line: None,
        key: None,
        reason: format!("cannot read the tune file: {e}"),
    })?;
    parse(&text, &origin, path.parent().unwrap_or(Path::new(".")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<TuneFile, SweepError> {
        parse(text, "t.toml", Path::new("."))
    }

    const MIN: &str = "version = 1\n[search]\nc = { min = 0.0, max = 3.0 }\n";

    #[test]
    fn defaults_and_resolved_text_read_back() {
        let t = p(MIN).unwrap();
        assert_eq!(
            (t.budget, t.training.count, t.held_out.first),
            (60, 50, 1000)
        );
        assert_eq!(t.population(), 4);
        let t = p("version = 1\nname = \"x\"\nseed = 3\n[fixed]\nmethod = \"cbf\"\njitter = 0.1\n[search]\nc = { min = 0.0, max = 3.0 }\nkappa = { min = 1, max = 40, scale = \"log\" }\n[objective]\nkind = \"weighted\"\nw_time = 0.5\n[training]\nlayouts = 7\n[reevaluate]\nbest = 2\n[cma]\nsigma = 0.2\n")
            .unwrap();
        let text = t.resolved_text(phaseswarm_runs::sweep::file::BUILTIN);
        let back = p(&text).unwrap();
        assert_eq!(
            back.resolved_text(phaseswarm_runs::sweep::file::BUILTIN),
            text
        );
        let key = |f: &TuneFile| {
            f.search
                .iter()
                .map(|s| (s.name.clone(), s.min, s.max, s.scale))
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&back), key(&t));
        assert_eq!(back.objective, t.objective);
        assert_eq!(back.reevaluate_best, 2);
    }

    #[test]
    fn errors_name_line_key_and_reason() {
        let e = p("version = 1\n[search]\nc = { min = 3.0, max = 1.0 }\n").unwrap_err();
        assert_eq!((e.line, e.key.as_deref()), (Some(3), Some("search.c")));
        let e = p("version = 1\n[search]\nbogus = { min = 0, max = 1 }\n").unwrap_err();
        assert!(e.reason.contains("unknown setting `bogus`"), "{e}");
        let e = p("version = 1\n[search]\nmethod = { min = 0, max = 1 }\n").unwrap_err();
        assert!(e.reason.contains("not a number"), "{e}");
        let e =
            p("version = 1\n[search]\nc = { min = 0, max = 1, scale = \"log\" }\n").unwrap_err();
        assert!(e.reason.contains("min > 0"), "{e}");
        let e = p("version = 1\n[search]\ngamma = { min = -1, max = 1 }\n").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("search.gamma.min"));
        let e = p("version = 1\n").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("search"));
        let e = p(&format!("{MIN}[held_out]\nfirst_seed = 10\n")).unwrap_err();
        assert!(
            e.reason.contains("overlap the [training] seeds 0..=49"),
            "{e}"
        );
        let e = p(&format!("{MIN}[objective]\nkind = \"time\"\nw_time = 1\n")).unwrap_err();
        assert!(e.reason.contains("weighted"), "{e}");
        let e = p(&format!("{MIN}[objective]\nkind = \"fast\"\n")).unwrap_err();
        assert!(e.reason.contains("unknown value \"fast\""), "{e}");
        let e = p(&format!("{MIN}[training]\nlayout = 3\n")).unwrap_err();
        assert_eq!(e.line, Some(5));
        let e = p("version = 2\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.toml:1: version: this build reads tune files of version 1, not 2"
        );
    }
}
