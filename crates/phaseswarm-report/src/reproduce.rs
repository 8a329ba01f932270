//! The outputs of `phaseswarm reproduce`, the paper's Section 4 on the built-in narrow passage:
//! once [`phaseswarm_runs::reproduce`] has run the three methods on the exact scene (Figs. 6–9)
//! and `seeds` jittered copies of the scene per method, [`write_outputs`] writes the figures,
//! the animations and viewer pages, `runs.csv` and `REPORT.md`.

use phaseswarm_core::{Method, Scenario};
use phaseswarm_runs::outdir::Claimed;
use phaseswarm_runs::reproduce::{self as lib, Done, METHODS, SeedStats, seed_stats};
use phaseswarm_runs::rundir::RunSummary;
use phaseswarm_runs::stats::Proportion;
use phaseswarm_runs::{Context, Progress, Result, bad};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings of a reproduction.
#[derive(Debug, Clone)]
pub struct ReproduceSettings {
    /// Jittered seeds per method.
    pub seeds: usize,
    /// Jitter amplitude (m).
    pub jitter: f64,
    /// Output directory.
    pub out: PathBuf,
    /// Replace the output directory whole, whatever it holds.
    pub force: bool,
}

impl ReproduceSettings {
    /// The inputs recorded in the output directory's marker
    /// ([`phaseswarm_runs::outdir::claim`]): an earlier reproduction with the same inputs is
    /// replaced whole, any other refused.
    pub fn marker_inputs(&self) -> String {
        format!("seeds = {}\njitter = {}\n", self.seeds, self.jitter)
    }
}

/// A reproduction checked and its directory taken ([`ReproduceSettings::prepare`]), not run.
pub struct Reproduction<'a> {
    settings: &'a ReproduceSettings,
    base: Scenario,
    jobs: Vec<lib::Job>,
    t0: Instant,
    /// How the output directory was taken (its note is the caller's to tell).
    pub claimed: Claimed,
}

impl ReproduceSettings {
    /// Resolve every scenario (and draw every jittered layout) before anything is written, so
    /// that a jitter with no safe layout is reported without leaving output behind; then take
    /// the output directory ([`phaseswarm_runs::outdir::claim`] with [`Self::marker_inputs`]).
    pub fn prepare(&self) -> Result<Reproduction<'_>> {
        let t0 = Instant::now();
        let (base, jobs) = lib::jobs(self.seeds, self.jitter, &self.out)?;
        let claimed = phaseswarm_runs::outdir::claim(
            &self.out,
            "reproduce",
            &self.marker_inputs(),
            self.force,
        )?;
        Ok(Reproduction {
            settings: self,
            base,
            jobs,
            t0,
            claimed,
        })
    }
}

impl Reproduction<'_> {
    /// Run every job on `threads` threads ([`phaseswarm_runs::reproduce::run`]), then write the
    /// outputs ([`write_outputs`]); returns the number of runs and the seconds from
    /// [`ReproduceSettings::prepare`] to the report.
    pub fn run(self, threads: usize, progress: &dyn Progress) -> Result<(usize, f64)> {
        let done = lib::run(&self.jobs, self.settings.jitter, threads, progress)?;
        let sim_time = self.t0.elapsed().as_secs_f64();
        let total = write_outputs(self.settings, &self.base, &done, self.t0, sim_time)?;
        Ok((done.len(), total))
    }
}

