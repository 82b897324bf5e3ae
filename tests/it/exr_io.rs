//! EXR write/read: round trip, byte stability, foreign files, hostile files, atomicity.

use std::path::{Path, PathBuf};

use exr::prelude::*;
use tonemeter::image::exr as texr;
use tonemeter::image::{DiffusorReading, ImageMeta, RadianceImage, Units};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tonemeter-exr-io-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn sample_image() -> RadianceImage {
    let (w, h) = (7, 5);
    let n = w * h;
    // Values beyond f16's range (65504) and tiny ones: must survive as f32.
    let rgb = (0..n)
        .map(|i| [i as f32 * 1.5, 1.0e5 + i as f32, 1.0e-6 * (i + 1) as f32])
        .collect();
    RadianceImage {
        width: w,
        height: h,
        rgb,
        emitter_fraction: Some((0..n).map(|i| (i % 4) as f32 / 4.0).collect()),
        variance: Some((0..n).map(|i| 0.01 * i as f32).collect()),
        channel_variance: Some(
            (0..n)
                .map(|i| [0.02 * i as f32, 3.0e4 + i as f32, 1.0e-12 * (i + 1) as f32])
                .collect(),
        ),
        meta: ImageMeta {
            units: Units::AbsoluteCdM2,
            spp: Some(64),
            seed: Some(u64::MAX - 7),
            scene: Some("scenes/cornell ü.gltf".into()),
            camera: Some("Camera.001".into()),
            diffusors: vec![DiffusorReading {
                name: "desk".into(),
                position: [0.5, 0.75, -1.0],
                normal: [0.0, 1.0, 0.0],
                illuminance_lux: 512.25,
                std_error_lux: 3.5,
                irradiance_rgb: [500.0, 512.0, 530.0],
                samples: 4096,
                source: "sidecar".into(),
                warning: Some("moved off a surface".into()),
            }],
        },
    }
}

#[test]
fn round_trip_keeps_pixels_and_metadata() {
    let dir = scratch("roundtrip");
    let p = dir.join("a.exr");
    let img = sample_image();
    texr::write(&p, &img).unwrap();
    let back = texr::read(&p).unwrap();
    assert_eq!((back.width, back.height), (img.width, img.height));
    assert_eq!(back.rgb, img.rgb, "f32 RGB must round-trip bit-exactly");
    assert_eq!(back.emitter_fraction, img.emitter_fraction);
    assert_eq!(back.variance, img.variance);
    assert_eq!(back.channel_variance, img.channel_variance);
    assert_eq!(back.meta.units, Units::AbsoluteCdM2);
    assert_eq!(back.meta.spp, Some(64));
    assert_eq!(back.meta.seed, Some(u64::MAX - 7));
    assert_eq!(back.meta.scene.as_deref(), Some("scenes/cornell ü.gltf"));
    assert_eq!(back.meta.camera.as_deref(), Some("Camera.001"));
    assert_eq!(back.meta.diffusors, img.meta.diffusors);

    // The standard attributes are there for other tools.
    let meta = MetaData::read_from_file(&p, false).unwrap();
    let attrs = &meta.headers[0].own_attributes;
    assert_eq!(attrs.white_luminance, Some(1.0));
    assert!(attrs
        .software_name
        .as_ref()
        .unwrap()
        .to_string()
        .starts_with("tonemeter "));
    let names: Vec<String> = meta.headers[0]
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    assert_eq!(
        names,
        [
            "B",
            "G",
            "R",
            "emitter",
            "variance",
            "variance.B",
            "variance.G",
            "variance.R"
        ]
    );
    assert!(meta.headers[0]
        .channels
        .list
        .iter()
        .all(|c| c.sample_type == SampleType::F32));
}

#[test]
fn relative_image_without_optional_channels() {
    let dir = scratch("relative");
    let p = dir.join("r.exr");
    let mut img = RadianceImage::new(3, 2);
    img.rgb[4] = [0.25, 0.5, 2.0];
    texr::write(&p, &img).unwrap();
    let back = texr::read(&p).unwrap();
    assert_eq!(back.meta.units, Units::Relative);
    assert_eq!(back.rgb, img.rgb);
    assert!(back.emitter_fraction.is_none() && back.variance.is_none());
    assert!(back.channel_variance.is_none());
    assert!(back.meta.spp.is_none() && back.meta.seed.is_none() && back.meta.diffusors.is_empty());
    let meta = MetaData::read_from_file(&p, false).unwrap();
    assert_eq!(meta.headers[0].own_attributes.white_luminance, None);
}

