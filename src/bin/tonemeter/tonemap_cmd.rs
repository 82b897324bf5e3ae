//! `tonemeter tonemap`.

/// Arguments of `tonemeter tonemap`.
#[derive(clap::Args)]
pub struct TonemapArgs {}

/// Run `tonemeter tonemap`; returns the exit code.
pub fn run(_args: TonemapArgs) -> anyhow::Result<u8> {
    anyhow::bail!("tonemap is not implemented yet")
}