/// Write the outputs of a reproduction into `settings.out` (claimed, holding the run
/// directories of `done`): the figures, the animations and viewer pages of the cbf and cbf-cos
/// runs, `runs.csv` and `REPORT.md`. `t0` is when the reproduction started and `sim_time` the
/// seconds its runs took; returns the seconds from `t0` to the report.
pub fn write_outputs(
    settings: &ReproduceSettings,
    base: &Scenario,
    done: &[Done],
    t0: Instant,
    sim_time: f64,
) -> Result<f64> {
    let out = &settings.out;
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    let exact = |m: Method| {
        done.iter()
            .find(|d| d.method == m && d.seed.is_none())
            .expect("exact run")
    };
    let p = base.params;
    let viz = |e: phaseswarm_viz::VizError| bad(e.to_string());
    phaseswarm_viz::min_distance_figure(
        &figures.join("fig6_min_distance"),
        &[
            (
                "(a) forces (no CBF), exact scene",
                &exact(Method::Forces).out.rows,
            ),
            ("(b) cbf, exact scene", &exact(Method::Cbf).out.rows),
        ],
        p.safety_distance,
        p.standard_distance,
    )
    .map_err(viz)?;
    // Figs. 7 and 8 share one colour scale, so a colour means the same phase in both.
    let snapshot_frames: Vec<(Method, Vec<&phaseswarm_core::Frame>)> =
        [Method::Cbf, Method::CbfCos]
            .iter()
            .map(|&m| (m, event_frames(&exact(m).out, 6)))
            .collect();
    // ... and with the animations: the range over every recorded frame of the animated runs
    // (the exact scene's, whose snapshots Figs. 7 and 8 are, and seed 0's).
    let all_frames: Vec<&phaseswarm_core::Frame> = done
        .iter()
        .filter(|d| lib::animated(d.method, d.seed))
        .flat_map(|d| d.out.frames.iter())
        .collect();
    let phase_range = phaseswarm_viz::phase_range(&all_frames);
    for (m, name, title) in [
        (
            Method::Cbf,
            "fig7_snapshots_cbf",
            "Fig. 7 — cbf (no phase shift), exact scene",
        ),
        (
            Method::CbfCos,
            "fig8_snapshots_cbf_cos",
            "Fig. 8 — cbf-cos (phase shift, Eq. 16), exact scene",
        ),
    ] {
        let frames = &snapshot_frames
            .iter()
            .find(|(x, _)| *x == m)
            .expect("frames")
            .1;
        let mut s = base.clone();
        s.method = m;
        let sum = &exact(m).out.summary;
        let title = format!(
            "{title}: {}",
            phaseswarm_runs::policy::outcome_words(sum.success_time, sum.stall_time)
        );
        phaseswarm_viz::snapshot_figure_with(
            &figures.join(name),
            &s,
            frames,
            &title,
            &phaseswarm_viz::SnapshotOptions {
                phase_range: Some(phase_range),
                success_time: sum.success_time,
                stall_time: sum.stall_time,
            },
        )
        .map_err(viz)?;
    }
    let mark = |m: Method| {
        let s = &exact(m).out.summary;
        phaseswarm_viz::PanelMark::outcome(s.success_time, s.stall_time)
    };
    phaseswarm_viz::center_distance_figure_marked(
        &figures.join("fig9_center_distance"),
        &[
            ("(a) cbf, exact scene", &exact(Method::Cbf).out.rows),
            ("(b) cbf-cos, exact scene", &exact(Method::CbfCos).out.rows),
        ],
        base.target_radius,
        &[mark(Method::Cbf), mark(Method::CbfCos)],
    )
    .map_err(viz)?;
    seed_figures(&figures, base, settings, done)?;

    // Animations and viewer pages of the cbf and cbf-cos runs (exact scene and seed 0).
    let animations: Vec<&Done> = done
        .iter()
        .filter(|d| lib::animated(d.method, d.seed))
        .collect();
    animations
        .par_iter()
        .map(|d| {
            let dir = lib::run_dir(out, d.method, d.seed);
            phaseswarm_viz::animate::render_animation(
                &dir,
                &dir.join("animation.gif"),
                &phaseswarm_viz::animate::AnimateOptions {
                    phase_range: Some(phase_range),
                    ..Default::default()
                },
            )?;
            phaseswarm_viz::viewer::write_viewer(&dir, &dir.join("viewer.html"))?;
            Ok(())
        })
        .collect::<Result<Vec<()>>>()?;
    lib::write_runs_csv(&out.join("runs.csv"), done)?;
    let total = t0.elapsed().as_secs_f64();
    let report = report(base, settings, done, sim_time, total, phase_range);
    phaseswarm_runs::atomic::write_atomic(&out.join("REPORT.md"), report.as_bytes())?;
    Ok(total)
}

