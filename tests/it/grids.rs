//! Sensor grids and point files through the files and the CLI a lighting study uses: a
//! sidecar `[[grid]]` under a point light against the inverse-square law, a glTF
//! `extras.diffusor_grid` on a rotated, scaled node against the transform written out, a
//! point file with comments, CRLF and a bad line (and on stdin), the CSV and the report's
//! grid figures, and the message when a target relative error is not reached.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use glam::DVec3;
use serde_json::{json, Value};

use crate::common::{scratch_dir, Gltf, Pbr, View};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_tonemeter")
}

fn render(scene: &Path, out: &Path, extra: &[&str], stdin: Option<&str>) -> Output {
    let mut cmd = Command::new(bin());
    cmd.arg("render")
        .arg(scene)
        .args(["--spp", "2", "--resolution", "32x24", "--threads", "2"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("run tonemeter");
    let mut pipe = child.stdin.take().unwrap();
    if let Some(text) = stdin {
        pipe.write_all(text.as_bytes()).unwrap();
    }
    drop(pipe);
    child.wait_with_output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "stdout:\n{}\nstderr:\n{}",
        text(&o.stdout),
        text(&o.stderr)
    );
}

const LIGHT: [f64; 3] = [0.3, 2.0, -0.2];
const INTENSITY_CD: f64 = 150.0;

/// A 4 m Lambertian floor (roughness 1, metallic 0, specularFactor 0) under a point light,
/// written as `plane.gltf` into `dir`.
fn lit_plane(dir: &Path) -> PathBuf {
    let mut g = Gltf::default();
    let mat = g.material(&Pbr::lambert("floor", 0.5));
    g.floor_plane(2.0, mat);
    g.point_light("bulb", LIGHT, INTENSITY_CD);
    g.camera(
        "above",
        &View::look_at([0.0, 3.0, 2.5], [0.0, 0.0, 0.0], 50.0),
    );
    g.write(dir, "plane.gltf").unwrap()
}

/// The closed form of an up-facing receiver at `p` under the point light: I cos θ / d².
fn inverse_square_lux(p: DVec3) -> f64 {
    let to_light = DVec3::from(LIGHT) - p;
    let d2 = to_light.length_squared();
    INTENSITY_CD * (to_light.y / d2.sqrt()) / d2
}

/// `name,grid,index,...` rows of a sensors CSV as maps from column to field.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let t = std::fs::read_to_string(path).unwrap();
    let mut lines = t.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    row[k]
        .parse()
        .unwrap_or_else(|_| panic!("{k} = {:?}", row[k]))
}

fn report(out: &Path, stem: &str) -> Value {
    serde_json::from_slice(&std::fs::read(out.join(format!("{stem}.json"))).unwrap()).unwrap()
}

