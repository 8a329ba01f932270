//! `phaseswarm export RUN_DIR --format mcap`: a run directory as an MCAP file for Foxglove
//! (`--profile foxglove`, the default: JSON with the Foxglove schemas) or for ROS 2 tools
//! (`--profile ros2`: CDR `visualization_msgs/msg/MarkerArray` and `geometry_msgs/msg/PoseArray`).
//! The file is written by [`phaseswarm_viz::export::export_mcap`].

use anyhow::Result;
use phaseswarm_viz::mcap::Profile;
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
    let (report, bytes) = phaseswarm_viz::export::export_mcap(&args.run_dir, &out, profile)?;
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
