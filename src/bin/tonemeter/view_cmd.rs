//! `tonemeter view`: interactive calibration in the browser. A local HTTP server
//! (127.0.0.1 only) serves one page from the binary and maps the image on request with the
//! library, so the page shows exactly what `tonemeter tonemap --params` writes.
//!
//! Routes (anything else is 404; nothing is ever read from disk after start-up):
//! `GET /` the page · `GET /api/info` image facts, histogram, diffusors (JSON) ·
//! `GET /api/luminance` Y per pixel (f32 little-endian, cd/m²) · `POST /api/map` params
//! JSON → `u32 LE n`, n bytes of report JSON, then RGBA8 codes (alpha 255, ready for
//! `ImageData`) · `POST /api/preview` the same for the box-filtered preview the page shows
//! while a slider is being dragged (the full image when it is small) · `POST /api/save`
//! `{"name": STEM, "params": {...}}` → writes STEM.png + STEM.json next to the EXR.

use crate::view_http::{self, Request, Response};
use anyhow::Context;
use serde::Deserialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tonemeter::view::{Session, ViewParams};

const PAGE: &str = include_str!("../../view/index.html");
/// Largest request body accepted, bytes.
const MAX_BODY: usize = 64 * 1024;
/// Histogram bins shipped to the page.
const HIST_BINS: usize = 200;

/// Arguments of `tonemeter view`.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// Input EXR (linear Rec.709 RGB in cd/m², e.g. from `tonemeter render`).
    input: PathBuf,
    /// Port on 127.0.0.1 (0: any free port).
    #[arg(long, default_value_t = 8737)]
    port: u16,
    /// Print the server-side time of each mapping request (ms) to stderr.
    #[arg(long)]
    timing: bool,
}

struct App {
    session: Session,
    dir: PathBuf,
    exr_name: String,
    stem: String,
    port: u16,
    log_timing: bool,
}

type Reply = Response;

fn reply(code: u16, content_type: &'static str, body: Vec<u8>) -> Reply {
    Response {
        status: code,
        content_type,
        body,
    }
}

fn error(code: u16, msg: impl std::fmt::Display) -> Reply {
    reply(
        code,
        "application/json",
        json!({ "error": msg.to_string() }).to_string().into_bytes(),
    )
}

fn json_reply(v: serde_json::Value) -> Reply {
    reply(200, "application/json", v.to_string().into_bytes())
}

/// A Save file stem: a plain name (letters, digits, `._-`), not hidden, inside the EXR folder.
fn check_stem(name: &str, dir: &Path) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "save name {name:?} must be a plain file name (letters, digits, . _ -, not starting with .) \
             for a file in {}; paths are not allowed",
            dir.display()
        ))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SaveRequest {
    name: Option<String>,
    params: serde_json::Value,
}

impl App {
    fn host_ok(&self, req: &Request) -> bool {
        match &req.host {
            None => true, // HTTP/1.0 clients send none; the socket is loopback-only anyway
            Some(h) => {
                *h == format!("127.0.0.1:{}", self.port) || *h == format!("localhost:{}", self.port)
            }
        }
    }

    fn params(&self, body: &str) -> Result<ViewParams, Reply> {
        ViewParams::from_json(body, "request").map_err(|e| error(400, e))
    }

    fn info(&self) -> Reply {
        let s = &self.session.stats;
        let (lo, w, counts) = self.session.log_histogram(HIST_BINS);
        let diffusors: Vec<_> = self
            .session
            .image
            .meta
            .diffusors
            .iter()
            .map(|d| {
                json!({
                    "name": d.name,
                    "illuminance_lux": d.illuminance_lux,
                    "std_error_lux": d.std_error_lux,
                    "white_luminance_cd_m2": d.illuminance_lux / std::f64::consts::PI,
                })
            })
            .collect();
        json_reply(json!({
            "file": self.exr_name,
            "stem": self.stem,
            "width": self.session.image.width,
            "height": self.session.image.height,
            "units": s.units,
            "mean_luminance_cd_m2": s.mean_luminance,
            "log_average_cd_m2": s.log_average,
            "max_luminance_cd_m2": s.max_luminance,
            "min_nonzero_luminance_cd_m2": s.min_nonzero_luminance,
            "median_diffusor_lux": s.median_diffusor_lux,
            "histogram": { "log2_lo_cd_m2": lo, "log2_bin_width": w, "counts": counts },
            "diffusors": diffusors,
            "operators": tonemeter::tonemap::ALL_OPERATOR_NAMES,
            "defaults": ViewParams::default(),
            "preview": self.session.preview.as_ref().map(|p| json!({
                "width": p.image.width, "height": p.image.height, "factor": p.factor,
            })),
        }))
    }

    fn luminance(&self) -> Reply {
        let bytes: Vec<u8> = self
            .session
            .image
            .luminance()
            .iter()
            .flat_map(|y| y.to_le_bytes())
            .collect();
        reply(200, "application/octet-stream", bytes)
    }

