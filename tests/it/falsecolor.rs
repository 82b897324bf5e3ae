//! `tonemeter falsecolor`: the colours in the picture, the legend's boxes and the legend's
//! numbers agree exactly at every step boundary, for luminance and illuminance images.

use crate::common::scratch_dir;
use std::path::Path;
use std::process::Command;
use tonemeter::image::{exr, RadianceImage, Units};

/// A grey image (R = G = B, so the luminance is the value) with one value per pixel.
fn write_grey_exr(path: &Path, width: usize, values: &[f32], units: Units) {
    let height = values.len() / width;
    let mut img = RadianceImage::new(width, height);
    for (p, &v) in img.rgb.iter_mut().zip(values) {
        *p = [v; 3];
    }
    img.meta.units = units;
    exr::write(path, &img).unwrap();
}

fn falsecolor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("falsecolor")
        .args(args)
        .output()
        .unwrap()
}

/// The legend lines of stdout: (colour, the numbers in its range), highest step first.
fn legend_lines(stdout: &str) -> Vec<([u8; 3], Vec<f64>)> {
    stdout
        .lines()
        .filter_map(|l| l.trim().strip_prefix('#'))
        .map(|l| {
            let hex = &l[..6];
            let c = [0, 2, 4].map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap());
            let numbers = l[6..]
                .split_whitespace()
                .filter_map(|w| w.parse::<f64>().ok())
                .collect();
            (c, numbers)
        })
        .collect()
}

/// Runs of colour down one column of the legend (white background and black ticks skipped).
fn legend_box_colours(png: &image::RgbImage, column: u32) -> Vec<[u8; 3]> {
    let mut runs: Vec<[u8; 3]> = Vec::new();
    for y in 0..png.height() {
        let c = png.get_pixel(column, y).0;
        if c == [255, 255, 255] || c == [0, 0, 0] {
            continue;
        }
        if runs.last() != Some(&c) {
            runs.push(c);
        }
    }
    runs
}

#[test]
fn log_scale_colours_match_the_legend_at_every_boundary() {
    let dir = scratch_dir("falsecolor_log");
    // Scale 1 to 10⁴ cd/m² in 8 steps: boundaries 10^(k/2), from the definition of a
    // logarithmic scale, not from the program.
    let steps = 8usize;
    let boundary = |k: usize| 10f64.powf(4.0 * k as f64 / steps as f64);
    let mut values = Vec::new();
    let mut expected_step = Vec::new();
    for k in 1..steps {
        for (f, below) in [(1.0 - 1e-4, true), (1.0 + 1e-4, false)] {
            values.push((boundary(k) * f) as f32);
            expected_step.push(if below { k - 1 } else { k });
        }
    }
    for (v, k) in [
        (0.0, 0),
        (0.5, 0),
        (2e4, steps - 1),
        (1e4 * 0.999, steps - 1),
    ] {
        values.push(v as f32);
        expected_step.push(k);
    }
    let width = 4;
    while values.len() % width != 0 {
        values.push(3.0);
        expected_step.push(0);
    }
    let exr_path = dir.join("bands.exr");
    write_grey_exr(&exr_path, width, &values, Units::AbsoluteCdM2);
    let png_path = dir.join("out").join("bands.falsecolor.png");
    let out = falsecolor(&[
        exr_path.to_str().unwrap(),
        "-o",
        png_path.to_str().unwrap(),
        "--min",
        "1",
        "--max",
        "10000",
        "--steps",
        "8",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("cd/m²"), "{stdout}");

    let legend = legend_lines(&stdout);
    assert_eq!(legend.len(), steps, "{stdout}");
    // The printed ranges are the boundaries (three significant digits).
    for (i, (_, numbers)) in legend.iter().enumerate() {
        let k = steps - 1 - i;
        let expect: Vec<f64> = match k {
            0 => vec![boundary(1)],
            k if k == steps - 1 => vec![boundary(k)],
            k => vec![boundary(k), boundary(k + 1)],
        };
        assert_eq!(numbers.len(), expect.len(), "step {k}: {stdout}");
        for (n, e) in numbers.iter().zip(&expect) {
            assert!(
                (n / e - 1.0).abs() < 5e-3,
                "step {k}: printed {n}, boundary {e}"
            );
        }
    }
    // Highest step first in the text and on top in the picture; all colours distinct.
    let colour_of_step = |k: usize| legend[steps - 1 - k].0;

    let png = image::open(&png_path).unwrap().to_rgb8();
    assert_eq!(
        png.width() as usize,
        width + tonemeter::output::falsecolor::LEGEND_WIDTH
    );
    let (bx0, bx1) = tonemeter::output::falsecolor::LEGEND_BOX_COLUMNS;
    let boxes = legend_box_colours(&png, (width + (bx0 + bx1) / 2) as u32);
    let text_colours: Vec<[u8; 3]> = legend.iter().map(|l| l.0).collect();
    assert_eq!(boxes, text_colours, "legend boxes vs the printed legend");

    let height = values.len() / width;
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            let got = png.get_pixel(x as u32, y as u32).0;
            assert_eq!(
                got,
                colour_of_step(expected_step[i]),
                "pixel {i} ({} cd/m²) should be in step {}",
                values[i],
                expected_step[i]
            );
        }
    }
}

