//! `phaseswarm export RUN_DIR --format mcap`: a run directory as an MCAP file for Foxglove
//! (`--profile foxglove`, the default: JSON with the Foxglove schemas) or for ROS 2 tools
//! (`--profile ros2`: CDR `visualization_msgs/msg/MarkerArray` and `geometry_msgs/msg/PoseArray`).
//! The messages are built by `phaseswarm_viz::mcap`; the file is written under a temporary name
//! and renamed into place when complete.

use anyhow::{Context, Result};
use phaseswarm_runs::atomic::Partial;
use phaseswarm_runs::rundir::{FrameSelection, RunDir};
use phaseswarm_viz::mcap::{self as mcap_export, Profile, Recording};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

/// File formats `export` writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// MCAP (mcap.dev), the default storage of ROS 2 bags, opened by Foxglove.
    Mcap,
}

/// The schemas and encoding of an MCAP file.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfileArg {
    /// JSON messages with the Foxglove schemas (SceneUpdate, PosesInFrame, FrameTransform).
    Foxglove,
    /// CDR messages with ROS 2 definitions (MarkerArray, PoseArray), for `ros2 bag play` and RViz.
    Ros2,
}

/// Arguments of `phaseswarm export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// Run directory (as written by `phaseswarm run --out DIR`, with trajectories.csv).
    pub run_dir: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Mcap)]
    pub format: Format,
    /// Schemas and encoding: foxglove (JSON) or ros2 (CDR).
    #[arg(long, value_enum, default_value_t = ProfileArg::Foxglove)]
    pub profile: ProfileArg,
    /// Output file (default: RUN_DIR/foxglove.mcap or RUN_DIR/ros2.mcap).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run `phaseswarm export`.
pub fn export(args: ExportArgs) -> Result<()> {
    let Format::Mcap = args.format;
    let profile = match args.profile {
        ProfileArg::Foxglove => Profile::Foxglove,
        ProfileArg::Ros2 => Profile::Ros2,
    };
    let out = args
        .out
        .unwrap_or_else(|| args.run_dir.join(format!("{}.mcap", profile.name())));
    let run = RunDir::open(&args.run_dir)?;
    phaseswarm_runs::outdir::check_output_file(&out)?;
    let frames = run.read_frames(&FrameSelection::default())?;
    let series = run.read_series()?;
    let mut metadata = BTreeMap::new();
    if let Some(obj) = run.json.as_object() {
        for (k, v) in obj {
            let text = match v {
                serde_json::Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            metadata.insert(k.clone(), text);
        }
    }
    let rec = Recording {
        scenario: &run.scenario,
        frames: &frames,
        series: &series,
        metadata: &metadata,
    };
    let partial = Partial::new(&out)?;
    let file = std::fs::File::create(partial.path())
        .with_context(|| format!("cannot create {}", partial.path().display()))?;
    let mut w = std::io::BufWriter::new(file);
    let report = mcap_export::write_mcap(&mut w, &rec, profile)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.run_dir.display()))?;
    w.flush()
        .with_context(|| format!("cannot write {}", partial.path().display()))?;
    drop(w);
    partial.commit()?;
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    let topics: Vec<String> = report
        .topics
        .iter()
        .map(|(t, n)| format!("{t} {n}"))
        .collect();
    say!(
        "wrote {} ({:.2} MB, profile {}): {} messages ({})",
        out.display(),
        bytes as f64 / 1e6,
        profile.name(),
        report.messages,
        topics.join(", ")
    );
    Ok(())
}