#[test]
fn output_is_byte_stable() {
    let dir = scratch("stable");
    // Big enough for many ZIP blocks, so parallel compression would reorder them if it could.
    let (w, h) = (301, 257);
    let mut img = RadianceImage::new(w, h);
    for (i, p) in img.rgb.iter_mut().enumerate() {
        let x = (i as f32 * 0.618).sin();
        *p = [x.abs() * 100.0, (i % 97) as f32, 1.0 / (1 + i) as f32];
    }
    img.variance = Some((0..w * h).map(|i| (i % 13) as f32).collect());
    img.meta.units = Units::AbsoluteCdM2;
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    texr::write(&a, &img).unwrap();
    texr::write(&b, &img).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// Write an EXR with the exr crate directly, as another renderer would.
fn write_foreign(
    path: &Path,
    layer_name: Option<&str>,
    channels: Vec<AnyChannel<FlatSamples>>,
    size: (usize, usize),
    white: Option<f32>,
) {
    let mut attrs = match layer_name {
        Some(n) => LayerAttributes::named(n),
        None => LayerAttributes::default(),
    };
    attrs.white_luminance = white;
    let layer = Layer::new(
        size,
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

fn f16s(v: &[f32]) -> FlatSamples {
    FlatSamples::F16(v.iter().map(|&x| f16::from_f32(x)).collect())
}

#[test]
fn blender_style_f16_layer_reads_relative() {
    let dir = scratch("blender");
    let p = dir.join("blender.exr");
    let r = [0.5f32, 1.0, 2.0, 4.0];
    let g = [0.25f32, 0.125, 8.0, 16.0];
    let b = [1.0f32, 3.0, 5.0, 7.0];
    // A distractor pass in the same part, sorted before Combined: must not be picked.
    let chans = vec![
        AnyChannel::new("ViewLayer.Combined.R", f16s(&r)),
        AnyChannel::new("ViewLayer.Combined.G", f16s(&g)),
        AnyChannel::new("ViewLayer.Combined.B", f16s(&b)),
        AnyChannel::new("ViewLayer.Combined.A", f16s(&[1.0; 4])),
        AnyChannel::new("ViewLayer.AO.R", f16s(&[9.0; 4])),
        AnyChannel::new("ViewLayer.AO.G", f16s(&[9.0; 4])),
        AnyChannel::new("ViewLayer.AO.B", f16s(&[9.0; 4])),
    ];
    write_foreign(&p, None, chans, (2, 2), None);
    let img = texr::read(&p).unwrap();
    assert_eq!(img.meta.units, Units::Relative);
    assert_eq!((img.width, img.height), (2, 2));
    for i in 0..4 {
        assert_eq!(img.rgb[i], [r[i], g[i], b[i]]);
    }
    assert!(img.meta.spp.is_none() && img.variance.is_none());
}

#[test]
fn white_luminance_makes_values_absolute() {
    let dir = scratch("white");
    let p = dir.join("w.exr");
    let chans = vec![
        AnyChannel::new("R", FlatSamples::F32(vec![1.0, 2.0, 3.0])),
        AnyChannel::new("G", FlatSamples::F32(vec![4.0, 5.0, 6.0])),
        AnyChannel::new("B", FlatSamples::U32(vec![7, 8, 9])),
    ];
    write_foreign(&p, Some("rgba"), chans, (3, 1), Some(2.0));
    let img = texr::read(&p).unwrap();
    assert_eq!(img.meta.units, Units::AbsoluteCdM2);
    assert_eq!(
        img.rgb,
        vec![[2.0, 8.0, 14.0], [4.0, 10.0, 16.0], [6.0, 12.0, 18.0]]
    );
}

#[test]
fn luminance_only_reads_as_grey() {
    let dir = scratch("grey");
    let p = dir.join("y.exr");
    write_foreign(
        &p,
        None,
        vec![AnyChannel::new("Y", FlatSamples::F32(vec![0.5, 7.0]))],
        (2, 1),
        None,
    );
    let img = texr::read(&p).unwrap();
    assert_eq!(img.rgb, vec![[0.5; 3], [7.0; 3]]);
}

#[test]
fn no_colour_channels_lists_what_was_found() {
    let dir = scratch("noRGB");
    let p = dir.join("az.exr");
    let chans = vec![
        AnyChannel::new("A", FlatSamples::F32(vec![1.0; 4])),
        AnyChannel::new("Z", FlatSamples::F32(vec![2.0; 4])),
    ];
    write_foreign(&p, None, chans, (2, 2), None);
    let msg = texr::read(&p).unwrap_err().to_string();
    assert!(msg.contains("az.exr"), "{msg}");
    assert!(msg.contains("found: A, Z"), "{msg}");
}

#[test]
fn truncated_and_random_files_are_errors_not_panics() {
    let dir = scratch("broken");
    let good = dir.join("good.exr");
    let mut img = RadianceImage::new(64, 64);
    img.rgb
        .iter_mut()
        .enumerate()
        .for_each(|(i, p)| *p = [i as f32; 3]);
    texr::write(&good, &img).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    for cut in [4, 20, bytes.len() / 3, bytes.len() / 2, bytes.len() - 10] {
        let p = dir.join(format!("cut{cut}.exr"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert!(
            texr::read(&p).is_err(),
            "truncated at {cut} of {} bytes read without error",
            bytes.len()
        );
    }
    // Random bytes, with and without a valid magic number in front.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut noise = |n: usize| -> Vec<u8> {
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                state as u8
            })
            .collect()
    };
    for (i, with_magic) in [(0, false), (1, true), (2, true)] {
        let mut b = if with_magic {
            bytes[..8].to_vec()
        } else {
            Vec::new()
        };
        b.extend(noise(4096));
        let p = dir.join(format!("noise{i}.exr"));
        std::fs::write(&p, &b).unwrap();
        assert!(texr::read(&p).is_err());
    }
    // Flipped bytes inside the compressed pixel data: error or garbage pixels, never a panic.
    let mut corrupt = bytes.clone();
    let n = corrupt.len();
    for k in (n / 2..n).step_by(97) {
        corrupt[k] ^= 0xA5;
    }
    let p = dir.join("corrupt.exr");
    std::fs::write(&p, &corrupt).unwrap();
    let _ = texr::read(&p);
    assert!(texr::read(&dir.join("missing.exr")).is_err());
}

#[test]
fn huge_declared_data_window_is_refused_before_allocation() {
    let dir = scratch("huge");
    let p = dir.join("huge.exr");
    texr::write(&p, &RadianceImage::new(4, 4)).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    // Attribute layout: name\0 type\0 size(i32) value. box2i = xMin, yMin, xMax, yMax (i32 LE).
    let key = b"dataWindow\0box2i\0";
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("dataWindow attribute")
        + key.len();
    assert_eq!(&bytes[at..at + 4], &16i32.to_le_bytes());
    let v = at + 4;
    let big = (1i32 << 20) - 1; // 2^20 × 2^20 pixels = 2^40, far above MAX_PIXELS (2^28)
    bytes[v + 8..v + 12].copy_from_slice(&big.to_le_bytes());
    bytes[v + 12..v + 16].copy_from_slice(&big.to_le_bytes());
    std::fs::write(&p, &bytes).unwrap();
    let msg = texr::read(&p).unwrap_err().to_string();
    assert!(msg.contains(&texr::MAX_PIXELS.to_string()), "{msg}");
    assert!(msg.contains("1048576×1048576"), "{msg}");
}

#[test]
fn failed_write_keeps_existing_file() {
    let dir = scratch("atomic");
    let p = dir.join("keep.exr");
    let good = sample_image();
    texr::write(&p, &good).unwrap();
    let before = std::fs::read(&p).unwrap();

    let mut bad = good.clone();
    bad.rgb.pop();
    let e = texr::write(&p, &bad).unwrap_err().to_string();
    assert!(
        e.contains("rgb buffer has 34 values for a 7×5 image"),
        "{e}"
    );
    let mut bad = good.clone();
    bad.variance.as_mut().unwrap().push(1.0);
    assert!(texr::write(&p, &bad).is_err());
    assert!(texr::write(&p, &RadianceImage::new(0, 3)).is_err());
    assert_eq!(std::fs::read(&p).unwrap(), before);

    // A failure inside the encoder (target folder missing) leaves no temp file behind.
    let missing = dir.join("no-such-dir").join("x.exr");
    assert!(texr::write(&missing, &good).is_err());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, vec![std::ffi::OsString::from("keep.exr")]);
}
