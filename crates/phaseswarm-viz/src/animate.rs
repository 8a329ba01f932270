//! A run directory as an animated GIF (written here), an MP4 (through `ffmpeg` on PATH) or one
//! PNG still: what `phaseswarm animate RUN_DIR` and `phaseswarm reproduce` write.
//!
//! What a frame shows is documented in [`crate::animation`]. Bad input (a missing,
//! incomplete or foreign run directory, a bad flag, an MP4 without ffmpeg) is reported before
//! anything is written; every file is written under a temporary name and renamed into place, so
//! no partial file is ever left.

use crate::animation::{self as anim, AnimationOptions};
use phaseswarm_runs::rundir::{FrameSelection, RunDir};
use phaseswarm_runs::{Context, Result, bad};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// Settings of [`render_animation`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnimateOptions {
    /// Animation frames per second.
    pub fps: f64,
    /// Simulated seconds per second of animation.
    pub speed: f64,
    /// Picture size (pixels).
    pub size: (u32, u32),
    /// Time of a PNG still (s); `None`: the end of the run.
    pub at: Option<f64>,
    /// The colour scale of the relative phase (rad); `None`: the run's own range.
    pub phase_range: Option<(f64, f64)>,
}

impl Default for AnimateOptions {
    /// 15 fps, 10× real time, 720×600: the narrow passage's 200 s in 20 s.
    fn default() -> Self {
        AnimateOptions {
            fps: anim::DEFAULT_FPS,
            speed: anim::DEFAULT_SPEED,
            size: anim::DEFAULT_SIZE,
            at: None,
            phase_range: None,
        }
    }
}

/// What [`render_animation`] wrote.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The file.
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
    /// Animation frames.
    pub frames: usize,
    /// Length of the animation (s).
    pub duration: f64,
    /// File size (bytes).
    pub bytes: u64,
    /// Time to read the run and render (s).
    pub seconds: f64,
}

/// Output formats, by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Animated GIF, encoded here.
    Gif,
    /// H.264 (or ffmpeg's default) MP4, encoded by `ffmpeg`.
    Mp4,
    /// One PNG still.
    Png,
}

impl Format {
    /// The format of `path`, from its extension.
    pub fn of(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("gif") => Ok(Format::Gif),
            Some("mp4") => Ok(Format::Mp4),
            Some("png") => Ok(Format::Png),
            _ => Err(bad(format!(
                "--out {}: unknown format; the file name must end in .gif, .mp4 or .png",
                path.display()
            ))),
        }
    }
}

/// Parse `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let wrong = || {
        bad(format!(
            "--size: expected WIDTHxHEIGHT in pixels (e.g. 720x600), got `{s}`"
        ))
    };
    let (w, h) = s.trim().split_once(['x', 'X', '×']).ok_or_else(wrong)?;
    let w: u32 = w.trim().parse().map_err(|_| wrong())?;
    let h: u32 = h.trim().parse().map_err(|_| wrong())?;
    Ok((w, h))
}

/// Parse `--phase-range LO,HI`: the colour scale of the relative phase (rad), finite, LO < HI.
pub fn parse_phase_range(s: &str) -> Result<(f64, f64)> {
    let wrong = |why: &str| {
        bad(format!(
            "--phase-range: expected LO,HI in rad with LO < HI (e.g. -0.5,0.1), got `{s}`{why}"
        ))
    };
    let (lo, hi) = s.trim().split_once(',').ok_or_else(|| wrong(""))?;
    let lo: f64 = lo.trim().parse().map_err(|_| wrong(""))?;
    let hi: f64 = hi.trim().parse().map_err(|_| wrong(""))?;
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(wrong(": both ends must be finite"));
    }
    if lo >= hi {
        return Err(wrong(": LO must be below HI"));
    }
    Ok((lo, hi))
}

