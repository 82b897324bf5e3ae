//! End-to-end: `tonemeter tonemap` on a small EXR (written here) — PNGs, sheet, errors.

use std::process::Command;

fn exr(path: &std::path::Path, f: impl Fn(usize, usize) -> (f32, f32, f32) + Sync) {
    exr::prelude::write_rgb_file(path, 64, 48, f).unwrap();
}

#[test]
fn tonemap_cli() {
    let dir = std::env::temp_dir().join(format!("tonemeter-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("in.exr");
    exr(&input, |x, y| {
        let l = 0.5 + (x * y) as f32 * 0.3 + if x < 10 { 5000.0 } else { 0.0 };
        (l, l * 0.9, l * 0.7)
    });
    let diff = dir.join("d.json");
    std::fs::write(
        &diff,
        r#"{"diffusors": [{"illuminance_lux": 300.0}, {"illuminance_lux": 500.0}]}"#,
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_tonemeter");
    let out = dir.join("out.png");
    let r = Command::new(bin)
        .args([
            "tonemap",
            input.to_str().unwrap(),
            "--op",
            "all",
            "--assume-absolute",
            "--sheet",
            "--bracket",
            "--diffusors",
        ])
        .arg(&diff)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{so}\n{}",
        String::from_utf8_lossy(&r.stderr)
    );
    for name in tonemeter::tonemap::ALL_OPERATOR_NAMES {
        assert!(dir.join(format!("out.{name}.png")).exists(), "{name}");
    }
    for s in ["sheet", "histogram", "bracket"] {
        assert!(dir.join(format!("out.{s}.png")).exists(), "{s}");
    }
    assert!(so.contains("cd/m²") && so.contains("lux"));
    // Errors: unknown op (lists the valid names; a bad command line, exit 2), relative units
    // for ward94 (exit 1), no panic.
    let r = Command::new(bin)
        .args(["tonemap", input.to_str().unwrap(), "--op", "nope", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let se = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        se.contains("ferwerda96") && !se.contains("panicked"),
        "{se}"
    );
    let r = Command::new(bin)
        .args(["tonemap", input.to_str().unwrap(), "--op", "ward94", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let se = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1));
    assert!(se.contains("--units-scale"), "{se}");
    let black = dir.join("black.exr");
    exr(&black, |_, _| (0.0, 0.0, 0.0));
    let r = Command::new(bin)
        .args(["tonemap", black.to_str().unwrap(), "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("black"));
    if std::env::var_os("TONEMAP_CLI_KEEP").is_none() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
