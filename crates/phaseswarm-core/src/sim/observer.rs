//! Where a run's recorded outputs go: the [`Observer`] trait, `()` (discard) and the in-memory
//! [`Recorder`].

use crate::record::{Frame, SeriesRow};

/// Receives the recorded outputs of a run.
pub trait Observer {
    /// Whether [`Observer::record`] wants the per-robot frame (building it costs a copy).
    fn wants_frames(&self) -> bool {
        true
    }
    /// Called at step 0, every `output_every` steps, and at the last step.
    fn record(&mut self, row: &SeriesRow, frame: Option<&Frame>);
}

/// Discards everything.
impl Observer for () {
    fn wants_frames(&self) -> bool {
        false
    }
    fn record(&mut self, _: &SeriesRow, _: Option<&Frame>) {}
}

/// Keeps outputs in memory.
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    /// Whether frames are kept.
    pub keep_frames: bool,
    /// Series rows at the output interval.
    pub series: Vec<SeriesRow>,
    /// Frames at the output interval (if kept).
    pub frames: Vec<Frame>,
}

impl Recorder {
    /// A recorder that keeps series rows, and frames when `keep_frames`.
    pub fn new(keep_frames: bool) -> Self {
        Recorder {
            keep_frames,
            ..Default::default()
        }
    }
}

impl Observer for Recorder {
    fn wants_frames(&self) -> bool {
        self.keep_frames
    }
    fn record(&mut self, row: &SeriesRow, frame: Option<&Frame>) {
        self.series.push(*row);
        if let Some(f) = frame {
            self.frames.push(f.clone());
        }
    }
}