#[test]
fn illuminance_images_linear_scale_and_refusals() {
    let dir = scratch_dir("falsecolor_lux");
    // 5 to 980 lx, off the step boundaries (a grey pixel's luminance is its value only to
    // rounding).
    let values: Vec<f32> = (0..40).map(|i| i as f32 * 25.0 + 5.0).collect();
    let exr_path = dir.join("lux.exr");
    write_grey_exr(&exr_path, 8, &values, Units::IlluminanceLux);
    let png_path = dir.join("lux.png");
    let out = falsecolor(&[
        exr_path.to_str().unwrap(),
        "-o",
        png_path.to_str().unwrap(),
        "--scale",
        "linear",
        "--min",
        "0",
        "--max",
        "1000",
        "--steps",
        "4",
        "--contours",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("illuminance") && stdout.contains(" lx"),
        "{stdout}"
    );
    let legend = legend_lines(&stdout);
    assert_eq!(legend.len(), 4);
    // 250 lx steps; pixel (x, y) holds 25·(8y + x) + 5 lx.
    let png = image::open(&png_path).unwrap().to_rgb8();
    let (x, y) = (1u32, 1u32); // 230 lx (step 0), right 255 lx (step 1) → contour
    assert_eq!(
        png.get_pixel(x, y).0,
        [0, 0, 0],
        "contour where the step changes"
    );
    let (x, y) = (4u32, 1u32); // 305 lx, right 330 lx, below 505 lx (step 2) → contour
    assert_eq!(png.get_pixel(x, y).0, [0, 0, 0]);
    let (x, y) = (4u32, 0u32); // 105 lx, right 130 lx, below 305 lx → contour
    assert_eq!(png.get_pixel(x, y).0, [0, 0, 0]);
    let (x, y) = (3u32, 4u32); // 880 lx, right 905 lx, bottom edge → step 3, no contour
    assert_eq!(png.get_pixel(x, y).0, legend[0].0);

    // A relative image is refused, and nothing is written.
    let rel = dir.join("relative.exr");
    write_grey_exr(&rel, 8, &values, Units::Relative);
    let none = dir.join("none.png");
    let out = falsecolor(&[rel.to_str().unwrap(), "-o", none.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("relative units"), "{stderr}");
    assert!(!none.exists());
    // A log scale down to zero is refused.
    let out = falsecolor(&[
        exr_path.to_str().unwrap(),
        "-o",
        none.to_str().unwrap(),
        "--min",
        "0",
    ]);
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("min > 0"));
    assert!(!none.exists());
}

#[test]
fn a_closed_stdout_ends_the_command_without_a_panic() {
    let dir = scratch_dir("falsecolor_pipe");
    let exr_path = dir.join("grey.exr");
    let values: Vec<f32> = (1..=64).map(|i| i as f32).collect();
    write_grey_exr(&exr_path, 8, &values, Units::AbsoluteCdM2);
    let mut child = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("falsecolor")
        .arg(&exr_path)
        .arg("-o")
        .arg(dir.join("grey.png"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away, as `| head -0` would
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
}
