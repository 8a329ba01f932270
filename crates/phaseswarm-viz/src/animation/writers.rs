//! The outputs: the animated GIF, a PNG still and raw RGB frames; written through a temporary
//! sibling file and renamed into place.

use super::*;

/// A temporary sibling of the output, removed unless committed.
pub(super) struct TempFile {
    pub(super) tmp: PathBuf,
    pub(super) dest: PathBuf,
    pub(super) done: bool,
}

impl TempFile {
    pub(super) fn new(dest: &Path) -> Result<TempFile, VizError> {
        if dest.file_name().is_none() {
            return Err(VizError::Input {
                path: dest.to_path_buf(),
                reason: "the output path has no file name".into(),
            });
        }
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(VizError::Io {
                path: dest.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("directory {} does not exist", dir.display()),
                ),
            });
        }
        let ext = dest
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_else(|| "tmp".into());
        Ok(TempFile {
            tmp: temp_sibling(dest, &ext),
            dest: dest.to_path_buf(),
            done: false,
        })
    }

    pub(super) fn io(&self, source: std::io::Error) -> VizError {
        VizError::Io {
            path: self.dest.clone(),
            source,
        }
    }

    pub(super) fn create(&self) -> Result<BufWriter<File>, VizError> {
        File::create(&self.tmp)
            .map(|f| BufWriter::with_capacity(1 << 16, f))
            .map_err(|e| self.io(e))
    }

    pub(super) fn commit(mut self, w: BufWriter<File>) -> Result<u64, VizError> {
        let f = w.into_inner().map_err(|e| self.io(e.into_error()))?;
        f.sync_all().ok();
        let bytes = f.metadata().map(|m| m.len()).unwrap_or(0);
        drop(f);
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| self.io(e))?;
        self.done = true;
        Ok(bytes)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

pub(super) fn gif_error(path: &Path, e: gif::EncodingError) -> VizError {
    match e {
        gif::EncodingError::Io(source) => VizError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => VizError::Draw {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

pub(super) fn times_for(
    path: &Path,
    frames: &[Frame],
    opts: &AnimationOptions,
) -> Result<Vec<f64>, VizError> {
    let (first, last) = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => (0.0, 0.0),
    };
    let span = last - first;
    let n = (span * opts.fps / opts.speed).floor() + 2.0;
    if n > MAX_FRAMES as f64 {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!(
                "{span} s of recording at speed {} and {} fps would make about {n:.0} frames, more than {MAX_FRAMES}: raise the speed or lower the frame rate",
                opts.speed, opts.fps
            ),
        });
    }
    Ok(frame_times(first, last, opts.fps, opts.speed))
}

/// Write the recording `frames` of `scenario` as an animated GIF at `path` (looping forever,
/// holding the last frame [`GIF_END_HOLD_CS`] centiseconds). Frame delays are whole centiseconds,
/// alternating so the average matches `opts.fps` (at most [`MAX_GIF_FPS`]).
pub fn write_gif(
    path: &Path,
    scenario: &Scenario,
    frames: &[Frame],
    opts: &AnimationOptions,
) -> Result<AnimationInfo, VizError> {
    if opts.fps > MAX_GIF_FPS {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!(
                "a GIF plays at most {MAX_GIF_FPS} frames per second (its delays are whole centiseconds), got fps {}",
                opts.fps
            ),
        });
    }
    let mut r = Renderer::new(path, scenario, frames, opts)?;
    let times = times_for(path, frames, opts)?;
    let tmp = TempFile::new(path)?;
    let (w, h) = opts.size;
    let mut q = Quantizer::new();
    let mut enc = gif::Encoder::new(tmp.create()?, w as u16, h as u16, &q.flat_palette())
        .map_err(|e| gif_error(path, e))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| gif_error(path, e))?;
    let (wu, hu) = (w as usize, h as usize);
    let mut prev: Vec<u8> = Vec::new();
    let mut cur: Vec<u8> = Vec::with_capacity(wu * hu);
    let mut sub: Vec<u8> = Vec::new();
    let cs = |k: usize| (k as f64 * 100.0 / opts.fps).round() as u64;
    for (k, &t) in times.iter().enumerate() {
        let canvas = r.render(t, true);
        q.quantize(&canvas.px, &mut cur);
        let mut delay = (cs(k + 1) - cs(k)).clamp(2, 65535) as u16;
        if k + 1 == times.len() {
            delay = delay.saturating_add(GIF_END_HOLD_CS);
        }
        let mut frame = gif::Frame {
            delay,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        if k == 0 {
            frame.width = w as u16;
            frame.height = h as u16;
            frame.buffer = Cow::Borrowed(&cur);
        } else {
            // The rectangle that changed; unchanged pixels inside it transparent.
            let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0, usize::MAX, 0);
            for y in 0..hu {
                let (a, b) = (&prev[y * wu..(y + 1) * wu], &cur[y * wu..(y + 1) * wu]);
                if a == b {
                    continue;
                }
                let first = a.iter().zip(b).position(|(p, q)| p != q).unwrap_or(0);
                let last = wu
                    - 1
                    - a.iter()
                        .rev()
                        .zip(b.iter().rev())
                        .position(|(p, q)| p != q)
                        .unwrap_or(0);
                x0 = x0.min(first);
                x1 = x1.max(last);
                y0 = y0.min(y);
                y1 = y;
            }
            sub.clear();
            if x0 == usize::MAX {
                sub.push(0);
                frame.width = 1;
                frame.height = 1;
            } else {
                for y in y0..=y1 {
                    let row = y * wu;
                    sub.extend((x0..=x1).map(|x| {
                        if cur[row + x] == prev[row + x] {
                            0
                        } else {
                            cur[row + x]
                        }
                    }));
                }
                frame.left = x0 as u16;
                frame.top = y0 as u16;
                frame.width = (x1 - x0 + 1) as u16;
                frame.height = (y1 - y0 + 1) as u16;
            }
            frame.transparent = Some(0);
            frame.buffer = Cow::Borrowed(&sub);
        }
        enc.write_frame(&frame).map_err(|e| gif_error(path, e))?;
        std::mem::swap(&mut prev, &mut cur);
    }
    let writer = enc.into_inner().map_err(|e| gif_error(path, e))?;
    let bytes = tmp.commit(writer)?;
    Ok(AnimationInfo {
        frames: times.len(),
        size: opts.size,
        duration: times.len() as f64 / opts.fps,
        bytes,
    })
}

