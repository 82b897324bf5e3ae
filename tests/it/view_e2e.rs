//! `tonemeter view` end to end: the HTTP API with a plain `TcpStream` client (bad requests
//! get 4xx, nothing else is served, Save + `tonemap --params` reproduce the PNG byte for
//! byte), and the page in headless Chromium via `tests/view/run.sh` (installs Chromium and
//! playwright-core when missing; skips with a message only when they cannot be installed).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use tonemeter::image::{DiffusorReading, RadianceImage, Units};

const BIN: &str = env!("CARGO_BIN_EXE_tonemeter");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tonemeter-view-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small absolute-unit EXR: a gradient over ~4 decades, a bright patch, two diffusors.
fn write_exr(path: &Path, w: usize, h: usize) {
    let mut img = RadianceImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let t = x as f32 / (w - 1) as f32;
            let l = 0.05 * 10f32.powf(4.0 * t) * (1.0 + 0.3 * (y as f32 / h as f32));
            let l = if x < w / 8 && y < h / 6 { 3.0e4 } else { l };
            img.rgb[y * w + x] = [l, 0.8 * l, 0.6 * l];
        }
    }
    img.meta.units = Units::AbsoluteCdM2;
    img.meta.diffusors = ["desk", "wall"]
        .iter()
        .zip([450.0, 120.0])
        .map(|(n, e)| DiffusorReading {
            name: n.to_string(),
            position: [0.0, 1.0, 0.0],
            normal: [0.0, 1.0, 0.0],
            illuminance_lux: e,
            std_error_lux: e * 0.01,
            irradiance_rgb: [e, e, e],
            samples: 8192,
            source: "cli".into(),
            warning: None,
        })
        .collect();
    tonemeter::image::exr::write(path, &img).unwrap();
}

struct Server {
    child: Child,
    port: u16,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(exr: &Path) -> Server {
    let mut child = Command::new(BIN)
        .args(["view", exr.to_str().unwrap(), "--port", "0"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // Keep draining stdout so the server never blocks on (or dies from) a closed pipe.
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if let Some(rest) = line.split("serving http://127.0.0.1:").nth(1) {
                let port: u16 = rest.split('/').next().unwrap().parse().unwrap();
                let _ = tx.send(port);
            }
        }
    });
    let port = rx
        .recv_timeout(std::time::Duration::from_secs(30))
        .expect("tonemeter view printed no URL");
    Server { child, port }
}

/// One HTTP/1.1 request; returns (status, body).
fn http(port: u16, method: &str, path: &str, host: Option<&str>, body: &str) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let host = host
        .map(str::to_string)
        .unwrap_or(format!("127.0.0.1:{port}"));
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("no header end");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    (status, raw[split + 4..].to_vec())
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `tonemeter tonemap EXR --params P -o OUT`; returns the PNG's bytes.
fn tonemap_params(exr: &Path, params: &Path, out: &Path) -> Vec<u8> {
    let r = Command::new(BIN)
        .args(["tonemap", exr.to_str().unwrap(), "--params"])
        .arg(params)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "tonemap --params {}: {}{}",
        params.display(),
        text(&r.stdout),
        text(&r.stderr)
    );
    std::fs::read(out).unwrap()
}

fn png_rgb(path: &Path) -> (u32, u32, Vec<u8>) {
    let i = image::open(path).unwrap().to_rgb8();
    (i.width(), i.height(), i.into_raw())
}

