//! The figures of a sweep: success rate against each swept setting, and a heat map when two
//! settings span a grid.

use phaseswarm_runs::stats::Proportion;
use phaseswarm_runs::sweep::file::{Kind, Mode, SETTINGS, kind_of};
use phaseswarm_runs::sweep::plan::Plan;
use phaseswarm_runs::sweep::summary::ConfigStats;
use phaseswarm_runs::{Context, Result};
use phaseswarm_viz::sweep_plots::{
    HeatMap, Rate, RateChart, RateSeries, heatmap_figure, rate_figure,
};
use std::path::{Path, PathBuf};

/// Most series in one plot; beyond this the other settings are pooled.
const MAX_SERIES: usize = 8;
/// Most configurations in the by-configuration plot.
const MAX_CONFIGS: usize = 40;

fn rate(p: &Proportion) -> Option<Rate> {
    (p.n > 0).then(|| Rate {
        rate: p.rate(),
        lo: p.lo,
        hi: p.hi,
        n: p.n,
        violates: 0.0,
    })
}

/// A configuration's rate of `measure`, marked with its share of runs below r_s.
fn marked(measure: Measure, s: &ConfigStats) -> Option<Rate> {
    rate(measure.of(s)).map(|r| Rate {
        violates: s.below_rs.rate(),
        ..r
    })
}

/// How an axis is described on a plot: its name, meaning and unit.
pub fn axis_desc(name: &str) -> String {
    if let Some((_, _, what)) = SETTINGS.iter().find(|(n, _, _)| *n == name) {
        return format!("{name}: {what}");
    }
    match phaseswarm_core::ModelParams::info(name) {
        Some(p) => {
            let meaning = p.meaning.trim_end_matches('.');
            let mut chars = meaning.chars();
            let meaning = match chars.next() {
                Some(c) => c.to_lowercase().chain(chars).collect::<String>(),
                None => String::new(),
            };
            format!("{name} ({}): {meaning}", p.unit)
        }
        None => name.to_string(),
    }
}

fn runs_note(stats: &[&ConfigStats], heat: bool) -> String {
    let ns: Vec<usize> = stats.iter().map(|s| s.success.n).collect();
    runs_note_of(&ns, heat)
}

/// [`runs_note`] from the run counts of the points as drawn (a pooled point holds the runs of
/// every configuration pooled into it).
fn runs_note_of(ns: &[usize], heat: bool) -> String {
    let (lo, hi) = (
        ns.iter().copied().min().unwrap_or(0),
        ns.iter().copied().max().unwrap_or(0),
    );
    let n = if lo == hi {
        format!("{lo} run{} per point", if lo == 1 { "" } else { "s" })
    } else {
        format!("{lo} to {hi} runs per point")
    };
    if heat {
        let n = n.replace("per point", "per cell");
        format!("share of runs whose swarm centre reaches the target, [95% Wilson interval]; {n}")
    } else {
        format!(
            "points: share of runs whose swarm centre reaches the target; bars: 95% Wilson interval; hatched: runs below r_s; {n}"
        )
    }
}

/// Which rate a set of figures shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Measure {
    /// The centre reaches the target (`success`, files `success_*`).
    Success,
    /// Arrive and stay (`arrived_and_stayed`, files `arrived_*`).
    Arrived,
}

impl Measure {
    fn of(self, s: &ConfigStats) -> &Proportion {
        match self {
            Measure::Success => &s.success,
            Measure::Arrived => &s.arrived,
        }
    }
    fn stem(self) -> &'static str {
        match self {
            Measure::Success => "success",
            Measure::Arrived => "arrived",
        }
    }
    fn words(self) -> &'static str {
        match self {
            Measure::Success => "success rate",
            Measure::Arrived => "arrive-and-stay rate",
        }
    }
    fn note(self, note: String) -> String {
        match self {
            Measure::Success => note,
            Measure::Arrived => note.replace(
                "whose swarm centre reaches the target",
                "that arrive and stay (centre still in the target `hold` s after arriving, swarm in one group)",
            ),
        }
    }
}

/// Write the sweep's figures into `dir` (created): success rate and arrive-and-stay rate;
/// returns the PNG paths.
pub fn write_plots(plan: &Plan, stats: &[ConfigStats], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = write_rate_plots(plan, stats, dir, Measure::Success)?;
    out.extend(write_rate_plots(plan, stats, dir, Measure::Arrived)?);
    Ok(out)
}

