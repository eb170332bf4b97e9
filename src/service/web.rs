//! The live view: `[service] http = "127.0.0.1:8080"` serves one page (its HTML, script and
//! style embedded in the binary: the box may have no internet) that shows what the box sees and
//! drives, live, and has an e-stop.
//!
//! The frame loop never waits for it. A few times a second the loop writes the state as JSON
//! into a buffer of its own and hands it over with `try_lock` (a browser reading the last one
//! at that moment makes the loop skip a publication, not wait); the server's threads read
//! only what was handed over. Each request is answered on a short-lived thread of its own (at
//! most [`MAX_REQUESTS`] at once; more are told 503), and each live page (`/events`,
//! server-sent events at up to [`EVENTS_HZ`] a second) holds one of [`MAX_LIVE`] places. A
//! browser that never reads blocks only the thread answering it (tiny_http gives no hold on the
//! socket to time it out), so a crowd of them can fill the places and the request threads, but
//! not the service; and `POST /estop` is answered on the serving thread itself, so the e-stop
//! button works even then. tiny_http reads each connection's request on a thread of its own
//! before rigmap sees it: serve the view on the loopback or a network you trust. A release's
//! body is read only to 1 KB.
//!
//! Access: beyond the loopback the config must give `[service] http_token`, and every request
//! must carry it (`?token=`, as the page's own links do, or `Authorization: Bearer`). The only
//! thing the page changes is the e-stop: engaging it is open to whoever may load the page;
//! releasing it needs the service's secret (`[service] secret`), either signed in the browser
//! (the page signs `/rigmap/web/release` and a time stamp with HMAC-SHA256 where the browser
//! offers WebCrypto, as on `http://localhost`: the secret never travels; the address is not
//! OSC's `/rigmap/release`, so a release seen on the network cannot be replayed here, nor the
//! reverse) or, where it does not, typed and sent over the connection (on a network you trust,
//! or through an SSH tunnel; a wrong one costs half a second). A signed release is taken once,
//! and only within `[service] auth_window_s` of the box's clock, as over OSC. A request from
//! another site's page (an `Origin` that is not this server) is refused, and without a token a
//! `Host` that is not an address or `localhost` (DNS rebinding) too.

use std::io::{Read, Write as _};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::auth::Secret;
use crate::report;
use crate::source::tracked::DepthView;

/// Live pages served at once.
pub const MAX_LIVE: usize = 8;
/// Requests answered at once.
pub const MAX_REQUESTS: usize = 32;
/// State updates a second to each live page, at most.
pub const EVENTS_HZ: f64 = 10.0;

const INDEX: &str = include_str!("web/index.html");
const SCRIPT: &str = include_str!("web/app.js");
const STYLE: &str = include_str!("web/style.css");

/// What the page asks of the frame loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WebRequest {
    Estop,
    /// A release, with whether it proved the secret.
    Release {
        authenticated: bool,
    },
}

/// What the loop and the server threads share.
struct Shared {
    /// The state as JSON, and its number (0: none yet).
    state: Mutex<String>,
    version: AtomicU64,
    /// What changes only with the config: names, the mapping's picture, warnings.
    statics: Mutex<String>,
    mapping_svg: Mutex<String>,
    /// The depth frame with its users, where the source has one.
    depth: Mutex<DepthView>,
    requests: Mutex<heapless::Vec<WebRequest, 16>>,
    live: AtomicUsize,
    busy: AtomicUsize,
    stop: AtomicBool,
    token: Option<Secret>,
    secret: Mutex<Option<Secret>>,
    window: Mutex<Duration>,
    last_stamp_ms: Mutex<i64>,
}

/// What the page signs a release with (see the module's doc).
pub const RELEASE_ADDRESS: &str = "/rigmap/web/release";

/// The live view's server, and the loop's side of it.
pub struct Web {
    shared: Arc<Shared>,
    /// The server running now (the serving thread starts a new one when tiny_http's stops).
    server: Arc<Mutex<Arc<tiny_http::Server>>>,
    thread: Option<JoinHandle<()>>,
    addr: SocketAddr,
    /// The loop writes the state here, then [`Web::publish`] hands it over.
    pub buf: String,
    next: Instant,
    next_depth: Instant,
    /// The source gave a depth view last time it was asked.
    pub has_depth: bool,
}

/// Depth pictures a second, at most, while a live page is open.
pub const DEPTH_HZ: f64 = 3.0;

/// Why the live view would not start.
#[derive(Debug, thiserror::Error)]
#[error("[service] http = \"{addr}\": cannot serve the live view there: {why}")]
pub struct WebError {
    addr: SocketAddr,
    why: String,
}

fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

impl Web {
    pub fn start(
        addr: SocketAddr,
        token: Option<Secret>,
        secret: Option<Secret>,
        window: Duration,
    ) -> Result<Web, WebError> {
        let server = tiny_http::Server::http(addr).map_err(|e| WebError {
            addr,
            why: e.to_string(),
        })?;
        let local = server.server_addr().to_ip().unwrap_or(addr);
        let server = Arc::new(Mutex::new(Arc::new(server)));
        let shared = Arc::new(Shared {
            state: Mutex::new(String::new()),
            version: AtomicU64::new(0),
            statics: Mutex::new("{}".into()),
            mapping_svg: Mutex::new(String::new()),
            depth: Mutex::new(DepthView::default()),
            requests: Mutex::new(heapless::Vec::new()),
            live: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            token,
            secret: Mutex::new(secret),
            window: Mutex::new(window),
            last_stamp_ms: Mutex::new(now_ms()),
        });
        let thread = {
            let (server, shared) = (Arc::clone(&server), Arc::clone(&shared));
            std::thread::Builder::new()
                .name("rigmap-web".into())
                .spawn(move || serve(local, &server, &shared))
                .map_err(|e| WebError {
                    addr,
                    why: e.to_string(),
                })?
        };
        report::info(format_args!("live view on http://{local}/"));
        Ok(Web {
            shared,
            server,
            thread: Some(thread),
            addr: local,
            buf: String::with_capacity(64 * 1024),
            next: Instant::now(),
            next_depth: Instant::now(),
            has_depth: false,
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// A reload's secret and time window.
    pub fn set_access(&self, secret: Option<Secret>, window: Duration) {
        if let Ok(mut s) = self.shared.secret.lock() {
            *s = secret;
        }
        if let Ok(mut w) = self.shared.window.lock() {
            *w = window;
        }
    }

    /// What changes with the config only (at boot and on a reload: allocating is fine there).
    pub fn set_statics(&self, statics: String, mapping_svg: String) {
        if let Ok(mut s) = self.shared.statics.lock() {
            *s = statics;
        }
        if let Ok(mut s) = self.shared.mapping_svg.lock() {
            *s = mapping_svg;
        }
    }

    /// Whether a new state is due (a few times a second); `buf` is then cleared for it.
    pub fn due(&mut self, now: Instant) -> bool {
        if now < self.next {
            return false;
        }
        self.next = now + Duration::from_secs_f64(1.0 / EVENTS_HZ);
        self.buf.clear();
        true
    }

    /// Hands `buf` over to the server, unless a reader holds the last one right now (then it
    /// goes the next time). Copies into a buffer that keeps its capacity: no allocation once
    /// the state has been its largest.
    pub fn publish(&mut self) {
        if let Ok(mut s) = self.shared.state.try_lock() {
            s.clear();
            s.push_str(&self.buf);
            self.shared.version.fetch_add(1, Ordering::Release);
        }
    }

    /// The source's depth view, copied in by `fill` at most [`DEPTH_HZ`] a second while a
    /// live page is open, unless a request is drawing the last one right now (the loop never
    /// waits: drawing and encoding happen on the request's thread).
    pub fn update_depth(&mut self, now: Instant, fill: impl FnOnce(&mut DepthView) -> bool) {
        if now < self.next_depth || self.shared.live.load(Ordering::Relaxed) == 0 {
            return;
        }
        self.next_depth = now + Duration::from_secs_f64(1.0 / DEPTH_HZ);
        if let Ok(mut v) = self.shared.depth.try_lock() {
            self.has_depth = fill(&mut v);
        }
    }

    /// The page's requests since the last call.
    pub fn requests(&self, each: &mut dyn FnMut(WebRequest)) {
        if let Ok(mut r) = self.shared.requests.try_lock() {
            for q in r.iter() {
                each(*q);
            }
            r.clear();
        }
    }
}

impl Drop for Web {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Ok(s) = self.server.lock() {
            s.unblock();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Serves until stopped. tiny_http's accept thread ends at the first error accepting a
/// connection (a client gone before it was accepted, descriptors run out): then a new server is
/// started on the same address, a second later, and again until one starts.
fn serve(addr: SocketAddr, slot: &Mutex<Arc<tiny_http::Server>>, shared: &Arc<Shared>) {
    let Ok(mut server) = slot.lock().map(|s| Arc::clone(&s)) else {
        return;
    };
    while !shared.stop.load(Ordering::SeqCst) {
        let request = match server.recv_timeout(Duration::from_millis(200)) {
            Ok(Some(r)) => r,
            Ok(None) => continue,
            Err(e) => {
                report::warn(format_args!("live view: {e}; starting its server again"));
                drop(server);
                loop {
                    std::thread::sleep(Duration::from_secs(1));
                    if shared.stop.load(Ordering::SeqCst) {
                        return;
                    }
                    if let Ok(s) = tiny_http::Server::http(addr) {
                        server = Arc::new(s);
                        if let Ok(mut current) = slot.lock() {
                            *current = Arc::clone(&server);
                        }
                        break;
                    }
                }
                continue;
            }
        };
        // The e-stop here and now: its answer is a few bytes, and no crowd of requests may
        // keep it waiting for a thread.
        if *request.method() == tiny_http::Method::Post
            && request.url().split('?').next() == Some("/estop")
        {
            let _ = crate::guard::catch("live view", || answer(request, shared));
            continue;
        }
        if shared.busy.load(Ordering::SeqCst) >= MAX_REQUESTS {
            let _ = request.respond(text(503, "busy: too many requests at once"));
            continue;
        }
        shared.busy.fetch_add(1, Ordering::SeqCst);
        let s = Arc::clone(shared);
        let spawned = std::thread::Builder::new()
            .name("rigmap-web-req".into())
            .spawn(move || {
                let _ = crate::guard::catch("live view", || answer(request, &s));
                s.busy.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            shared.busy.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

type Reply = tiny_http::Response<std::io::Cursor<Vec<u8>>>;

fn header(name: &str, value: &str) -> tiny_http::Header {
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("a valid header")
}

fn reply(status: u16, content_type: &str, body: Vec<u8>) -> Reply {
    tiny_http::Response::from_data(body)
        .with_status_code(status)
        .with_header(header("Content-Type", content_type))
        .with_header(header("Cache-Control", "no-store"))
        .with_header(header("X-Content-Type-Options", "nosniff"))
}

fn text(status: u16, body: &str) -> Reply {
    reply(
        status,
        "text/plain; charset=utf-8",
        body.as_bytes().to_vec(),
    )
}

/// The value of `key` in a query or form text (`a=1&b=2`), percent-decoded.
fn field(text: &str, key: &str) -> Option<String> {
    text.split('&').find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k == key).then(|| percent_decode(v))
    })
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                match u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("x"), 16) {
                    Ok(v) => {
                        out.push(v);
                        i += 2;
                    }
                    Err(_) => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn answer(mut request: tiny_http::Request, shared: &Shared) {
    let url = request.url().to_string();
    let (path, query) = url.split_once('?').unwrap_or((&url, ""));
    if let Some(token) = &shared.token {
        let bearer = request
            .headers()
            .iter()
            .find(|h| h.field.equiv("Authorization"))
            .and_then(|h| h.value.as_str().strip_prefix("Bearer ").map(str::to_string));
        let given = field(query, "token").or(bearer).unwrap_or_default();
        if !token.matches(given.as_bytes()) {
            let _ = request.respond(text(
                401,
                "the live view needs its token: open http://HOST:PORT/?token=... ([service] http_token)",
            ));
            return;
        }
    }
    let header = |name: &'static str| {
        request
            .headers()
            .iter()
            .find(|h| h.field.equiv(name))
            .map(|h| h.value.as_str().to_string())
    };
    let host = header("Host").unwrap_or_default();
    // Another site's page posting here (cross-site), or a name that resolves here only to
    // reach this server from a browser (DNS rebinding): refused.
    // (`null` is a sandboxed or local page: never this one.)
    if let Some(origin) = header("Origin")
        && origin.split_once("://").map(|o| o.1) != Some(host.as_str())
    {
        let _ = request.respond(text(403, "a request from another site's page: refused"));
        return;
    }
    // The name without its port: `[::1]:8080` → `::1`, `127.0.0.1:8080` → `127.0.0.1`.
    let name = match host.strip_prefix('[') {
        Some(v6) => v6.split_once(']').map_or(v6, |h| h.0),
        None => host.rsplit_once(':').map_or(host.as_str(), |h| h.0),
    };
    let literal = name.parse::<std::net::IpAddr>().is_ok();
    if shared.token.is_none() && !(literal || name == "localhost" || host.is_empty()) {
        let _ = request.respond(text(403, "open the live view by address or as localhost"));
        return;
    }
    let method = request.method().clone();
    use tiny_http::Method::{Get, Post};
    let response = match (&method, path) {
        (Get, "/") => reply(200, "text/html; charset=utf-8", INDEX.as_bytes().to_vec()),
        (Get, "/app.js") => reply(
            200,
            "text/javascript; charset=utf-8",
            SCRIPT.as_bytes().to_vec(),
        ),
        (Get, "/style.css") => reply(200, "text/css; charset=utf-8", STYLE.as_bytes().to_vec()),
        (Get, "/state") => {
            let s = shared.state.lock().map(|s| s.clone()).unwrap_or_default();
            if s.is_empty() {
                // The frame loop has not published its first state yet (just started).
                text(503, "starting: no state yet").with_header(self::header("Retry-After", "1"))
            } else {
                reply(200, "application/json", s.into_bytes())
            }
        }
        (Get, "/static") => {
            let s = shared.statics.lock().map(|s| s.clone()).unwrap_or_default();
            reply(200, "application/json", s.into_bytes())
        }
        (Get, "/mapping.svg") => {
            let s = shared
                .mapping_svg
                .lock()
                .map(|s| s.clone())
                .unwrap_or_default();
            reply(200, "image/svg+xml", s.into_bytes())
        }
        (Get, "/depth.png") => {
            let png = shared.depth.lock().ok().and_then(|v| v.png());
            match png {
                Some(png) => reply(200, "image/png", png),
                None => text(
                    404,
                    "no depth frames: the source is not a depth sensor or recording",
                ),
            }
        }
        (Get, "/events") => return events(request, shared),
        (Post, "/estop") => {
            push(shared, WebRequest::Estop);
            text(200, "e-stop engaged")
        }
        (Post, "/release") => {
            let mut body = String::new();
            let _ = request.as_reader().take(1024).read_to_string(&mut body);
            match release(shared, &body) {
                Ok(()) => {
                    push(
                        shared,
                        WebRequest::Release {
                            authenticated: true,
                        },
                    );
                    text(200, "release sent")
                }
                Err(why) => {
                    push(
                        shared,
                        WebRequest::Release {
                            authenticated: false,
                        },
                    );
                    text(403, why)
                }
            }
        }
        (Get | Post, _) => text(404, "not here"),
        _ => text(405, "the live view takes GET, and POST for the e-stop"),
    };
    let _ = request.respond(response);
}

fn push(shared: &Shared, r: WebRequest) {
    if let Ok(mut q) = shared.requests.lock() {
        if q.is_full() && r == WebRequest::Estop {
            // A flood of releases must not crowd out a stop.
            q.clear();
        }
        let _ = q.push(r);
    }
}

/// Checks a release: `stamp` and `mac` (signed in the browser), or `secret` (typed).
fn release(shared: &Shared, body: &str) -> Result<(), &'static str> {
    let secret = shared.secret.lock().ok().and_then(|s| s.clone());
    let Some(secret) = secret else {
        return Err("no [service] secret: the e-stop is released only at the box (SIGUSR2)");
    };
    if let (Some(stamp), Some(mac)) = (field(body, "stamp"), field(body, "mac")) {
        let stamp: i64 = stamp.parse().map_err(|_| "the stamp is not a number")?;
        if !secret.verify(RELEASE_ADDRESS, stamp, &mac) {
            return Err("the signature does not match the secret");
        }
        let mut last = shared.last_stamp_ms.lock().map_err(|_| "busy")?;
        if stamp <= *last {
            return Err("that release was sent before (a replay)");
        }
        let window = shared.window.lock().map(|w| *w).unwrap_or_default();
        if !window.is_zero() && (stamp - now_ms()).unsigned_abs() > window.as_millis() as u64 {
            return Err("the browser's clock is too far from the box's");
        }
        *last = stamp;
        return Ok(());
    }
    match field(body, "secret") {
        Some(s) if secret.matches(s.trim().as_bytes()) => Ok(()),
        Some(_) => Err("that is not the secret"),
        None => Err("a release needs the secret"),
    }
}

/// Server-sent events: the state each time it changes, at most [`EVENTS_HZ`] a second, with a
/// comment every second so a quiet page knows the box is there.
fn events(request: tiny_http::Request, shared: &Shared) {
    if shared.live.fetch_add(1, Ordering::SeqCst) >= MAX_LIVE {
        shared.live.fetch_sub(1, Ordering::SeqCst);
        let _ = request.respond(text(503, "too many live pages open: close one"));
        return;
    }
    let mut w = request.into_writer();
    let mut ok = w
        .write_all(
            b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        )
        .and_then(|()| w.flush())
        .is_ok();
    let mut seen = 0;
    let mut copy = String::new();
    let mut quiet = Instant::now();
    while ok && !shared.stop.load(Ordering::SeqCst) {
        let v = shared.version.load(Ordering::Acquire);
        if v != seen {
            seen = v;
            if let Ok(s) = shared.state.lock() {
                copy.clear();
                copy.push_str(&s);
            }
            ok = w
                .write_all(b"data: ")
                .and_then(|()| w.write_all(copy.as_bytes()))
                .and_then(|()| w.write_all(b"\n\n"))
                .and_then(|()| w.flush())
                .is_ok();
            quiet = Instant::now();
        } else if quiet.elapsed() >= Duration::from_secs(1) {
            ok = w
                .write_all(b": still here\n\n")
                .and_then(|()| w.flush())
                .is_ok();
            quiet = Instant::now();
        }
        std::thread::sleep(Duration::from_secs_f64(1.0 / EVENTS_HZ));
    }
    shared.live.fetch_sub(1, Ordering::SeqCst);
}

/// `s` as a JSON string, appended to `out` (allocating nothing).
pub fn json_str(out: &mut String, s: &str) {
    use std::fmt::Write as _;
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// A number for JSON: non-finite ones are `null`.
pub fn json_num(out: &mut String, x: f64) {
    use std::fmt::Write as _;
    if x.is_finite() {
        let _ = write!(out, "{:.4}", x);
    } else {
        out.push_str("null");
    }
}

/// What the page needs once per config: names, the bone trees, the mapping's picture and the
/// check's warnings, with `generation` (the page reloads these when it changes).
pub fn statics(
    config: &crate::config::Config,
    pipeline: &crate::pipeline::Pipeline,
    generation: u64,
) -> (String, String) {
    let skeleton = config.profile.skeleton();
    let human_bones: Vec<[usize; 2]> = skeleton.bones.iter().map(|b| [b.head, b.tail]).collect();
    let root = skeleton
        .joints
        .iter()
        .position(|j| j.parent.is_none())
        .unwrap_or(0);
    let outputs: Vec<String> = config
        .outputs
        .iter()
        .map(|o| match o {
            crate::output::OutputSettings::Osc(_) => "osc",
            crate::output::OutputSettings::Servo(_) => "servo",
            crate::output::OutputSettings::Vmc(_) => "vmc",
            crate::output::OutputSettings::Dmx(_) => "dmx",
        })
        .map(String::from)
        .collect();
    let statics = serde_json::json!({
        "config": generation,
        "armature": config.armature.name,
        "bone_names": config.armature.bones.iter().map(|b| b.name.as_str()).collect::<Vec<_>>(),
        "profile": config.profile.name(),
        "joint_names": skeleton.joints.iter().map(|j| j.name).collect::<Vec<_>>(),
        "human_bones": human_bones,
        "human_root": root,
        "outputs": outputs,
        "warnings": crate::cmd::check::warnings_of(config, pipeline),
    });
    let svg = crate::mapping::svg::to_svg(
        &pipeline.mapping,
        &format!("{} → {}", config.profile, config.armature.name),
    );
    (statics.to_string(), svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(addr: SocketAddr, path: &str) -> String {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        write!(s, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        out
    }

    #[test]
    fn the_state_is_starting_until_the_loop_publishes_one() {
        let mut w = Web::start(
            "127.0.0.1:0".parse().unwrap(),
            None,
            None,
            Duration::from_secs(30),
        )
        .unwrap();
        let before = get(w.local_addr(), "/state");
        assert!(before.starts_with("HTTP/1.0 503"), "{before}");
        assert!(before.contains("Retry-After: 1"), "{before}");
        assert!(before.ends_with("starting: no state yet"), "{before}");
        assert!(w.due(Instant::now()));
        w.buf.push_str("{\"phase\":\"following\"}");
        w.publish();
        let after = get(w.local_addr(), "/state");
        assert!(after.starts_with("HTTP/1.0 200"), "{after}");
        assert!(after.ends_with("{\"phase\":\"following\"}"), "{after}");
    }

    #[test]
    fn forms_decode() {
        assert_eq!(
            field("a=1&token=x%2By+z", "token").as_deref(),
            Some("x+y z")
        );
        assert_eq!(field("a=1", "token"), None);
        assert_eq!(percent_decode("%zz%4"), "%zz%4");
    }

    #[test]
    fn json_strings_escape() {
        let mut s = String::new();
        json_str(&mut s, "a\"b\\c\n\u{1}");
        assert_eq!(s, r#""a\"b\\c\n\u0001""#);
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v, "a\"b\\c\n\u{1}");
    }
}