    fn map(&self, body: &str, preview: bool) -> Reply {
        let p = match self.params(body) {
            Ok(p) => p,
            Err(r) => return r,
        };
        let t0 = Instant::now();
        let frame = match self.session.map_frame(&p, 4, preview) {
            Ok(x) => x,
            Err(e) => return error(422, e),
        };
        let (m, [map_s, encode_s]) = (&frame.mapped, frame.secs);
        let d = |n: &str| m.report.derived(n);
        let interval = match (d("s"), d("e"), d("A"), d("B")) {
            (Some(s), Some(e), _, _) => json!({"names": ["s", "e"], "lo_cd_m2": s, "hi_cd_m2": e}),
            (_, _, Some(a), Some(b)) => json!({"names": ["A", "B"], "lo_cd_m2": a, "hi_cd_m2": b}),
            _ => serde_json::Value::Null,
        };
        let head = json!({
            "width": m.width,
            "height": m.height,
            "factor": frame.factor,
            "report": m.report,
            "interval": interval,
            "tonemap_ms": map_s * 1e3,
            "encode_ms": encode_s * 1e3,
            "map_ms": t0.elapsed().as_secs_f64() * 1e3,
        })
        .to_string()
        .into_bytes();
        let mut out = Vec::with_capacity(4 + head.len() + frame.bytes.len());
        out.extend_from_slice(&(head.len() as u32).to_le_bytes());
        out.extend_from_slice(&head);
        out.extend_from_slice(&frame.bytes);
        if self.log_timing {
            eprintln!(
                "{} {}: {}×{} px, tonemap {:.1} ms, encode {:.1} ms, response {:.1} ms",
                if preview { "preview" } else { "map" },
                p.op,
                m.width,
                m.height,
                map_s * 1e3,
                encode_s * 1e3,
                t0.elapsed().as_secs_f64() * 1e3
            );
        }
        reply(200, "application/octet-stream", out)
    }

    fn save(&self, body: &str) -> Reply {
        let req: SaveRequest = match serde_json::from_str(body) {
            Ok(r) => r,
            Err(e) => return error(400, format!("request: bad save request: {e}")),
        };
        let name = req.name.unwrap_or_else(|| format!("{}_view", self.stem));
        if let Err(e) = check_stem(&name, &self.dir) {
            return error(400, e);
        }
        let mut p = match self.params(&req.params.to_string()) {
            Ok(p) => p,
            Err(r) => return r,
        };
        p.source = Some(self.exr_name.clone());
        let (m, rgb, _) = match self.session.map_rgb8(&p) {
            Ok(x) => x,
            Err(e) => return error(422, e),
        };
        let png = self.dir.join(format!("{name}.png"));
        let js = self.dir.join(format!("{name}.json"));
        let text = serde_json::to_string_pretty(&p).expect("params serialise") + "\n";
        let written = tonemeter::image::png::write_rgb8_bytes(&png, m.width, m.height, rgb)
            .and_then(|_| tonemeter::io::write_atomic(&js, text.as_bytes()));
        if let Err(e) = written {
            return error(500, e);
        }
        println!("saved {} and {}", png.display(), js.display());
        json_reply(json!({
            "png": png,
            "json": js,
            "command": format!(
                "tonemeter tonemap {} --params {} -o {}",
                self.dir.join(&self.exr_name).display(),
                js.display(),
                png.display()
            ),
        }))
    }

    fn handle(&self, req: &Request) -> Reply {
        let path = req.path.as_str();
        if !self.host_ok(req) {
            return error(403, "Host header must be 127.0.0.1 or localhost");
        }
        let body = || String::from_utf8_lossy(&req.body).into_owned();
        match (req.method.as_str(), path) {
            ("GET", "/") | ("GET", "/index.html") => {
                reply(200, "text/html; charset=utf-8", PAGE.as_bytes().to_vec())
            }
            ("GET", "/api/info") => self.info(),
            ("GET", "/api/luminance") => self.luminance(),
            ("POST", "/api/map") => self.map(&body(), false),
            ("POST", "/api/preview") => self.map(&body(), true),
            ("POST", "/api/save") => self.save(&body()),
            (
                _,
                "/" | "/index.html" | "/api/info" | "/api/luminance" | "/api/map" | "/api/preview"
                | "/api/save",
            ) => error(405, format!("method {} not allowed on {path}", req.method)),
            _ => error(
                404,
                format!("no such page {path:?}; this server serves only its own page"),
            ),
        }
    }
}

/// Run `tonemeter view`: serve until interrupted.
pub fn run(a: ViewArgs) -> anyhow::Result<u8> {
    let image = tonemeter::image::exr::read(&a.input)?;
    let session = Session::new(image).with_context(|| format!("{}", a.input.display()))?;
    let abs = std::fs::canonicalize(&a.input)
        .with_context(|| format!("resolving {}", a.input.display()))?;
    let dir = abs
        .parent()
        .context("the EXR has no parent folder")?
        .to_path_buf();
    let exr_name = abs
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = abs
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "view".into());
    let listener = std::net::TcpListener::bind(("127.0.0.1", a.port))
        .with_context(|| format!("cannot listen on 127.0.0.1:{}", a.port))?;
    let port = listener.local_addr()?.port();
    let s = &session.stats;
    println!(
        "{}: {}×{} px, mean {:.6} cd/m², max {:.6} cd/m², {}",
        a.input.display(),
        session.image.width,
        session.image.height,
        s.mean_luminance,
        s.max_luminance,
        crate::count(session.image.meta.diffusors.len(), "diffusor")
    );
    println!("serving http://127.0.0.1:{port}/ (Ctrl-C to stop)");
    let app = App {
        session,
        dir,
        exr_name,
        stem,
        port,
        log_timing: a.timing,
    };
    view_http::serve(listener, MAX_BODY, move |req| app.handle(req));
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::check_stem;
    use std::path::Path;

    #[test]
    fn stems() {
        let d = Path::new("/x");
        assert!(check_stem("out_view", d).is_ok());
        assert!(check_stem("a.b-c", d).is_ok());
        for bad in [
            "",
            "../x",
            "a/b",
            ".hidden",
            "..",
            "/etc/passwd",
            "a\\b",
            "a b",
        ] {
            assert!(check_stem(bad, d).is_err(), "{bad}");
        }
    }
}
