//! `tonemeter chart`: render time against error (image relative MSE, each diffusor's
//! relative error, each operator's display RMSE) over an spp ladder, against a cached
//! high-spp reference; PNG, SVG and CSV.

use std::path::PathBuf;
use tonemeter::analysis::{chart, plot};
use tonemeter::output::staged::Staged;

#[derive(clap::Args)]
pub struct ChartArgs {
    /// Scene file (glTF/OBJ).
    pub scene: PathBuf,
    /// The spp ladder, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16,32,64")]
    pub spp: Vec<u32>,
    /// Samples per pixel of the reference (cached in --out, keyed by scene and settings).
    #[arg(long, default_value_t = 1024)]
    pub reference_spp: u32,
    /// Image size WxH.
    #[arg(long, value_parser = crate::render_cmd::parse_resolution, default_value = "160x120")]
    pub resolution: (u32, u32),
    /// Diffusor samples per pixel sample.
    #[arg(long, default_value_t = 64)]
    pub diffusor_factor: u32,
    /// Seed of the ladder renders.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Render threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output folder for `<stem>.chart.{png,svg,csv,json}` and the cached reference.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Time to error of two or more render settings instead (`<stem>.time-to-error.{png,svg,csv}`):
    /// each rendered through `tonemeter render` over the ladder and --seeds, against its own
    /// reference; by default guiding off and on.
    #[arg(long)]
    pub time_to_error: bool,
    /// With --time-to-error: a setting to compare, LABEL=FLAGS (render flags, e.g.
    /// "deep=--max-depth 12"); repeatable.
    #[arg(long, requires = "time_to_error")]
    pub variant: Vec<String>,
    /// With --time-to-error: seeds per rung.
    #[arg(long, default_value_t = 4, requires = "time_to_error")]
    pub seeds: u32,
}

pub fn run(args: ChartArgs) -> anyhow::Result<u8> {
    let settings = chart::ChartSettings {
        spp: args.spp.clone(),
        reference_spp: args.reference_spp,
        width: args.resolution.0,
        height: args.resolution.1,
        diffusor_factor: args.diffusor_factor,
        seed: args.seed,
        threads: args.threads,
        operators: crate::all_operators(),
    };
    // A bad ladder is a bad command line (exit 2), found before the scene is read.
    settings
        .validate()
        .map_err(|e| crate::usage(e.to_string()))?;
    let desc = tonemeter::scene::load(&args.scene)?;
    let stem = crate::stem(&args.scene);
    let path = |ext: &str| args.out.join(format!("{stem}.chart.{ext}"));
    let exts = ["png", "svg", "csv", "json"];
    tonemeter::output::staged::check_targets(exts.map(path))?;
    crate::create_output_folder(&args.out)?;
    let result = chart::run(&desc, &args.scene, &settings, &args.out, &mut |spp| {
        eprint!("\rrendering {spp} spp   ")
    })?;
    eprintln!();
    let panels = result.panels();
    // All or nothing: the four files are renamed into place only when all were written.
    let mut staged = Staged::new();
    staged.write_with(&path("png"), |p| plot::write_png(p, &panels, 1600, 700))?;
    staged.write_with(&path("svg"), |p| plot::write_svg(p, &panels, 1600, 700))?;
    staged.write_bytes(&path("csv"), result.csv().as_bytes())?;
    staged.write_bytes(&path("json"), &serde_json::to_vec_pretty(&result)?)?;
    let written = staged.commit()?;

    println!(
        "{}: {}x{} px, reference {} spp ({}; {}), diffusors {} samples per pixel sample",
        args.scene.display(),
        args.resolution.0,
        args.resolution.1,
        args.reference_spp,
        result.reference_path.display(),
        if result.reference_cached {
            "cached".to_string()
        } else {
            format!("rendered in {:.2} s", result.reference_render_s)
        },
        args.diffusor_factor
    );
    println!(
        "reference's own relative MSE (noise floor): {:.3e} (ratio)",
        result.reference_rel_mse_floor
    );
    println!(
        "{:>5} {:>10} {:>24}  {:>22}",
        "spp", "time (s)", "image rel. MSE (ratio)", "median diffusor error"
    );
    for r in &result.rungs {
        let mut d: Vec<f64> = r.diffusor_rel_error.iter().map(|e| e.1.value).collect();
        d.sort_by(f64::total_cmp);
        let med = d.get(d.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "{:>5} {:>10.3} {:>13.4e} ± {:<8.2e}  {:>20.3} %",
            r.spp,
            r.render_s,
            r.image_rel_mse.value,
            r.image_rel_mse.std_error,
            100.0 * med
        );
    }
    match chart::time_to_reach(&result.image_curve(), 0.01) {
        Some(t) => {
            println!("time to reach 1 % image relative MSE: {t:.3} s (interpolated, log-log)")
        }
        None => println!("1 % image relative MSE not reached within the ladder"),
    }
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(0)
}