/// Figures over the jittered seeds: Fig. 9 as median, band and every run; success and deadlock
/// rates per method with Wilson intervals; the minimum pair distance of every run per method.
fn seed_figures(
    figures: &Path,
    base: &Scenario,
    settings: &ReproduceSettings,
    done: &[Done],
) -> Result<()> {
    let viz = |e: phaseswarm_viz::VizError| bad(e.to_string());
    let r_s = base.params.safety_distance;
    let seeds_of = |m: Method| -> Vec<&Done> {
        done.iter()
            .filter(|d| d.method == m && d.seed.is_some())
            .collect()
    };
    let n = settings.seeds;
    let titles: Vec<String> = METHODS
        .iter()
        .zip(["(a)", "(b)", "(c)"])
        .map(|(m, k)| format!("{k} {m}, {n} jittered seeds"))
        .collect();
    let rows: Vec<Vec<&[phaseswarm_core::SeriesRow]>> = METHODS
        .iter()
        .map(|&m| seeds_of(m).iter().map(|d| d.out.rows.as_slice()).collect())
        .collect();
    let panels: Vec<(&str, &[&[phaseswarm_core::SeriesRow]])> = titles
        .iter()
        .zip(&rows)
        .map(|(t, r)| (t.as_str(), r.as_slice()))
        .collect();
    phaseswarm_viz::center_distance_seeds_figure(
        &figures.join("fig9_seeds_center_distance"),
        &panels,
        base.target_radius,
    )
    .map_err(viz)?;

    let stats: Vec<SeedStats> = METHODS.iter().map(|&m| seed_stats(done, m, r_s)).collect();
    let to_rate = |p: &Proportion, violates: f64| phaseswarm_viz::sweep_plots::Rate {
        rate: p.rate(),
        lo: p.lo,
        hi: p.hi,
        n: p.n,
        violates,
    };
    let cats: Vec<String> = METHODS.iter().map(|m| m.name().to_string()).collect();
    let series = vec![
        phaseswarm_viz::sweep_plots::RateSeries {
            label: "reached the target".into(),
            points: stats
                .iter()
                .map(|s| Some(to_rate(&s.success, s.below_rs.rate())))
                .collect(),
        },
        phaseswarm_viz::sweep_plots::RateSeries {
            label: "deadlocked (stalled, never reached the target)".into(),
            points: stats
                .iter()
                .map(|s| Some(to_rate(&s.deadlock, 0.0)))
                .collect(),
        },
    ];
    let subtitle = format!(
        "{n} jittered start layouts (± {} m) per method; bars: 95% Wilson interval; hatched: runs below r_s − 1e-6 m",
        settings.jitter
    );
    phaseswarm_viz::sweep_plots::rate_figure(
        &figures.join("seeds_rates"),
        &phaseswarm_viz::sweep_plots::RateChart {
            title: "Outcome per method over the jittered seeds",
            subtitle: &subtitle,
            x_desc: "method",
            y_desc: "share of runs (%)",
            categories: &cats,
            series: &series,
            connect: false,
        },
    )
    .map_err(viz)?;

    let mins: Vec<Vec<f64>> = METHODS
        .iter()
        .map(|&m| {
            seeds_of(m)
                .iter()
                .map(|d| d.out.summary.min_pair_distance)
                .collect()
        })
        .collect();
    let groups: Vec<(&str, &[f64])> = METHODS
        .iter()
        .zip(&mins)
        .map(|(m, v)| (m.name(), v.as_slice()))
        .collect();
    phaseswarm_viz::distribution_figure(
        &figures.join("seeds_min_pair_distance"),
        "Closest approach of any two robots, per run",
        &format!(
            "one dot per jittered run ({n} per method), black bar: median; dashed red: safety distance r_s"
        ),
        "minimum pair distance over the run (m)",
        &groups,
        (r_s, &format!("r_s = {r_s} m")),
    )
    .map_err(viz)?;
    Ok(())
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), |t| format!("{t:.2} s"))
}

