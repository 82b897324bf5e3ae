//! `tonemeter render`.

/// Arguments of `tonemeter render`.
#[derive(clap::Args)]
pub struct RenderArgs {}

/// Run `tonemeter render`; returns the exit code.
pub fn run(_args: RenderArgs) -> anyhow::Result<u8> {
    anyhow::bail!("render is not implemented yet")
}