/// Check the settings for `format`; the messages name the flags.
fn check(opts: &AnimateOptions, format: Format) -> Result<()> {
    let max_fps = if format == Format::Gif {
        anim::MAX_GIF_FPS
    } else {
        anim::MAX_FPS
    };
    if !(opts.fps.is_finite() && opts.fps > 0.0 && opts.fps <= max_fps) {
        let why = if format == Format::Gif {
            " (a GIF's frame delays are whole centiseconds)"
        } else {
            ""
        };
        return Err(bad(format!(
            "--fps: must be a number > 0 and <= {max_fps}{why}, got {}",
            opts.fps
        )));
    }
    if !(opts.speed.is_finite() && opts.speed > 0.0 && opts.speed <= anim::MAX_SPEED) {
        return Err(bad(format!(
            "--speed: must be a number > 0 and <= {} (simulated seconds per second of animation), got {}",
            anim::MAX_SPEED,
            opts.speed
        )));
    }
    let (w, h) = opts.size;
    let (lo, hi) = (anim::MIN_SIZE, anim::MAX_SIZE);
    if !(lo.0..=hi.0).contains(&w) || !(lo.1..=hi.1).contains(&h) {
        return Err(bad(format!(
            "--size {w}x{h}: out of range; width {}..={}, height {}..={} pixels",
            lo.0, hi.0, lo.1, hi.1
        )));
    }
    if let Some(t) = opts.at {
        if format != Format::Png {
            return Err(bad("--at: only for a .png still (--out FILE.png)"));
        }
        if !t.is_finite() {
            return Err(bad(format!("--at: must be a finite time in s, got {t}")));
        }
    }
    Ok(())
}

/// The first executable called `name` on PATH.
fn find_on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        p.metadata()
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    }
    #[cfg(not(unix))]
    {
        p.is_file() || p.with_extension("exe").is_file()
    }
}