/// The paper's title, for citations.
pub const PAPER_TITLE: &str =
    "Control Input Design for a Robot Swarm Maintaining Safety Distances in Crowded Environment";

/// The outcome vocabulary, defined once (the same text is in `docs/terms.md`).
pub const TERMS: &str = "**Terms.** A run *reached the target* when the swarm centre came within the target radius. \
A run *stalled* when, for a 5 s window, the robots' mean speed stayed below 0.01 m/s while the centre was outside \
the target (the stall time is the window's start); a run that stalled may still reach the target later. A run \
*deadlocked* when it stalled and never reached the target. A run *goes below r_s* when its closest pair came \
nearer than r_s − 1e-6 m.\n";

/// What every section of REPORT.md reads.
struct Ctx<'a> {
    base: &'a Scenario,
    st: &'a ReproduceSettings,
    done: &'a [Done],
    sim_time: f64,
    total: f64,
    phase_range: (f64, f64),
    p: &'a phaseswarm_core::ModelParams,
    r_s: f64,
    r_so: f64,
    stats: Vec<(Method, SeedStats)>,
}

impl Ctx<'_> {
    /// The summary of method `m` on the exact scene.
    fn exact(&self, m: Method) -> &RunSummary {
        &self
            .done
            .iter()
            .find(|d| d.method == m && d.seed.is_none())
            .expect("exact")
            .out
            .summary
    }

    /// The statistics of method `m` over the seeds.
    fn get(&self, m: Method) -> &SeedStats {
        &self.stats.iter().find(|(x, _)| *x == m).expect("stats").1
    }
}

/// REPORT.md: one function a section.
fn report(
    base: &Scenario,
    st: &ReproduceSettings,
    done: &[Done],
    sim_time: f64,
    total: f64,
    phase_range: (f64, f64),
) -> String {
    let p = &base.params;
    let (r_s, r_so) = (p.safety_distance, p.obstacle_safety_distance);
    let stats = METHODS
        .iter()
        .map(|&m| (m, seed_stats(done, m, r_s)))
        .collect();
    let c = Ctx {
        base,
        st,
        done,
        sim_time,
        total,
        phase_range,
        p,
        r_s,
        r_so,
        stats,
    };
    let mut r = String::new();
    for section in [
        intro,
        exact_section,
        seeds_section,
        claims_section,
        figures_section,
        closing_sections,
    ] {
        section(&mut r, &c);
    }
    r
}

/// The title, the paper, the settings and the terms.
fn intro(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        base,
        st,
        p,
        r_s,
        r_so,
        ..
    } = *c;
    let _ = writeln!(
        w,
        "# phaseswarm reproduction of the narrow-passage study (paper Section 4)\n"
    );
    let _ = writeln!(
        w,
        "The paper: *{}*, Symmetry 13(3):478 (2021), doi:[10.3390/sym13030478](https://doi.org/10.3390/sym13030478). \
         Section, equation and figure numbers below are the paper's.\n",
        PAPER_TITLE
    );
    let _ = writeln!(
        w,
        "Produced by `phaseswarm reproduce --seeds {} --jitter {}` (phaseswarm {}). Scene: the built-in \
         narrow passage (`scenarios/narrow-passage.toml`): {} robots, leader index {}, gap of 2.5 m in the wall \
         x ∈ [7.5, 8.5], path to ({}, {}) at {} m/s, {} s, Table 1 parameters (r_s = {r_s} m, r_so = {r_so} m, \
         c = {}). Target criterion: swarm centre within {} m of the target.\n",
        st.seeds,
        st.jitter,
        env!("CARGO_PKG_VERSION"),
        base.robots.len(),
        base.leader,
        base.target.x,
        base.target.y,
        base.cruise_speed,
        base.duration,
        p.phase_shift,
        base.target_radius
    );
    let _ = writeln!(w, "{TERMS}");
}