/// Write the animation frame at simulated time `t` (clamped to the recording) as a PNG still
/// at `path`. Relaxed-QP markers are those of the recorded frame nearest to `t`.
pub fn write_png_frame(
    path: &Path,
    scenario: &Scenario,
    frames: &[Frame],
    t: f64,
    opts: &AnimationOptions,
) -> Result<AnimationInfo, VizError> {
    if !t.is_finite() {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!("the time of the frame must be a finite number, got {t}"),
        });
    }
    let mut r = Renderer::new(path, scenario, frames, opts)?;
    let (first, last) = (frames[0].t, frames[frames.len() - 1].t);
    let canvas = r.render(t.clamp(first, last), false);
    let tmp = TempFile::new(path)?;
    let mut file = tmp.create()?;
    let png_error = |e: png::EncodingError| match e {
        png::EncodingError::IoError(source) => VizError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => VizError::Draw {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    };
    {
        let mut enc = png::Encoder::new(&mut file, opts.size.0, opts.size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(png_error)?;
        w.write_image_data(&canvas.px).map_err(png_error)?;
        w.finish().map_err(png_error)?;
    }
    file.flush().map_err(|e| tmp.io(e))?;
    let bytes = tmp.commit(file)?;
    Ok(AnimationInfo {
        frames: 1,
        size: opts.size,
        duration: 0.0,
        bytes,
    })
}

/// Render the animation frame at simulated time `t` (clamped to the recording) in memory, as
/// raw RGB bytes (`width × height × 3`, rows top to bottom) — what [`write_png_frame`] encodes.
pub fn render_rgb_frame(
    scenario: &Scenario,
    frames: &[Frame],
    t: f64,
    opts: &AnimationOptions,
) -> Result<Vec<u8>, VizError> {
    let path = Path::new("<frame>");
    if !t.is_finite() {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!("the time of the frame must be a finite number, got {t}"),
        });
    }
    let mut r = Renderer::new(path, scenario, frames, opts)?;
    let (first, last) = (frames[0].t, frames[frames.len() - 1].t);
    Ok(r.render(t.clamp(first, last), false).px.clone())
}

/// Render every animation frame as raw RGB bytes (`width × height × 3`, rows top to bottom) and
/// hand each to `sink`, in order — for an external video encoder. `video` is the file the frames
/// are for (named in errors). Returns what was rendered (`bytes` 0).
pub fn render_rgb_frames(
    video: &Path,
    scenario: &Scenario,
    frames: &[Frame],
    opts: &AnimationOptions,
    mut sink: impl FnMut(&[u8]) -> std::io::Result<()>,
) -> Result<AnimationInfo, VizError> {
    let mut r = Renderer::new(video, scenario, frames, opts)?;
    let times = times_for(video, frames, opts)?;
    for &t in &times {
        let canvas = r.render(t, true);
        sink(&canvas.px).map_err(|source| VizError::Io {
            path: video.to_path_buf(),
            source,
        })?;
    }
    Ok(AnimationInfo {
        frames: times.len(),
        size: opts.size,
        duration: times.len() as f64 / opts.fps,
        bytes: 0,
    })
}
