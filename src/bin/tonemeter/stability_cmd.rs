//! `tonemeter stability`: how much each operator's scalefactor / curve parameters and mean
//! display value vary across seeds at each spp (table on stdout, JSON and chart PNG).

use std::path::PathBuf;
use tonemeter::analysis::{plot, stability};
use tonemeter::output::staged::Staged;

#[derive(clap::Args)]
pub struct StabilityArgs {
    /// Scene file (glTF/OBJ).
    pub scene: PathBuf,
    /// Samples per pixel, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1,4,16,64")]
    pub spp: Vec<u32>,
    /// Seeds per spp.
    #[arg(long, default_value_t = 8)]
    pub seeds: u32,
    /// Image size WxH.
    #[arg(long, value_parser = crate::render_cmd::parse_resolution, default_value = "160x120")]
    pub resolution: (u32, u32),
    /// Samples per diffusor (the same at every spp).
    #[arg(long, default_value_t = 8192)]
    pub diffusor_spp: u32,
    /// Render threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output folder for `<stem>.stability.json` and `<stem>.stability.png`.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

pub fn run(args: StabilityArgs) -> anyhow::Result<u8> {
    let settings = stability::StabilitySettings {
        spp: args.spp.clone(),
        seeds: args.seeds,
        width: args.resolution.0,
        height: args.resolution.1,
        diffusor_spp: args.diffusor_spp,
        threads: args.threads,
        operators: crate::all_operators(),
    };
    // Too few seeds or an spp of 0 is a bad command line (exit 2), found before the scene is read.
    settings
        .validate()
        .map_err(|e| crate::usage(e.to_string()))?;
    let desc = tonemeter::scene::load(&args.scene)?;
    let stem = crate::stem(&args.scene);
    let json = args.out.join(format!("{stem}.stability.json"));
    let png = args.out.join(format!("{stem}.stability.png"));
    tonemeter::output::staged::check_targets([&json, &png])?;
    let result = stability::run(&desc, &settings, &mut |spp, seed| {
        eprint!("\rrendering {spp} spp, seed {seed}/{}   ", args.seeds)
    })?;
    eprintln!();
    crate::create_output_folder(&args.out)?;
    // All or nothing: both files are renamed into place only when both were written.
    let mut staged = Staged::new();
    staged.write_bytes(&json, &serde_json::to_vec_pretty(&result)?)?;
    staged.write_with(&png, |p| {
        plot::write_png(p, &stability::panels(&result), 1600, 650)
    })?;
    let written = staged.commit()?;

    println!(
        "{}: {}x{} px, {} seeds per spp, {} diffusor samples; CV = sd/mean across seeds (ratio), ± its standard error",
        args.scene.display(),
        args.resolution.0,
        args.resolution.1,
        args.seeds,
        args.diffusor_spp
    );
    println!(
        "{:<24} {:>5}  {:<9} {:>13} {:<12} {:>18}  {:>18}",
        "operator", "spp", "parameter", "mean", "unit", "CV parameter", "CV mean display"
    );
    for r in &result.rows {
        println!(
            "{:<24} {:>5}  {:<9} {:>13.5e} {:<12} {:>9.4} ± {:<6.4}  {:>9.4} ± {:<6.4}",
            r.operator,
            r.spp,
            r.parameter,
            r.parameter_spread.mean,
            r.parameter_unit,
            r.parameter_spread.cv,
            r.parameter_spread.cv_std_error,
            r.mean_display_spread.cv,
            r.mean_display_spread.cv_std_error
        );
    }
    for (n, e) in &result.skipped {
        println!("skipped {n}: {e}");
    }
    println!("total render time {:.2} s", result.render_time_s);
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(0)
}