/// The exact scene: the paper's single run per method.
fn exact_section(w: &mut String, c: &Ctx<'_>) {
    let exact = |m: Method| c.exact(m);
    let _ = writeln!(w, "## Exact scene (the paper's single run per method)\n");
    let _ = writeln!(
        w,
        "| method | outcome | min pair distance | min obstacle clearance | success time | stall time | final centre distance | relaxed QPs |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for m in METHODS {
        let s = exact(m);
        let _ = writeln!(
            w,
            "| {m} | {} | {:.4} m (t = {:.2} s) | {:.4} m | {} | {} | {:.2} m | {} |",
            phaseswarm_runs::policy::outcome_words(s.success_time, s.stall_time),
            s.min_pair_distance,
            s.min_pair_distance_time,
            s.min_obstacle_clearance,
            fmt_opt(s.success_time),
            fmt_opt(s.stall_time),
            s.final_center_distance,
            s.qp_relaxed_count
        );
    }
}

/// The jittered seeds: rates and distances per method.
fn seeds_section(w: &mut String, c: &Ctx<'_>) {
    let Ctx { st, .. } = *c;
    let _ = writeln!(
        w,
        "\n## Over {} jittered seeds per method (start positions ± {} m per coordinate)\n",
        st.seeds, st.jitter
    );
    let _ = writeln!(w, "Rates with 95% Wilson intervals.\n");
    let _ = writeln!(
        w,
        "| method | reached the target | deadlocked | stalled (at some time) | runs below r_s − 1e-6 m | min pair distance over runs | min clearance over runs | median success time | relaxed QPs |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|");
    for (m, s) in c.stats.iter() {
        let _ = writeln!(
            w,
            "| {m} | {} | {} | {} | {} | {:.4} m | {:.4} m | {} | {} |",
            s.success,
            s.deadlock,
            s.stall,
            s.below_rs,
            s.min_pair,
            s.min_clearance,
            if s.median_success.is_nan() {
                "—".to_string()
            } else {
                format!("{:.1} s", s.median_success)
            },
            s.relaxed
        );
    }
}

/// The paper's four claims against these numbers.
fn claims_section(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        st, p, r_s, r_so, ..
    } = *c;
    let exact = |m: Method| c.exact(m);
    let get = |m: Method| c.get(m);
    let _ = writeln!(w, "\n## The paper's claims, against these numbers\n");
    // Claim 1.
    let f = exact(Method::Forces);
    let fs = get(Method::Forces);
    let holds1 = f.min_pair_distance < r_s;
    let _ = writeln!(
        w,
        "1. **Without CBF, robots come closer than r_s (Fig. 6a).** {} On the exact scene `forces` reaches {:.4} m \
         (r_s = {r_s} m) at t = {:.2} s; over the seeds, {} runs go below r_s.\n",
        verdict(holds1, fs.below_rs.k, fs.n),
        f.min_pair_distance,
        f.min_pair_distance_time,
        fs.below_rs
    );
    // Claim 2.
    let worst = [Method::Cbf, Method::CbfCos]
        .iter()
        .map(|&m| exact(m).min_pair_distance.min(get(m).min_pair))
        .fold(f64::INFINITY, f64::min);
    let worst_c = [Method::Cbf, Method::CbfCos]
        .iter()
        .map(|&m| exact(m).min_obstacle_clearance.min(get(m).min_clearance))
        .fold(f64::INFINITY, f64::min);
    let holds2 = worst >= r_s - 1e-6 && worst_c >= r_so - 1e-6;
    let _ = writeln!(
        w,
        "2. **With CBF, robots keep r_s (Fig. 6b).** {} Over every `cbf` and `cbf-cos` run (exact and seeds) the \
         smallest pair distance is {:.9} m (r_s = {r_s} m) and the smallest obstacle clearance {:.9} m \
         (r_so = {r_so} m). *Tolerance:* a distance counts as keeping r_s when it is at least r_s − 1e-6 m, \
         because the CBF (Eq. 11–13) is imposed at the sampling instants only (every Tc = {} s): robots sliding \
         past each other at contact dip inside r_s by about 0.4·v_t²·Tc²/r_s for a relative sliding speed v_t (2·10⁻⁷ m at v_t = 0.03 m/s, 2·10⁻⁶ m at 0.1 m/s) between two instants \
         (`crates/phaseswarm-core/tests/cbf_safety.rs` checks this bound). Below the tolerance would be a violation.\n",
        if holds2 {
            "**Holds.**"
        } else {
            "**Does not hold.**"
        },
        worst,
        worst_c,
        p.control_period
    );
    // Claim 3.
    let c = exact(Method::Cbf);
    let cs = get(Method::Cbf);
    let deadlock = c.success_time.is_none() && c.stall_time.is_some();
    let _ = writeln!(
        w,
        "3. **With CBF and no phase shift, followers encircle the leader and the swarm deadlocks (Figs. 7, 9a).** {} \
         On the exact scene `cbf` {}; over the seeds it deadlocks in {} \
         and reaches the target in {}.\n",
        verdict(deadlock, cs.deadlock.k, cs.n),
        describe(c),
        cs.deadlock,
        cs.success
    );
    // Claim 4.
    let cc = exact(Method::CbfCos);
    let ccs = get(Method::CbfCos);
    let _ = writeln!(
        w,
        "4. **With the phase shift (Eq. 16), the swarm passes and its centre reaches the target (Figs. 8, 9b).** {} \
         On the exact scene `cbf-cos` {}; over the seeds it reaches the target in {} and deadlocks in {}.\n",
        verdict(cc.success_time.is_some(), ccs.success.k, ccs.n),
        describe(cc),
        ccs.success,
        ccs.deadlock
    );
    let _ = writeln!(
        w,
        "A claim \"holds\" on the exact scene when the exact run shows it; the seed counts say how often it holds \
         when the start positions move by at most ± {} m. Nothing here was tuned: Table 1 as printed, our documented \
         readings where the paper is silent (see README and ARCHITECTURE.md).\n",
        st.jitter
    );
}