/// The sidecar grid under the point light: the positions the placement rule gives (worked
/// out here from the rule: inset rectangle, ⌈L/s⌉ cells, points at the cell centres), every
/// reading within 1 % or 3 standard errors of I cos θ / d², and E_min, E_mean, U₀ of the
/// report within 1 % of the same statistics over the closed form.
#[test]
fn sidecar_grid_follows_the_inverse_square_law() {
    let dir = scratch_dir("grid-sidecar");
    lit_plane(&dir);
    let sidecar = dir.join("plane.toml");
    std::fs::write(
        &sidecar,
        "geometry = \"plane.gltf\"\n\n[[grid]]\nname = \"desk\"\nmin = [-1.0, 0.0, -0.8]\nmax = [1.2, 0.0, 1.0]\nspacing = 0.25\nmargin = 0.1\nheight = 0.75\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = render(&sidecar, &out, &["--sensor-spp", "64"], None);
    ok(&o);
    // Inset 2.0 m × 1.6 m at ≤ 0.25 m: 8 × 7 cells (1.6 / 0.25 = 6.4 rounds up).
    let (nu, nv) = (8usize, 7usize);
    let (du, dv) = (2.0 / nu as f64, 1.6 / nv as f64);
    let rows = csv_rows(&out.join("plane.sensors.csv"));
    assert_eq!(rows.len(), nu * nv);
    let mut expected = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        let (i, j) = (k % nu, k / nu);
        let p = DVec3::new(
            -1.0 + 0.1 + (i as f64 + 0.5) * du,
            0.75,
            -0.8 + 0.1 + (j as f64 + 0.5) * dv,
        );
        assert_eq!(row["name"], format!("desk_{i}_{j}"));
        assert_eq!(row["grid"], "desk");
        let got = DVec3::new(num(row, "x_m"), num(row, "y_m"), num(row, "z_m"));
        assert!((got - p).length() < 1e-5, "point {k}: {got} vs {p}");
        assert_eq!(
            [num(row, "nx"), num(row, "ny"), num(row, "nz")],
            [0.0, 1.0, 0.0]
        );
        let e = inverse_square_lux(p);
        let (lux, se) = (num(row, "illuminance_lux"), num(row, "std_error_lux"));
        assert!(
            (lux - e).abs() <= (0.01 * e).max(3.0 * se),
            "point {k}: {lux} ± {se} lux vs {e} lux"
        );
        expected.push(e);
    }
    let e_min = expected.iter().cloned().fold(f64::INFINITY, f64::min);
    let e_mean = expected.iter().sum::<f64>() / expected.len() as f64;
    let g = &report(&out, "plane")["grids"][0];
    assert_eq!(g["name"], "desk");
    assert_eq!(g["points"], nu * nv);
    let close = |k: &str, want: f64| {
        let v = g[k]["value"].as_f64().unwrap();
        assert!((v / want - 1.0).abs() < 0.01, "{k}: {v} vs {want}");
    };
    close("E_min_lux", e_min);
    close("E_mean_lux", e_mean);
    close("U0", e_min / e_mean);
}

/// Rotate `p` by 90° about +X: (x, y, z) → (x, −z, y).
fn rot_x90(p: DVec3) -> DVec3 {
    DVec3::new(p.x, -p.z, p.y)
}

