//! `tonemeter compare`.

/// Arguments of `tonemeter compare`.
#[derive(clap::Args)]
pub struct CompareArgs {}

/// Run `tonemeter compare`; returns the exit code.
pub fn run(_args: CompareArgs) -> anyhow::Result<u8> {
    anyhow::bail!("compare is not implemented yet")
}