/// The figures.
fn figures_section(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        st,
        phase_range,
        r_s,
        ..
    } = *c;
    let _ = writeln!(w, "## Figures\n");
    let _ = writeln!(
        w,
        "The verdicts rest on the jittered seeds; these figures show them ({} runs per method):\n",
        st.seeds
    );
    for (f, cap) in [
        (
            "fig9_seeds_center_distance",
            "Fig. 9 over the seeds — centre-to-target distance: median (bold), middle 50 % of runs (band), every run (faint); dashed red: target radius",
        ),
        (
            "seeds_rates",
            "Reached the target / deadlocked per method, 95% Wilson intervals; hatched: the method's runs go below r_s − 1e-6 m",
        ),
        (
            "seeds_min_pair_distance",
            "Minimum pair distance of every jittered run per method; dashed red: r_s",
        ),
    ] {
        let _ = writeln!(
            w,
            "![{cap}](figures/{f}.png)\n\n*{cap}* ([SVG](figures/{f}.svg))\n"
        );
    }
    let _ = writeln!(
        w,
        "The paper's figures, on the exact scene (one run each). Figs. 7 and 8 and the animations \
         (`exact/cbf/animation.gif`, `exact/cbf-cos/animation.gif` and those of seed 0) share one colour scale of \
         φ_i − φ_leader, the range over every recorded frame of those runs: **{:.4} … {:.4} rad** (the leader is \
         drawn white, ringed red; discs have radius r_s/2 = {} m). To draw another run on it: \
         `phaseswarm animate RUN_DIR --phase-range={},{}`.\n",
        phase_range.0,
        phase_range.1,
        0.5 * r_s,
        phase_range.0,
        phase_range.1,
    );
    for (f, cap) in [
        (
            "fig6_min_distance",
            "Fig. 6 — minimum pair distance, exact scene; dashed red: r_s, dashed green: r_c",
        ),
        (
            "fig7_snapshots_cbf",
            "Fig. 7 — snapshots, `cbf`, exact scene",
        ),
        (
            "fig8_snapshots_cbf_cos",
            "Fig. 8 — snapshots, `cbf-cos`, exact scene",
        ),
        (
            "fig9_center_distance",
            "Fig. 9 — centre-to-target distance, exact scene; dashed red: target radius; dotted: stall or success time",
        ),
    ] {
        let _ = writeln!(
            w,
            "![{cap}](figures/{f}.png)\n\n*{cap}* ([SVG](figures/{f}.svg))\n"
        );
    }
}

