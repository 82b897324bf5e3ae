//! The committed scenes are exactly what `scripts/make_scenes.py` generates, and they pass
//! its validator (accessor bounds, emitter winding, diffusor placement, light visibility).

#[test]
fn committed_scenes_match_the_generator() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::process::Command::new("python3")
        .arg(format!("{root}/scripts/make_scenes.py"))
        .arg("--check")
        .output()
        .expect("python3 is installed by scripts/setup.sh");
    assert!(
        out.status.success(),
        "make_scenes.py --check failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
