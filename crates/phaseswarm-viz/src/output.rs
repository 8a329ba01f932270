//! Writing one figure as PNG and SVG, each rendered to a temporary file in the target directory
//! and renamed into place, so no half-written figure is ever visible under the final name.

use crate::VizError;
use crate::font;
use crate::text::GlyphText;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What a drawing routine returns: any plotters error, boxed.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Image size in pixels (SVG user units).
    fn size(&self) -> (u32, u32);
    /// Draw on `root`, already filled white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Formatter of the tick labels plotters puts on `lo..hi` with at most `n` labels: every label
/// with the same number of decimals, the fewest that show all the ticks exactly (so `0`, `50`,
/// `100` but `0.8`, `1.0`), and a true minus sign.
pub(crate) fn tick_formatter(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    use plotters::coord::ranged1d::Ranged;
    use plotters::coord::types::RangedCoordf64;
    let ticks = RangedCoordf64::from(lo..hi).key_points(n);
    let tol = 1e-9 * (hi - lo).abs().max(f64::MIN_POSITIVE);
    let decimals = (0..=6)
        .find(|&d| {
            let s = 10f64.powi(d as i32);
            ticks
                .iter()
                .all(|&t| ((t * s).round() / s - t).abs() <= tol)
        })
        .unwrap_or(6);
    move |v: &f64| format_tick(*v, decimals)
}

/// `v` with `decimals` decimals; no negative zero; U+2212 as the minus sign.
pub(crate) fn format_tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        Some(rest) => format!("\u{2212}{rest}"),
        None => s,
    }
}

/// `stem` with `.ext` appended (not replacing any dot already in the file name).
pub(crate) fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// A temporary sibling of `target`, hidden, unique within the process, ending in the same
/// extension (the PNG encoder picks its format from the extension).
pub(crate) fn temp_sibling(target: &Path, ext: &str) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = format!(".{name}.tmp-{}-{n}.{ext}", std::process::id());
    target.with_file_name(tmp)
}

fn draw_error(path: &Path, e: impl std::fmt::Display) -> VizError {
    VizError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Render `fig` to `stem.png` and `stem.svg`; returns both paths (PNG first).
pub(crate) fn write_figure<F: Figure>(stem: &Path, fig: &F) -> Result<Vec<PathBuf>, VizError> {
    let png = with_ext(stem, "png");
    let svg = with_ext(stem, "svg");
    if stem.file_name().is_none() {
        return Err(VizError::Input {
            path: png,
            reason: "the figure path has no file name".into(),
        });
    }
    if !font::ensure_registered() {
        return Err(draw_error(
            &png,
            "the embedded DejaVu Sans font could not be loaded",
        ));
    }
    let dir = match stem.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(VizError::Io {
            path: png,
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("directory {} does not exist", dir.display()),
            ),
        });
    }
    let png_tmp = temp_sibling(&png, "png");
    let svg_tmp = temp_sibling(&svg, "svg");
    let result = render_png(fig, &png, &png_tmp)
        .and_then(|()| render_svg(fig, &svg, &svg_tmp))
        .and_then(|()| {
            std::fs::rename(&png_tmp, &png).map_err(|source| VizError::Io {
                path: png.clone(),
                source,
            })?;
            std::fs::rename(&svg_tmp, &svg).map_err(|source| VizError::Io {
                path: svg.clone(),
                source,
            })
        });
    match result {
        Ok(()) => Ok(vec![png, svg]),
        Err(e) => {
            // Best effort: a failed figure leaves nothing behind but what was there before.
            let _ = std::fs::remove_file(&png_tmp);
            let _ = std::fs::remove_file(&svg_tmp);
            Err(e)
        }
    }
}

fn render_png<F: Figure>(fig: &F, path: &Path, tmp: &Path) -> Result<(), VizError> {
    // The backend writes the file on `present` (and, on failure paths, when dropped); the
    // caller removes the temporary file if anything goes wrong.
    let backend = GlyphText::new(BitMapBackend::new(tmp, fig.size()))
        .ok_or_else(|| draw_error(path, "the embedded DejaVu Sans font could not be loaded"))?;
    let root = backend.into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_error(path, e))?;
    fig.draw(&root).map_err(|e| draw_error(path, e))?;
    root.present().map_err(|e| draw_error(path, e))
}

fn render_svg<F: Figure>(fig: &F, path: &Path, tmp: &Path) -> Result<(), VizError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_error(path, e))?;
        fig.draw(&root).map_err(|e| draw_error(path, e))?;
        root.present().map_err(|e| draw_error(path, e))?;
    }
    std::fs::write(tmp, text).map_err(|source| VizError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_share_their_decimals() {
        let f = tick_formatter(0.0, 200.0, 8);
        assert_eq!(
            (f(&0.0), f(&50.0), f(&200.0)),
            ("0".into(), "50".into(), "200".into())
        );
        let f = tick_formatter(0.0, 1.1, 8);
        assert_eq!(
            (f(&0.8), f(&1.0), f(&0.0)),
            ("0.8".into(), "1.0".into(), "0.0".into())
        );
        let f = tick_formatter(-0.3, 1.4, 10);
        assert_eq!(
            (f(&-0.2), f(&0.30000000000000004)),
            ("\u{2212}0.2".into(), "0.3".into())
        );
        assert_eq!(format_tick(-0.0001, 2), "0.00");
        assert_eq!(format_tick(-0.25, 2), "\u{2212}0.25");
    }

    #[test]
    fn extension_is_appended() {
        assert_eq!(
            with_ext(Path::new("out/fig.v2"), "png"),
            PathBuf::from("out/fig.v2.png")
        );
        let t = temp_sibling(Path::new("out/fig.png"), "png");
        assert_eq!(t.parent(), Some(Path::new("out")));
        let name = t.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with(".fig.png.tmp-") && name.ends_with(".png"),
            "{name}"
        );
    }
}