/// The animations, the files and the timing.
fn closing_sections(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        base,
        done,
        sim_time,
        total,
        ..
    } = *c;
    let _ = writeln!(w, "## Watch the runs\n");
    for m in [Method::Cbf, Method::CbfCos] {
        for (label, seed) in [("exact scene", None), ("seed 0", Some(0))] {
            let rel = if seed.is_none() {
                format!("exact/{m}")
            } else {
                format!("seeds/{m}/seed-0000")
            };
            let _ = writeln!(
                w,
                "- `{m}`, {label}: [animation (GIF)]({rel}/animation.gif) · [interactive viewer]({rel}/viewer.html)"
            );
        }
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "## Files\n");
    let _ = writeln!(
        w,
        "- `exact/<method>/`: `summary.json`, `series.csv`, `trajectories.csv`, `scenario.resolved.toml`\n\
         - `seeds/<method>/seed-NNNN/`: `summary.json`, `series.csv`, `scenario.resolved.toml` (re-run one with \
         `phaseswarm run seeds/<method>/seed-NNNN/scenario.resolved.toml --out DIR`)\n\
         - `runs.csv`: one row per run\n"
    );
    let _ = writeln!(w, "## Timing\n");
    let _ = writeln!(
        w,
        "{} runs of {} steps in {sim_time:.2} s of wall-clock time on {} threads; {total:.2} s with figures and report.",
        done.len(),
        base.steps(),
        rayon::current_num_threads()
    );
}

fn verdict(exact_holds: bool, k: usize, n: usize) -> String {
    format!(
        "**{} on the exact scene; holds in {k} of {n} jittered runs.**",
        if exact_holds {
            "Holds"
        } else {
            "Does not hold"
        }
    )
}

fn describe(s: &RunSummary) -> String {
    match (s.success_time, s.stall_time) {
        (Some(t), None) => format!("reaches the target at t = {t:.2} s and never stalls"),
        (Some(t), Some(st)) => {
            format!("stalls at t = {st:.2} s and reaches the target at t = {t:.2} s")
        }
        (None, Some(st)) => format!(
            "deadlocks: stalls from t = {st:.2} s and never reaches the target (final centre distance {:.2} m)",
            s.final_center_distance
        ),
        (None, None) => format!(
            "neither stalls nor reaches the target (final centre distance {:.2} m)",
            s.final_center_distance
        ),
    }
}

/// `count` snapshot frames chosen from what happens in the run: evenly from the start to the
/// event that decides it — the success time, or the stall time of a deadlock — and then the last
/// frame (the state the run ends in). Without an event, evenly over the whole run.
fn event_frames(
    out: &phaseswarm_runs::output::RunOutput,
    count: usize,
) -> Vec<&phaseswarm_core::Frame> {
    let frames = &out.frames;
    let s = &out.summary;
    let event = match (s.success_time, s.stall_time) {
        (Some(t), _) => Some(t),
        (None, Some(t)) => Some(t),
        (None, None) => None,
    };
    let Some(t) = event else {
        return phaseswarm_viz::pick_snapshot_frames(frames, count);
    };
    // Frames up to the event (and the first one after it, so the event itself is shown).
    let cut = (frames.partition_point(|f| f.t < t) + 1).min(frames.len());
    if count < 2 || cut + 1 >= frames.len() {
        return phaseswarm_viz::pick_snapshot_frames(frames, count);
    }
    let mut picked = phaseswarm_viz::pick_snapshot_frames(&frames[..cut], count - 1);
    picked.push(&frames[frames.len() - 1]);
    picked
}
