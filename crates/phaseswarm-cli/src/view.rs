//! `phaseswarm view` (not implemented yet).

use anyhow::{Result, bail};

/// Arguments of `phaseswarm view`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {}

/// Run `phaseswarm view`.
pub fn view(_args: ViewArgs) -> Result<()> {
    bail!("`phaseswarm view` is not implemented yet")
}