fn write_rate_plots(
    plan: &Plan,
    stats: &[ConfigStats],
    dir: &Path,
    measure: Measure,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let words = measure.words();
    let y_desc = format!("{words} (%)");
    let viz = |e: phaseswarm_viz::VizError| phaseswarm_runs::bad(e.to_string());
    let mut out = Vec::new();
    let sweep = &plan.sweep;
    let name = &sweep.name;
    let varied: Vec<usize> = (0..sweep.axes.len())
        .filter(|&a| sweep.axes[a].values.len() > 1 && sweep.axes[a].name != "replicates")
        .collect();
    let all: Vec<&ConfigStats> = stats.iter().collect();
    if sweep.mode == Mode::Grid {
        for &a in &varied {
            let axis = &sweep.axes[a];
            let cats: Vec<String> = axis.values.iter().map(|v| v.label()).collect();
            let others: Vec<usize> = varied.iter().copied().filter(|&b| b != a).collect();
            // Group configurations by the values of the other varied axes.
            let key = |s: &ConfigStats| -> Vec<String> {
                let c = &plan.configs[s.config].combo;
                others.iter().map(|&b| c.values[b].1.label()).collect()
            };
            let mut groups: Vec<Vec<String>> = Vec::new();
            for s in stats {
                let k = key(s);
                if !groups.contains(&k) {
                    groups.push(k);
                }
            }
            let series: Vec<RateSeries> = if groups.len() <= MAX_SERIES {
                groups
                    .iter()
                    .map(|g| RateSeries {
                        label: others
                            .iter()
                            .zip(g)
                            .map(|(&b, v)| format!("{} = {v}", sweep.axes[b].name))
                            .collect::<Vec<_>>()
                            .join(", "),
                        points: cats
                            .iter()
                            .map(|cat| {
                                stats
                                    .iter()
                                    .find(|s| {
                                        key(s) == *g
                                            && plan.configs[s.config].combo.values[a].1.label()
                                                == *cat
                                    })
                                    .and_then(|s| marked(measure, s))
                            })
                            .collect(),
                    })
                    .collect()
            } else {
                // Too many combinations for one series each: one series per value of the other
                // axis with the fewest values (e.g. a margin on/off), pooled over the rest — so
                // that a pooled rate never mixes, say, protected and unprotected runs when one
                // axis can keep them apart.
                let split = others
                    .iter()
                    .copied()
                    .filter(|&b| sweep.axes[b].values.len() <= MAX_SERIES)
                    .min_by_key(|&b| sweep.axes[b].values.len());
                let split_values: Vec<Option<String>> = match split {
                    Some(b) => sweep.axes[b]
                        .values
                        .iter()
                        .map(|v| Some(v.label()))
                        .collect(),
                    None => vec![None],
                };
                split_values
                    .iter()
                    .map(|sv| RateSeries {
                        label: match (split, sv) {
                            (Some(b), Some(v)) => format!("{} = {v}", sweep.axes[b].name),
                            _ => "all other settings pooled".into(),
                        },
                        points: cats
                            .iter()
                            .map(|cat| {
                                let (k, n, u) = stats
                                    .iter()
                                    .filter(|s| {
                                        let c = &plan.configs[s.config].combo;
                                        c.values[a].1.label() == *cat
                                            && match (split, sv) {
                                                (Some(b), Some(v)) => c.values[b].1.label() == *v,
                                                _ => true,
                                            }
                                    })
                                    .fold((0, 0, 0), |(k, n, u), s| {
                                        (k + measure.of(s).k, n + measure.of(s).n, u + s.below_rs.k)
                                    });
                                rate(&Proportion::wilson(k, n)).map(|r| Rate {
                                    violates: u as f64 / n.max(1) as f64,
                                    ..r
                                })
                            })
                            .collect(),
                    })
                    .collect()
            };
            let pooled = groups.len() > MAX_SERIES;
            let pooled_names: Vec<&str> = if pooled {
                let split = others
                    .iter()
                    .copied()
                    .filter(|&b| sweep.axes[b].values.len() <= MAX_SERIES)
                    .min_by_key(|&b| sweep.axes[b].values.len());
                others
                    .iter()
                    .filter(|&&b| Some(b) != split)
                    .map(|&b| sweep.axes[b].name.as_str())
                    .collect()
            } else {
                Vec::new()
            };
            let title = format!(
                "{name}: {words} vs {}{}",
                axis.name,
                if pooled {
                    format!(" ({} pooled)", pooled_names.join(", "))
                } else {
                    String::new()
                }
            );
            let stem = dir.join(format!("{}_vs_{}", measure.stem(), axis.name));
            let files = rate_figure(
                &stem,
                &RateChart {
                    title: &title,
                    subtitle: &measure.note(runs_note_of(
                        &series
                            .iter()
                            .flat_map(|s| s.points.iter().flatten().map(|r| r.n))
                            .collect::<Vec<_>>(),
                        false,
                    )),
                    x_desc: &axis_desc(&axis.name),
                    y_desc: &y_desc,
                    categories: &cats,
                    series: &series,
                    connect: !matches!(kind_of(&axis.name), Some(Kind::Method | Kind::Numerics))
                        && evenly_spaced(&cats),
                },
            )
            .map_err(viz)?;
            out.push(files[0].clone());
        }
        if varied.len() == 2 {
            let (ax, ay) = (&sweep.axes[varied[0]], &sweep.axes[varied[1]]);
            let xc: Vec<String> = ax.values.iter().map(|v| v.label()).collect();
            let yc: Vec<String> = ay.values.iter().map(|v| v.label()).collect();
            let cells: Vec<Vec<Option<Rate>>> = yc
                .iter()
                .map(|y| {
                    xc.iter()
                        .map(|x| {
                            stats
                                .iter()
                                .find(|s| {
                                    let c = &plan.configs[s.config].combo;
                                    c.values[varied[0]].1.label() == *x
                                        && c.values[varied[1]].1.label() == *y
                                })
                                .and_then(|s| rate(measure.of(s)))
                        })
                        .collect()
                })
                .collect();
            let title = format!("{name}: {words} over {} × {}", ax.name, ay.name);
            let files = heatmap_figure(
                &dir.join(format!("{}_heatmap", measure.stem())),
                &HeatMap {
                    title: &title,
                    subtitle: &measure.note(runs_note(&all, true)),
                    x_desc: &axis_desc(&ax.name),
                    y_desc: &axis_desc(&ay.name),
                    x_categories: &xc,
                    y_categories: &yc,
                    cells: &cells,
                    value_desc: &y_desc,
                },
            )
            .map_err(viz)?;
            out.push(files[0].clone());
        }
    }
    if stats.len() <= MAX_CONFIGS
        && (sweep.mode == Mode::Zip || varied.is_empty() || varied.len() > 2)
    {
        let cats: Vec<String> = plan
            .configs
            .iter()
            .map(|c| {
                if c.combo.values.is_empty() {
                    "all runs".to_string()
                } else {
                    c.combo
                        .values
                        .iter()
                        .map(|(n, v)| format!("{n} = {}", v.label()))
                        .collect::<Vec<_>>()
                        .join("\n")
                }
            })
            .collect();
        let series = vec![RateSeries {
            label: String::new(),
            points: stats.iter().map(|s| marked(measure, s)).collect(),
        }];
        let title = format!("{name}: {words} by configuration");
        let files = rate_figure(
            &dir.join(format!("{}_by_configuration", measure.stem())),
            &RateChart {
                title: &title,
                subtitle: &measure.note(runs_note(&all, false)),
                x_desc: "configuration",
                y_desc: &y_desc,
                categories: &cats,
                series: &series,
                connect: false,
            },
        )
        .map_err(viz)?;
        out.push(files[0].clone());
    }
    Ok(out)
}

