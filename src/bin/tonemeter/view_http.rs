//! A minimal HTTP/1.1 server on `std::net` for `tonemeter view`: one thread per connection,
//! keep-alive, `Content-Length` bodies only, each response sent with one write on a
//! `TCP_NODELAY` socket. (tiny_http 0.12 writes the head and the body separately with Nagle
//! on, which cost ~50 ms per request against Chromium's delayed ACK.)

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Largest request head (request line + headers), bytes.
const MAX_HEAD: usize = 16 * 1024;
/// Most connections served at once.
const MAX_CONNECTIONS: usize = 64;

/// A parsed request.
pub struct Request {
    /// `GET`, `POST`, …
    pub method: String,
    /// The target without the query string.
    pub path: String,
    /// The `Host` header, if any.
    pub host: Option<String>,
    /// The body (at most the server's body limit).
    pub body: Vec<u8>,
}

/// A response.
pub struct Response {
    /// Status code.
    pub status: u16,
    /// Content type.
    pub content_type: &'static str,
    /// Body.
    pub body: Vec<u8>,
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        411 => "Length Required",
        413 => "Payload Too Large",
        422 => "Unprocessable Entity",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

fn send(s: &mut TcpStream, r: &Response, close: bool) -> std::io::Result<()> {
    let mut out = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
         X-Content-Type-Options: nosniff\r\nConnection: {}\r\n\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.body.len(),
        if close { "close" } else { "keep-alive" }
    )
    .into_bytes();
    out.extend_from_slice(&r.body);
    s.write_all(&out)?;
    s.flush()
}

fn plain(status: u16, msg: &str) -> Response {
    Response {
        status,
        content_type: "application/json",
        body: serde_json::json!({ "error": msg }).to_string().into_bytes(),
    }
}

/// Read one request; `Err(Some(resp))` = answer with `resp` and close, `Err(None)` = closed.
fn read_request(
    r: &mut BufReader<TcpStream>,
    max_body: usize,
) -> Result<(Request, bool), Option<Response>> {
    let mut head = Vec::new();
    loop {
        let n = r
            .by_ref()
            .take((MAX_HEAD + 1 - head.len()) as u64)
            .read_until(b'\n', &mut head)
            .map_err(|_| None)?;
        if n == 0 {
            return Err(if head.is_empty() {
                None
            } else {
                Some(plain(400, "truncated request"))
            });
        }
        if head.len() > MAX_HEAD {
            return Err(Some(plain(431, "request head over 16 KiB")));
        }
        if head.ends_with(b"\r\n\r\n") || head.ends_with(b"\n\n") || head == b"\r\n" {
            if head == b"\r\n" {
                head.clear(); // a stray empty line between requests
                continue;
            }
            break;
        }
    }
    let text =
        std::str::from_utf8(&head).map_err(|_| Some(plain(400, "request head is not UTF-8")))?;
    let mut lines = text.lines();
    let line = lines.next().unwrap_or("");
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version)) = (parts.next(), parts.next(), parts.next())
    else {
        return Err(Some(plain(400, "malformed request line")));
    };
    let mut host = None;
    let mut length = 0usize;
    let mut close = version != "HTTP/1.1";
    for l in lines.filter(|l| !l.is_empty()) {
        let Some((k, v)) = l.split_once(':') else {
            return Err(Some(plain(400, "malformed header line")));
        };
        let (k, v) = (k.trim().to_ascii_lowercase(), v.trim());
        match k.as_str() {
            "host" => host = Some(v.to_string()),
            "content-length" => {
                length = v
                    .parse()
                    .map_err(|_| Some(plain(400, "bad Content-Length")))?
            }
            "transfer-encoding" => return Err(Some(plain(411, "send a Content-Length body"))),
            "connection" => close |= v.eq_ignore_ascii_case("close"),
            _ => {}
        }
    }
    if length > max_body {
        return Err(Some(plain(
            413,
            &format!("request body over {max_body} bytes"),
        )));
    }
    let mut body = vec![0u8; length];
    r.read_exact(&mut body)
        .map_err(|_| Some(plain(400, "truncated body")))?;
    let path = target.split('?').next().unwrap_or("").to_string();
    Ok((
        Request {
            method: method.to_string(),
            path,
            host,
            body,
        },
        close,
    ))
}

fn connection(s: TcpStream, max_body: usize, handler: &(dyn Fn(&Request) -> Response + Sync)) {
    let _ = s.set_nodelay(true);
    let _ = s.set_read_timeout(Some(Duration::from_secs(60)));
    let Ok(mut w) = s.try_clone() else { return };
    let mut r = BufReader::new(s);
    loop {
        match read_request(&mut r, max_body) {
            Ok((req, close)) => {
                let resp = handler(&req);
                if send(&mut w, &resp, close).is_err() || close {
                    return;
                }
            }
            Err(Some(resp)) => {
                let _ = send(&mut w, &resp, true);
                return;
            }
            Err(None) => return,
        }
    }
}

/// Serve `listener` forever with `handler`.
pub fn serve<H>(listener: TcpListener, max_body: usize, handler: H)
where
    H: Fn(&Request) -> Response + Send + Sync + 'static,
{
    let handler = Arc::new(handler);
    let live = Arc::new(AtomicUsize::new(0));
    for s in listener.incoming() {
        let Ok(mut s) = s else { continue };
        if live.load(Ordering::SeqCst) >= MAX_CONNECTIONS {
            let _ = send(&mut s, &plain(503, "too many connections"), true);
            continue;
        }
        live.fetch_add(1, Ordering::SeqCst);
        let (h, live) = (handler.clone(), live.clone());
        std::thread::spawn(move || {
            connection(s, max_body, &*h);
            live.fetch_sub(1, Ordering::SeqCst);
        });
    }
}