/// Render the run directory `run_dir` to `out` (.gif, .mp4 or .png). The output's directory
/// must exist. Used by `phaseswarm animate` and `phaseswarm reproduce`.
pub fn render_animation(run_dir: &Path, out: &Path, opts: &AnimateOptions) -> Result<Rendered> {
    let t0 = Instant::now();
    let format = Format::of(out)?;
    check(opts, format)?;
    let ffmpeg = if format == Format::Mp4 {
        Some(find_on_path("ffmpeg").ok_or_else(|| {
            bad(format!("--out {}: MP4 output needs `ffmpeg`, which is not on PATH; install ffmpeg, or write a GIF (--out FILE.gif), which needs no external program",
                out.display()))
        })?)
    } else {
        None
    };
    let run = RunDir::open(run_dir)?;
    phaseswarm_runs::outdir::check_output_file(out)?;
    let frames = run.read_frames(&FrameSelection::default())?;
    let vopts = AnimationOptions {
        size: opts.size,
        fps: opts.fps,
        speed: opts.speed,
        title: run.title(),
        phase_range: opts.phase_range,
    };
    let viz = |e: crate::VizError| bad(e.to_string());
    let info = match format {
        Format::Gif => anim::write_gif(out, &run.scenario, &frames, &vopts).map_err(viz)?,
        Format::Png => {
            let t = opts.at.unwrap_or(frames[frames.len() - 1].t);
            anim::write_png_frame(out, &run.scenario, &frames, t, &vopts).map_err(viz)?
        }
        Format::Mp4 => write_mp4(
            ffmpeg.as_deref().expect("checked"),
            out,
            &run,
            &frames,
            &vopts,
        )?,
    };
    Ok(Rendered {
        path: out.to_path_buf(),
        format,
        frames: info.frames,
        duration: info.duration,
        bytes: info.bytes,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn write_mp4(
    ffmpeg: &Path,
    out: &Path,
    run: &RunDir,
    frames: &[phaseswarm_core::Frame],
    vopts: &AnimationOptions,
) -> Result<anim::AnimationInfo> {
    // ffmpeg writes the temporary; it is renamed into place when complete.
    let tmp = phaseswarm_runs::atomic::Partial::new(out)?;
    let (w, h) = vopts.size;
    let mut child = Command::new(ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo"])
        .args(["-pixel_format", "rgb24", "-video_size", &format!("{w}x{h}")])
        .args(["-framerate", &format!("{}", vopts.fps), "-i", "pipe:0"])
        // yuv420p (what players expect) needs even dimensions.
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ])
        .args(["-movflags", "+faststart", "-f", "mp4"])
        .arg(tmp.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start {}", ffmpeg.display()))?;
    let mut stderr = child.stderr.take().expect("piped");
    let drain = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let mut stdin = child.stdin.take().expect("piped");
    let rendered = anim::render_rgb_frames(out, &run.scenario, frames, vopts, |rgb| {
        stdin.write_all(rgb)
    });
    drop(stdin);
    let status = child.wait().context("ffmpeg did not finish")?;
    let log = drain.join().unwrap_or_default();
    if !status.success() {
        return Err(bad(format!(
            "ffmpeg failed ({status}) writing {}: {}",
            out.display(),
            log.trim()
        )));
    }
    let info = rendered.map_err(|e| bad(e.to_string()))?;
    tmp.commit()?;
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(anim::AnimationInfo { bytes, ..info })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("720x600").unwrap(), (720, 600));
        assert_eq!(parse_size(" 64X48 ").unwrap(), (64, 48));
        assert_eq!(parse_size("1280×720").unwrap(), (1280, 720));
        for bad in ["720", "x600", "720x", "-1x5", "axb", ""] {
            let e = parse_size(bad).unwrap_err().to_string();
            assert!(e.contains("--size"), "{e}");
        }
    }

    #[test]
    fn phase_ranges_parse() {
        assert_eq!(parse_phase_range("-0.5,0.1").unwrap(), (-0.5, 0.1));
        assert_eq!(parse_phase_range(" -1e-3 , 2 ").unwrap(), (-1e-3, 2.0));
        for (bad, why) in [
            ("0.1", ""),
            ("a,b", ""),
            ("1,1", "below"),
            ("2,1", "below"),
            ("nan,1", "finite"),
            ("0,inf", "finite"),
        ] {
            let e = parse_phase_range(bad).unwrap_err().to_string();
            assert!(e.starts_with("--phase-range") && e.contains(why), "{e}");
        }
    }

    #[test]
    fn flags_are_checked_with_their_names() {
        let ok = AnimateOptions::default();
        assert!(check(&ok, Format::Gif).is_ok());
        let msg = |o: AnimateOptions, f| check(&o, f).unwrap_err().to_string();
        assert!(
            msg(
                AnimateOptions {
                    fps: 0.0,
                    ..ok.clone()
                },
                Format::Gif
            )
            .starts_with("--fps")
        );
        assert!(
            msg(
                AnimateOptions {
                    fps: 55.0,
                    ..ok.clone()
                },
                Format::Gif
            )
            .contains("<= 50")
        );
        assert!(
            check(
                &AnimateOptions {
                    fps: 55.0,
                    ..ok.clone()
                },
                Format::Mp4
            )
            .is_ok()
        );
        assert!(
            msg(
                AnimateOptions {
                    speed: -2.0,
                    ..ok.clone()
                },
                Format::Gif
            )
            .starts_with("--speed")
        );
        assert!(
            msg(
                AnimateOptions {
                    size: (5, 5),
                    ..ok.clone()
                },
                Format::Gif
            )
            .starts_with("--size")
        );
        assert!(
            msg(
                AnimateOptions {
                    at: Some(3.0),
                    ..ok.clone()
                },
                Format::Gif
            )
            .starts_with("--at")
        );
        assert!(
            check(
                &AnimateOptions {
                    at: Some(3.0),
                    ..ok
                },
                Format::Png
            )
            .is_ok()
        );
        assert!(Format::of(Path::new("a.avi")).is_err());
        assert_eq!(Format::of(Path::new("a.GIF")).unwrap(), Format::Gif);
    }
}