/// A grid on a node turned 90° about X and scaled 2×: its points are the local cell centres
/// taken through scale, rotation and translation, lifted by `height` metres along the
/// node's turned +Y (the local plane's normal), and the normal is that axis. A misspelt
/// key is a warning naming the nearest one.
#[test]
fn gltf_grid_on_a_rotated_node() {
    let dir = scratch_dir("grid-gltf");
    let mut g = Gltf::default();
    let mat = g.material(&Pbr::lambert("wall", 0.5));
    g.floor_plane(2.0, mat);
    g.point_light("bulb", LIGHT, INTENSITY_CD);
    let mut doc = g.json();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let t = DVec3::new(0.5, 1.0, -1.5);
    doc["nodes"].as_array_mut().unwrap().push(json!({
        "name": "wall_grid",
        "translation": t.to_array(),
        "rotation": [s, 0.0, 0.0, s],
        "scale": [2.0, 2.0, 2.0],
        "extras": {"diffusor_grid": {
            "min": [-0.5, 0.0, -0.25], "max": [0.5, 0.0, 0.25],
            "counts": [4, 2], "height": 0.1, "spacng": 3
        }}
    }));
    let n = doc["nodes"].as_array().unwrap().len() - 1;
    doc["scenes"][0]["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!(n));
    let path = dir.join("wall.gltf");
    std::fs::write(&path, doc.to_string()).unwrap();
    let desc = tonemeter::scene::load(&path).unwrap();
    assert_eq!(
        desc.warnings,
        vec![format!(
            "{}: nodes[{n}].extras.diffusor_grid.spacng: unknown key ignored (did you mean 'spacing'?)",
            path.display()
        )]
    );
    let set = &desc.sensor_sets[0];
    assert_eq!(set.name, "wall_grid");
    assert_eq!(set.points.len(), 8);
    let normal = rot_x90(DVec3::Y);
    for (k, d) in set.points.iter().enumerate() {
        let (i, j) = ((k % 4) as f64, (k / 4) as f64);
        let local = DVec3::new(-0.5 + (i + 0.5) * 0.25, 0.0, -0.25 + (j + 0.5) * 0.25);
        let want = t + rot_x90(local * 2.0) + normal * 0.1;
        assert!(
            (d.position.as_dvec3() - want).length() < 1e-5,
            "point {k}: {} vs {want}",
            d.position
        );
        assert!(
            (d.normal.as_dvec3() - normal).length() < 1e-6,
            "{}",
            d.normal
        );
    }
}

/// 20 points with comments, blank lines and CRLF; `bad` puts a broken line among them.
fn point_file(bad: bool) -> (String, usize) {
    let mut lines = vec![
        "# sensor points exported from CAD".to_string(),
        String::new(),
    ];
    let mut bad_line = 0;
    for k in 0..20 {
        if bad && k == 11 {
            lines.push("0.1 0.75 oops 0 1 0".into());
            bad_line = lines.len();
        }
        let x = -1.0 + 0.1 * k as f64;
        lines.push(format!("{x} 0.75 {} 0 1 0   # point {k}", 0.05 * k as f64));
        if k == 5 {
            lines.push("   # a comment line".into());
        }
    }
    (lines.join("\r\n") + "\r\n", bad_line)
}

/// A bad line is an error naming the file and its line, and nothing is written; without it
/// all 20 points are read (from a file and from stdin) and meet the closed form.
#[test]
fn point_files_with_comments_crlf_and_a_bad_line() {
    let dir = scratch_dir("grid-points");
    let scene = lit_plane(&dir);
    let (broken, line) = point_file(true);
    let file = dir.join("points.txt");
    std::fs::write(&file, &broken).unwrap();
    let out = dir.join("out-bad");
    let o = render(&scene, &out, &["--sensors", file.to_str().unwrap()], None);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!(
            "{}:{line}: z is 'oops', not a finite number",
            file.display()
        )),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!out.join("plane.json").exists() && !out.join("plane.exr").exists());

    let (good, _) = point_file(false);
    std::fs::write(&file, &good).unwrap();
    for (arg, stdin, set) in [
        (file.to_str().unwrap(), None, "points"),
        ("-", Some(good.as_str()), "stdin"),
    ] {
        let out = dir.join(format!("out-{set}"));
        let o = render(
            &scene,
            &out,
            &["--sensors", arg, "--sensor-spp", "32"],
            stdin,
        );
        ok(&o);
        let rows = csv_rows(&out.join("plane.sensors.csv"));
        assert_eq!(rows.len(), 20);
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(row["grid"], set);
            assert_eq!(row["name"], format!("{set}_{k}"));
            let p = DVec3::new(-1.0 + 0.1 * k as f64, 0.75, 0.05 * k as f64);
            assert!(
                (DVec3::new(num(row, "x_m"), num(row, "y_m"), num(row, "z_m")) - p).length() < 1e-5
            );
            let e = inverse_square_lux(p);
            let lux = num(row, "illuminance_lux");
            assert!(
                (lux / e - 1.0).abs() < 0.01,
                "{set} point {k}: {lux} vs {e} lux"
            );
        }
        assert_eq!(report(&out, "plane")["grids"][0]["kind"], "points");
    }
}

