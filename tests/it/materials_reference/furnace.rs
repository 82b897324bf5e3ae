//! MTL as MTL means it: a closed Lambertian OBJ box seen from inside reads the furnace's
//! closed form, loaded through the OBJ loader.

use super::*;

/// Albedo and emitted luminance of the box's walls (MTL `Kd`, `Ke`).
const FURNACE_ALBEDO: f64 = 0.5;
const FURNACE_LE: f64 = 10.0;

/// Write a closed box [−1, 1]³ whose faces face inwards as `box.obj` + `box.mtl` (`Kd 0.5`,
/// `Ke 10`, then `ks_line`) + `box.toml` (camera inside, diffusors on the walls and in the
/// middle, render settings); return the sidecar's path.
fn write_obj_furnace(name: &str, ks_line: &str) -> std::path::PathBuf {
    use std::fmt::Write;
    let dir = scratch_dir(name);
    let walls = inward_box([-1.0; 3], [1.0; 3]);
    let mut obj = String::from("mtllib box.mtl\no box\nusemtl wall\n");
    for (_, quad) in &walls {
        for p in quad {
            writeln!(obj, "v {} {} {}", p.x, p.y, p.z).unwrap();
        }
    }
    for k in 0..walls.len() {
        let b = 4 * k + 1;
        writeln!(obj, "f {} {} {} {}", b, b + 1, b + 2, b + 3).unwrap();
    }
    std::fs::write(dir.join("box.obj"), obj).unwrap();
    let (rho, le) = (FURNACE_ALBEDO, FURNACE_LE);
    std::fs::write(
        dir.join("box.mtl"),
        format!("newmtl wall\nKd {rho} {rho} {rho}\n{ks_line}Ke {le} {le} {le}\n"),
    )
    .unwrap();
    let toml = r#"geometry = "box.obj"

[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -1.0]
yfov_deg = 90.0

[render]
spp = 256
resolution = [32, 32]
max_depth = 1000

[[diffusor]]
name = "floor"
position = [0.2, -0.999, 0.1]
normal = [0.0, 1.0, 0.0]

[[diffusor]]
name = "right_wall"
position = [0.999, 0.3, -0.2]
normal = [-1.0, 0.0, 0.0]

[[diffusor]]
name = "centre_tilted"
position = [0.0, 0.0, 0.0]
normal = [0.3, 1.0, -0.2]
"#;
    let path = dir.join("box.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// Closed form: every radiance is Le/(1 − ρ), every illuminance π times that; the image
/// mean and each diffusor within 0.5 % (and 3 standard errors).
fn check_obj_furnace(name: &str, ks_line: &str) {
    let sidecar = write_obj_furnace(name, ks_line);
    let desc = load_clean(&sidecar);
    let _ = std::fs::remove_dir_all(sidecar.parent().expect("scratch folder"));
    let hints = &desc.hints;
    let (width, height) = hints.resolution.expect("[render] resolution");
    let s = RenderSettings {
        spp: hints.spp.expect("[render] spp"),
        width,
        height,
        max_depth: hints.max_depth.expect("[render] max_depth"),
        diffusor_spp: 1 << 18,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).expect("render");
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    let l = FURNACE_LE / (1.0 - FURNACE_ALBEDO);
    let (mean, se) = image_mean(&out.image);
    let mut rows = vec![Row {
        what: "image mean",
        unit: "cd/m²",
        reference: l,
        quadrature_error: None,
        render: mean,
        se,
    }];
    assert_eq!(out.diffusors.len(), 3);
    for d in &out.diffusors {
        rows.push(Row {
            what: match d.name.as_str() {
                "floor" => "diffusor 'floor'",
                "right_wall" => "diffusor 'right_wall'",
                _ => "diffusor 'centre_tilted'",
            },
            unit: "lux",
            reference: PI * l,
            quadrature_error: None,
            render: d.illuminance_lux,
            se: d.std_error_lux,
        });
    }
    let ks = if ks_line.is_empty() {
        "no Ks line"
    } else {
        ks_line.trim()
    };
    print_table(
        &format!("OBJ furnace '{name}' (Kd 0.5, Ke 10, {ks}): closed form"),
        &rows,
    );
    for r in &rows {
        assert_close(
            &format!("{name}: {}", r.what),
            r.render,
            r.se,
            r.reference,
            0.005,
        );
    }
}

#[test]
fn obj_furnace_ks_zero_is_lambertian() {
    check_obj_furnace("furnace-ks0", "Ks 0 0 0\n");
}

#[test]
fn obj_furnace_without_ks_is_lambertian() {
    check_obj_furnace("furnace-no-ks", "");
}
