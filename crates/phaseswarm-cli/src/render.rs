//! `phaseswarm animate RUN_DIR` and `phaseswarm view RUN_DIR`: the arguments and the printed
//! lines; the animation driver is [`phaseswarm_viz::animate`], the viewer page
//! [`phaseswarm_viz::viewer`].

use anyhow::{Result, bail};
use phaseswarm_viz::animate::{
    AnimateOptions, Format, parse_phase_range, parse_size, render_animation,
};
use phaseswarm_viz::animation as anim;
use phaseswarm_viz::viewer::{self, MAX_SAMPLES};
use std::path::PathBuf;

/// Arguments of `phaseswarm animate`.
#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// Run directory (as written by `phaseswarm run --out DIR`, with trajectories.csv).
    pub run_dir: PathBuf,
    /// Output file: FILE.gif (default: RUN_DIR/animation.gif), FILE.mp4 (needs `ffmpeg` on
    /// PATH) or FILE.png (one still frame, at --at).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Animation frames per second (a GIF plays at most 50).
    #[arg(long, default_value_t = anim::DEFAULT_FPS, allow_negative_numbers = true)]
    pub fps: f64,
    /// Speed-up: simulated seconds per second of animation.
    #[arg(long, default_value_t = anim::DEFAULT_SPEED, allow_negative_numbers = true)]
    pub speed: f64,
    /// Picture size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "720x600")]
    pub size: String,
    /// Simulated time (s) of a .png still (default: the end of the run).
    #[arg(long, allow_negative_numbers = true)]
    pub at: Option<f64>,
    /// Colour scale of the phase relative to the leader, LO,HI in rad (default: the run's own
    /// range over its recorded frames). REPORT.md of `phaseswarm reproduce` gives the range its
    /// Figs. 7 and 8 and animations share, so that other runs can be drawn on the same scale.
    #[arg(long, allow_hyphen_values = true, value_name = "LO,HI")]
    pub phase_range: Option<String>,
}

/// Arguments of `phaseswarm view`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// Run directory (as written by `phaseswarm run --out DIR`, with trajectories.csv).
    pub run_dir: PathBuf,
    /// Output HTML file (default: RUN_DIR/viewer.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Most robot samples (frames × robots) to embed before down-sampling (for tests).
    #[arg(long, hide = true, default_value_t = MAX_SAMPLES)]
    pub max_samples: usize,
}

/// Run `phaseswarm animate`.
pub fn animate(args: AnimateArgs) -> Result<()> {
    let opts = AnimateOptions {
        fps: args.fps,
        speed: args.speed,
        size: parse_size(&args.size)?,
        at: args.at,
        phase_range: args
            .phase_range
            .as_deref()
            .map(parse_phase_range)
            .transpose()?,
    };
    let out = args
        .out
        .unwrap_or_else(|| args.run_dir.join("animation.gif"));
    let r = render_animation(&args.run_dir, &out, &opts)?;
    let (w, h) = opts.size;
    match r.format {
        Format::Png => say!(
            "wrote {}: one {w}x{h} frame, {:.1} kB, in {:.2} s",
            r.path.display(),
            r.bytes as f64 / 1e3,
            r.seconds
        ),
        _ => say!(
            "wrote {}: {} frames of {w}x{h}, {:.1} s at {} fps ({}x real time), {:.2} MB, in {:.2} s",
            r.path.display(),
            r.frames,
            r.duration,
            opts.fps,
            opts.speed,
            r.bytes as f64 / 1e6,
            r.seconds
        ),
    }
    Ok(())
}

/// Run `phaseswarm view`.
pub fn view(args: ViewArgs) -> Result<()> {
    if args.max_samples < 100 {
        bail!(
            "--max-samples: must be at least 100, got {}",
            args.max_samples
        );
    }
    let out = args.out.unwrap_or_else(|| args.run_dir.join("viewer.html"));
    let r = if args.max_samples == MAX_SAMPLES {
        viewer::write_viewer(&args.run_dir, &out)?
    } else {
        viewer::write_viewer_with(&args.run_dir, &out, args.max_samples)?
    };
    say!(
        "wrote {} ({:.2} MB): {} of {} frames, {} of {} robots{}; open it in a web browser",
        r.path.display(),
        r.bytes as f64 / 1e6,
        r.frames.1,
        r.frames.0,
        r.robots.1,
        r.robots.0,
        if r.downsampled { " (down-sampled)" } else { "" }
    );
    Ok(())
}
