//! `phaseswarm animate` (not implemented yet).

use anyhow::{Result, bail};

/// Arguments of `phaseswarm animate`.
#[derive(clap::Args, Debug)]
pub struct AnimateArgs {}

/// Run `phaseswarm animate`.
pub fn animate(_args: AnimateArgs) -> Result<()> {
    bail!("`phaseswarm animate` is not implemented yet")
}
