//! `phaseswarm sweep` (not implemented yet).

use anyhow::{Result, bail};

/// Arguments of `phaseswarm sweep`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {}

/// Run `phaseswarm sweep`.
pub fn sweep(_args: SweepArgs) -> Result<()> {
    bail!("`phaseswarm sweep` is not implemented yet")
}

/// Arguments of `phaseswarm merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {}

/// Run `phaseswarm merge`.
pub fn merge(_args: MergeArgs) -> Result<()> {
    bail!("`phaseswarm merge` is not implemented yet")
}

/// Arguments of `phaseswarm study`.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {}

/// Run `phaseswarm study`.
pub fn study(_args: StudyArgs) -> Result<()> {
    bail!("`phaseswarm study` is not implemented yet")
}
