//! `phaseswarm bench` (not implemented yet).

use anyhow::{Result, bail};

/// Arguments of `phaseswarm bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {}

/// Run `phaseswarm bench`.
pub fn bench(_args: BenchArgs) -> Result<()> {
    bail!("`phaseswarm bench` is not implemented yet")
}