/// Whether category labels are evenly spaced numbers (an axis a line may join: 1, 2, 3 or
/// 0.1, 0.2, 0.3), not uneven levels such as 0, 0.01, 0.03, 0.1 drawn at equal steps.
fn evenly_spaced(cats: &[String]) -> bool {
    let Ok(x) = cats
        .iter()
        .map(|c| c.trim().parse::<f64>())
        .collect::<Result<Vec<f64>, _>>()
    else {
        return false;
    };
    if x.len() < 3 {
        return x.iter().all(|v| v.is_finite());
    }
    let d = x[1] - x[0];
    x.windows(2)
        .all(|w| ((w[1] - w[0]) - d).abs() <= 1e-9 * d.abs().max(1e-300) && w[1].is_finite())
}

#[cfg(test)]
mod spacing_tests {
    use super::evenly_spaced;

    #[test]
    fn only_evenly_spaced_numbers_are_joined() {
        let v = |x: &[&str]| x.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(evenly_spaced(&v(&["2", "2.5", "3"])));
        assert!(evenly_spaced(&v(&["0.1", "0.2", "0.3"])));
        assert!(!evenly_spaced(&v(&["0", "0.01", "0.03", "0.1"])));
        assert!(!evenly_spaced(&v(&["cbf", "cbf-cos"])));
    }
}