/// The CSV's header and the report's grid figures carry their units; the grid's value
/// chart is written; stdout has one summary line per grid (in lux) and no line per point.
#[test]
fn csv_report_and_summary_fields() {
    let dir = scratch_dir("grid-fields");
    let scene = lit_plane(&dir);
    let out = dir.join("out");
    let o = render(
        &scene,
        &out,
        &["--grid", "floor@-1,0,-1:1,0,1/0.1", "--sensor-spp", "16"],
        None,
    );
    ok(&o);
    let csv = std::fs::read_to_string(out.join("plane.sensors.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "name,grid,index,x_m,y_m,z_m,nx,ny,nz,u_m,v_m,illuminance_lux,std_error_lux,samples"
    );
    assert_eq!(csv.lines().count(), 401);
    // The value chart: the 2 m × 2 m plane at 720 px plus the axes' margins.
    let chart = image::open(out.join("plane.floor.png")).unwrap();
    assert_eq!((chart.width(), chart.height()), (810, 810));
    let r = report(&out, "plane");
    let g = &r["grids"][0];
    for k in [
        "E_min_lux",
        "E_mean_lux",
        "E_max_lux",
        "U0",
        "E_min_over_E_max",
    ] {
        assert!(
            g[k]["value"].is_number() && g[k]["std_error"].is_number(),
            "{k}: {g}"
        );
    }
    assert_eq!(g["points"], 400);
    assert_eq!(g["counts"], json!([20, 20]));
    assert!(g["std_error_method"]
        .as_str()
        .unwrap()
        .contains("delta method"));
    assert!(r["throughput"]["diffusor_samples_per_thread_s"].is_number());
    let stdout = text(&o.stdout);
    let lines: Vec<&str> = stdout.lines().filter(|l| l.contains("'floor")).collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    assert!(
        lines[0].starts_with("grid 'floor' (20 × 20 points at 0.1000 m × 0.1000 m")
            && lines[0].contains(" lux, E_mean ")
            && lines[0].contains("U0 = E_min/E_mean "),
        "{}",
        lines[0]
    );
}

/// A target relative error that the budget cannot reach is reported (how many points, and
/// the worst by name) on stderr and in the report; one that is reached is said to be.
#[test]
fn unreached_target_error_is_reported() {
    let dir = scratch_dir("grid-budget");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.gltf");
    let out = dir.join("out");
    let o = render(
        &scene,
        &out,
        &[
            "--grid",
            "floor@-1,0.01,-1:1,0.01,0/0.5",
            "--sensor-spp",
            "64",
            "--diffusor-spp",
            "256",
            "--diffusor-rel-error",
            "0.001",
        ],
        None,
    );
    ok(&o);
    let r = report(&out, "default");
    let c = &r["diffusor_rel_error"];
    // 5 diffusors of the scene and 4 × 2 grid points, none near 0.1 % at 64 or 256 samples.
    assert_eq!(c["checked"], 13);
    assert_eq!(c["unreached"], 13);
    let worst = c["worst"]["name"].as_str().unwrap();
    let err = text(&o.stderr);
    assert!(
        err.contains("the target relative error 0.10 % was not reached for 13 of 13 diffusors and sensor points")
            && err.contains(&format!("worst: '{worst}'")),
        "{err}"
    );
    assert!(text(&o.stdout).contains(&format!(
        "target relative error 0.10 % NOT reached for 13 of 13 diffusors and sensor points; worst: '{worst}'"
    )));
    let o = render(
        &scene,
        &out,
        &["--diffusor-spp", "2048", "--diffusor-rel-error", "0.5"],
        None,
    );
    ok(&o);
    assert!(text(&o.stdout).contains("target relative error 50.00 % reached by all 5 diffusors"));
    assert_eq!(
        report(&out, "default")["diffusor_rel_error"]["unreached"],
        0
    );
}

/// Bad grids are one-line errors naming the problem: a zero spacing on the command line, a
/// misspelt key and a degenerate rectangle in a sidecar, a total budget too small.
#[test]
fn bad_grids_are_one_line_errors() {
    let dir = scratch_dir("grid-errors");
    let scene = lit_plane(&dir);
    let out = dir.join("out");
    let o = render(&scene, &out, &["--grid", "g@0,0,0:1,0,1/0"], None);
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("grid 'g': spacing must be a positive number of metres, got 0"),
        "{}",
        text(&o.stderr)
    );
    let sidecar = dir.join("plane.toml");
    for (body, want) in [
        (
            "min = [0.0, 0.0, 0.0]\nmax = [1.0, 0.0, 1.0]\nspaceing = 0.5\n",
            "grid: unknown key 'spaceing' (did you mean 'spacing'?)",
        ),
        (
            "origin = [0.0, 0.0, 0.0]\nu = [1.0, 0.0, 0.0]\nv = [2.0, 0.0, 0.0]\ncounts = [2, 2]\n",
            "grid 'grid0': the rectangle is degenerate",
        ),
    ] {
        std::fs::write(
            &sidecar,
            format!("geometry = \"plane.gltf\"\n\n[[grid]]\n{body}"),
        )
        .unwrap();
        let o = render(&sidecar, &out, &[], None);
        let err = text(&o.stderr);
        assert!(!o.status.success() && err.contains(want), "{err}");
        assert!(err.contains("plane.toml (line "), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let o = render(
        &scene,
        &out,
        &["--grid", "g@-1,0,-1:1,0,1/0.01", "--sensor-budget", "1000"],
        None,
    );
    let err = text(&o.stderr);
    assert!(
        !o.status.success() && err.contains("fewer than 16"),
        "{err}"
    );
}