#[test]
fn http_api() {
    let d = dir("http");
    let exr = d.join("scene.exr");
    write_exr(&exr, 40, 30);
    let srv = start(&exr);
    let p = srv.port;

    let (st, b) = http(p, "GET", "/", None, "");
    assert_eq!(st, 200);
    assert!(text(&b).contains("tonemeter view"));
    let (st, b) = http(p, "GET", "/api/info", None, "");
    assert_eq!(st, 200);
    let info: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(info["width"], 40);
    assert_eq!(info["diffusors"][0]["illuminance_lux"], 450.0);
    let counts = info["histogram"]["counts"].as_array().unwrap();
    assert_eq!(
        counts.iter().map(|c| c.as_u64().unwrap()).sum::<u64>(),
        1200
    );
    let (st, b) = http(p, "GET", "/api/luminance", None, "");
    assert_eq!((st, b.len()), (200, 1200 * 4));

    // Nothing else is served: not the EXR, not the sources, not traversals.
    for path in [
        "/scene.exr",
        "/../Cargo.toml",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/etc/passwd",
        "/src/view/index.html",
        "/api/../../scene.exr",
        "/api",
    ] {
        let (st, b) = http(p, "GET", path, None, "");
        assert_eq!(st, 404, "{path}: {}", text(&b));
        assert!(text(&b).contains("error"), "{path}");
    }
    let (st, _) = http(p, "GET", "/api/save", None, "");
    assert_eq!(st, 405);
    let (st, b) = http(p, "GET", "/", Some("evil.example:80"), "");
    assert_eq!(st, 403, "{}", text(&b));

    // Bad parameters: 400 with a message naming the problem.
    for (body, needle) in [
        (r#"{"op":"nope"}"#, "ferwerda96"),
        (r#"{"op":"interactive","aperture":99}"#, "aperture"),
        (r#"{"op":"interactive","contrast":0.5}"#, "contrast"),
        (r#"{"op":"schlick94","m":-1}"#, "Schlick M"),
        (r#"{"op":"incident","atmosphere":0}"#, "atmosphere"),
        (r#"{"display_max_cd_m2":0}"#, "display maximum"),
        (r#"{"colour_mode":"sepia"}"#, "colour mode"),
        (r#"{"aperture":"x"}"#, "bad parameters"),
        (r#"{"aprture":1}"#, "unknown field"),
        ("not json", "bad parameters"),
    ] {
        let (st, b) = http(p, "POST", "/api/map", None, body);
        assert_eq!(st, 400, "{body}: {}", text(&b));
        assert!(text(&b).contains(needle), "{body}: {}", text(&b));
    }
    // Save outside the EXR's folder (or as a hidden file) is refused and writes nothing.
    let before: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    for name in ["../escape", "/tmp/escape", "a/b", ".hidden", "..", "x\\y"] {
        let body = serde_json::json!({"name": name, "params": {"op": "interactive"}}).to_string();
        let (st, b) = http(p, "POST", "/api/save", None, &body);
        assert_eq!(st, 400, "{name}: {}", text(&b));
        assert!(text(&b).contains("plain file name"), "{}", text(&b));
    }
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), before.len());
    assert!(!d.parent().unwrap().join("escape.png").exists());

    // A valid map: RGB8 codes equal to what `tonemeter tonemap --params` writes.
    let params = r#"{"op":"interactive","aperture":-1.5,"contrast":30,"display_max_cd_m2":80}"#;
    let (st, b) = http(p, "POST", "/api/map", None, params);
    assert_eq!(st, 200, "{}", text(&b));
    let n = u32::from_le_bytes(b[..4].try_into().unwrap()) as usize;
    let head: serde_json::Value = serde_json::from_slice(&b[4..4 + n]).unwrap();
    assert_eq!(head["interval"]["names"][0], "s");
    assert_eq!(head["factor"], 1);
    let rgba = &b[4 + n..];
    assert_eq!(rgba.len(), 40 * 30 * 4);
    assert!(rgba.chunks(4).all(|c| c[3] == 255), "alpha is opaque");
    let rgb: Vec<u8> = rgba.chunks(4).flat_map(|c| [c[0], c[1], c[2]]).collect();
    let pf = d.join("p.json");
    std::fs::write(&pf, params).unwrap();
    tonemap_params(&exr, &pf, &d.join("cli.png"));
    assert_eq!(png_rgb(&d.join("cli.png")), (40, 30, rgb));
    // A 40×30 image has no preview: /api/preview sends the exact frame.
    assert!(info["preview"].is_null());
    let (st, b2) = http(p, "POST", "/api/preview", None, params);
    assert_eq!(st, 200, "{}", text(&b2));
    let n2 = u32::from_le_bytes(b2[..4].try_into().unwrap()) as usize;
    assert_eq!(&b2[4 + n2..], rgba);

    // Save writes PNG + JSON next to the EXR; the JSON reproduces the PNG byte for byte.
    for op in tonemeter::tonemap::ALL_OPERATOR_NAMES {
        let body = serde_json::json!({"name": format!("s_{op}"), "params": {"op": op, "colour_mode": null}})
            .to_string();
        let (st, b) = http(p, "POST", "/api/save", None, &body);
        assert_eq!(st, 200, "{op}: {}", text(&b));
        let png = std::fs::read(d.join(format!("s_{op}.png"))).unwrap();
        let again = tonemap_params(
            &exr,
            &d.join(format!("s_{op}.json")),
            &d.join(format!("again_{op}.png")),
        );
        assert!(
            png == again,
            "{op}: saved PNG differs from tonemap --params"
        );
    }
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s_interactive.json")).unwrap())
            .unwrap();
    assert_eq!(saved["op"], "interactive");
    assert_eq!(saved["source"], "scene.exr");
    drop(srv);
    std::fs::remove_dir_all(&d).unwrap();
}

fn run_browser(args: &[&str]) -> Option<String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/view/run.sh");
    let r = Command::new("sh")
        .arg(&script)
        .args(args)
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    let so = text(&r.stdout);
    if r.status.code() == Some(77) {
        eprintln!("view browser test skipped: {so}");
        return None;
    }
    assert!(r.status.success(), "run.sh {args:?} failed:\n{so}");
    eprint!("{so}");
    Some(so)
}

#[test]
fn browser() {
    let d = dir("browser");
    let exr = d.join("small.exr");
    write_exr(&exr, 64, 48);
    if run_browser(&["e2e", BIN, exr.to_str().unwrap(), d.to_str().unwrap()]).is_none() {
        return;
    }
    let frame = |name: &str| -> (Vec<u8>, serde_json::Value) {
        let px = std::fs::read(d.join(format!("{name}.rgb"))).unwrap();
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(format!("{name}.json"))).unwrap())
                .unwrap();
        assert_eq!(px.len(), 64 * 48 * 3, "{name}");
        assert_eq!(
            (meta["width"].clone(), meta["height"].clone()),
            (64.into(), 48.into())
        );
        (px, meta["params"].clone())
    };
    let (f0, p0) = frame("frame0");
    let (f1, p1) = frame("frame1");
    assert_eq!(p0["op"], "interactive");
    assert_eq!(p0["aperture"], 0.0);
    assert_eq!(p1["aperture"], 0.5);
    // Each displayed frame is exactly what the command line writes with those parameters.
    for (name, px, params) in [("frame0", &f0, &p0), ("frame1", &f1, &p1)] {
        let pf = d.join(format!("{name}_params.json"));
        std::fs::write(&pf, params.to_string()).unwrap();
        let out = d.join(format!("{name}_cli.png"));
        tonemap_params(&exr, &pf, &out);
        assert!(
            png_rgb(&out) == (64, 48, px.clone()),
            "{name}: browser pixels differ from tonemeter tonemap --params"
        );
    }
    // +0.5 aperture widens the window upwards: no pixel brighter, some darker.
    assert!(f0.iter().zip(&f1).all(|(a, b)| b <= a));
    assert!(f0.iter().zip(&f1).any(|(a, b)| b < a));

    let page: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("page.json")).unwrap()).unwrap();
    assert!(
        page["readout"].as_str().unwrap().contains("cd/m²"),
        "{page}"
    );
    assert_eq!(page["hist"]["diffusors"], 2);
    assert_eq!(page["hist"]["interval"]["names"][1], "e");
    assert_eq!(page["saved"]["status"], 200, "{page}");
    // Saved next to the EXR; its PNG shows what the page showed; the JSON reproduces it.
    let png = d.join("browser_view.png");
    assert_eq!(png_rgb(&png), (64, 48, f1.clone()));
    let again = tonemap_params(&exr, &d.join("browser_view.json"), &d.join("again.png"));
    assert!(std::fs::read(&png).unwrap() == again);
    let lat: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("latency.json")).unwrap()).unwrap();
    eprintln!("view latency (64×48 px): {lat}");

    latency_1mp_in(&d);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Input → repaint latency on a 1-megapixel EXR (reported, not asserted: speed targets live
/// in benchmarks).
fn latency_1mp_in(d: &Path) {
    let big = d.join("big.exr");
    write_exr(&big, 1024, 1024);
    if run_browser(&["latency", BIN, big.to_str().unwrap(), d.to_str().unwrap()]).is_none() {
        return;
    }
    // After previews during the moves and the drag, the page settles on the exact frame.
    let px = std::fs::read(d.join("big_final.rgb")).unwrap();
    let meta = std::fs::read_to_string(d.join("big_final.json")).unwrap();
    let meta: serde_json::Value = serde_json::from_str(&meta).unwrap();
    let pf = d.join("big_final_params.json");
    std::fs::write(&pf, meta["params"].to_string()).unwrap();
    let out = d.join("big_final_cli.png");
    tonemap_params(&big, &pf, &out);
    assert!(
        png_rgb(&out) == (1024, 1024, px),
        "1 MP: the settled browser frame differs from tonemeter tonemap --params"
    );
}

/// The 1-megapixel latency alone: `cargo test --release --test it latency_1mp --
/// --ignored --nocapture`.
#[test]
#[ignore]
fn latency_1mp() {
    let d = dir("latency");
    latency_1mp_in(&d);
    std::fs::remove_dir_all(&d).unwrap();
}
