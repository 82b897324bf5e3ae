//! Diffusor JSON (`tonemap --diffusors FILE`) → `meter::parse_diffusor_json`, then the
//! statistics' median the tonemap command computes from it.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(lux) = tonemeter::meter::parse_diffusor_json(std::path::Path::new("d.json"), data) {
        assert!(lux.iter().all(|x| x.is_finite() && *x >= 0.0));
        let mut img = tonemeter::image::RadianceImage::new(2, 1);
        img.rgb[0] = [1.0, 1.0, 1.0];
        let opts = tonemeter::tonemap::StatsOptions {
            diffusors_lux: Some(lux),
            ..Default::default()
        };
        let _ = tonemeter::tonemap::ImageStats::from_image_with(&img, &opts);
    }
});
