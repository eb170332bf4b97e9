//! The live view (`[service] http`) over real HTTP from the running service: the page, its
//! state and events, access, the e-stop and its release, and a crowd of browsers (and one that
//! never reads) that must not slow or stall the service. The page in a real browser:
//! `tests/browser.rs`.

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::web::{http, start, state, state_becomes, state_becomes_within};
use serde_json::Value;

#[test]
fn the_page_its_state_and_its_events() {
    let (mut r, port, _board, _slave) = start("");
    let (status, page) = http(port, "GET", "/", "");
    assert_eq!(status, 200);
    assert!(page.contains("E-STOP") && page.contains("app.js"), "{page}");
    for (path, has) in [
        ("/app.js", "EventSource"),
        ("/style.css", "#estop"),
        ("/mapping.svg", "<svg"),
    ] {
        let (status, body) = http(port, "GET", path, "");
        assert_eq!(status, 200, "{path}");
        assert!(body.contains(has), "{path}: {body}");
    }
    let (_, statics) = http(port, "GET", "/static", "");
    let statics: Value = serde_json::from_str(&statics).unwrap();
    assert_eq!(statics["armature"], "lamp");
    assert!(statics["warnings"].as_array().is_some());
    std::thread::sleep(Duration::from_millis(1500));
    let a = state(port);
    assert_eq!(a["source"], "demo");
    assert_eq!(a["source_state"], "open");
    assert_eq!(a["estop"], false);
    assert_eq!(
        a["joints"].as_array().unwrap().len(),
        statics["joint_names"].as_array().unwrap().len(),
        "{a}"
    );
    assert_eq!(
        a["bones"].as_array().unwrap().len(),
        statics["bone_names"].as_array().unwrap().len()
    );
    let channels = |s: &Value| s["outputs"][0]["channels"].as_array().unwrap().clone();
    let ch = channels(&a);
    assert_eq!(ch.len(), 2, "{a}");
    for c in &ch {
        let v = c["value"].as_f64().unwrap();
        assert!(
            (c["min"].as_f64().unwrap()..=c["max"].as_f64().unwrap()).contains(&v),
            "{c}"
        );
        assert_eq!(c["unit"], "µs");
    }
    assert_eq!(ch[0]["bone"], "lower_arm");
    assert_eq!(
        (ch[0]["min"].as_f64(), ch[0]["max"].as_f64()),
        (Some(1100.0), Some(1900.0))
    );
    // The demo performer moves: the channels and joints change.
    std::thread::sleep(Duration::from_millis(700));
    let b = state(port);
    assert_ne!(a["joints"], b["joints"]);
    assert_ne!(channels(&a), channels(&b), "the servo values never changed");
    // Events: the state as it changes, several a second.
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(s, "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut got = Vec::new();
    let start = Instant::now();
    let mut buf = [0u8; 65536];
    let count = |got: &[u8]| {
        let text = String::from_utf8_lossy(got);
        text.matches("\ndata: {").count() + usize::from(text.contains("\r\n\r\ndata: {"))
    };
    // Ten a second: six in 0.6 s, well within three seconds however loaded the machine.
    while start.elapsed() < Duration::from_secs(3) && count(&got) < 6 {
        if let Ok(n) = s.read(&mut buf) {
            got.extend_from_slice(&buf[..n]);
        }
    }
    let text = String::from_utf8_lossy(&got);
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    assert!(text.contains("text/event-stream"));
    let events = count(&got);
    assert!(
        events >= 6,
        "{events} events in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}

#[test]
fn releasing_needs_the_secret_signed_or_typed_and_a_signature_is_taken_once() {
    let secret = "a secret of twenty-four!";
    let (mut r, port, _board, _slave) = start(&format!("secret = {secret:?}"));
    let (status, _) = http(port, "POST", "/estop", "");
    assert_eq!(status, 200);
    state_becomes(port, "estop", true.into());
    let (status, why) = http(port, "POST", "/release", "secret=not+it+at+all+really");
    assert_eq!(status, 403, "{why}");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(state(port)["estop"], true);
    // Signed as the page signs it (HMAC-SHA256 of "/rigmap/web/release\nSTAMP"); OSC's own
    // address does not do here.
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis() as i64;
    let key = rigmap::auth::Secret::new(secret.as_bytes().to_vec());
    let osc = format!("stamp={stamp}&mac={}", key.sign("/rigmap/release", stamp));
    let (status, _) = http(port, "POST", "/release", &osc);
    assert_eq!(status, 403, "OSC's signature is not the page's");
    let stamp = stamp + 1;
    let mac = key.sign(rigmap::service::web::RELEASE_ADDRESS, stamp);
    let signed = format!("stamp={stamp}&mac={mac}");
    let (status, why) = http(port, "POST", "/release", &signed);
    assert_eq!(status, 200, "{why}");
    state_becomes(port, "estop", false.into());
    // The same signature again is a replay.
    http(port, "POST", "/estop", "");
    let (status, why) = http(port, "POST", "/release", &signed);
    assert_eq!(status, 403);
    assert!(why.contains("replay"), "{why}");
    // Typed (a browser without WebCrypto).
    let (status, why) = http(
        port,
        "POST",
        "/release",
        &format!("secret={}", secret.replace(' ', "+")),
    );
    assert_eq!(status, 200, "{why}");
    state_becomes(port, "estop", false.into());
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}

#[test]
fn beyond_the_loopback_it_needs_a_token_and_asks_for_it() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["check", "--set", "service.http=0.0.0.0:8080"])
        .env_remove("RIGMAP_CONFIG")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("service.http") && err.contains("http_token"),
        "{err}"
    );
    let token = "token-of-sixteen-or-more";
    let (mut r, port, _board, _slave) = start(&format!("http_token = {token:?}"));
    let (status, body) = http(port, "GET", "/", "");
    assert_eq!(status, 401, "{body}");
    assert!(body.contains("token"));
    let (status, _) = http(port, "POST", "/estop", "");
    assert_eq!(status, 401, "no e-stop without the token either");
    let (status, page) = http(port, "GET", &format!("/?token={token}"), "");
    assert_eq!(status, 200);
    assert!(page.contains("E-STOP"));
    let (status, _) = http(port, "GET", "/state?token=wrong-token-wrong-token", "");
    assert_eq!(status, 401);
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}

#[test]
fn a_depth_source_shows_its_frame_with_the_users_on_it() {
    let dump = common::root().join("tests/data/depth/fakenect_desk");
    let (mut r, port, _board, _slave) = start(&format!(
        "[source]\nkind = \"replay\"\nfile = {:?}\nloop = true\n",
        dump.display().to_string()
    ));
    // The picture is made while a live page is open.
    let mut page = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(page, "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    // The first frame is tracked before it is shown: a 640×480 frame takes the forest about
    // two seconds in a debug build.
    state_becomes_within(port, "depth", true.into(), Duration::from_secs(30));
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    // HTTP/1.0: the body as it is, not in chunks.
    write!(s, "GET /depth.png HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).unwrap();
    let at = out.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
    assert!(out.starts_with(b"HTTP/1.0 200") || out.starts_with(b"HTTP/1.1 200"));
    let decoder = png::Decoder::new(std::io::Cursor::new(&out[at..]));
    let reader = decoder.read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), (640, 480));
    drop(page);
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}

#[test]
fn another_sites_page_and_a_rebound_name_are_refused() {
    let (mut r, port, _board, _slave) = start("");
    // Once the loop has published its first state (until then /state answers 503, starting).
    state(port);
    let raw = |request: String| {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        s.write_all(request.as_bytes()).unwrap();
        let mut out = String::new();
        let _ = s.read_to_string(&mut out);
        out
    };
    // A page on another site posting the e-stop (cross-site request forgery).
    let forged = raw(format!(
        "POST /estop HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://evil.example\r\nContent-Length: 0\r\n\r\n"
    ));
    assert!(forged.starts_with("HTTP/1.0 403"), "{forged}");
    // A sandboxed or local page (Origin: null) neither.
    let null = raw(format!(
        "POST /estop HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\nOrigin: null\r\nContent-Length: 0\r\n\r\n"
    ));
    assert!(null.starts_with("HTTP/1.0 403"), "{null}");
    // The page's own origin is fine.
    let own = raw(format!(
        "POST /estop HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\nContent-Length: 0\r\n\r\n"
    ));
    assert!(own.starts_with("HTTP/1.0 200"), "{own}");
    // A name that only resolves here to reach this server (DNS rebinding), with no token.
    let rebound = raw("GET /state HTTP/1.0\r\nHost: attacker.example:8080\r\n\r\n".into());
    assert!(rebound.starts_with("HTTP/1.0 403"), "{rebound}");
    let local = raw(format!(
        "GET /state HTTP/1.0\r\nHost: localhost:{port}\r\n\r\n"
    ));
    assert!(local.starts_with("HTTP/1.0 200"), "{local}");
    let v6 = raw("GET /state HTTP/1.0\r\nHost: [::1]\r\n\r\n".into());
    assert!(v6.starts_with("HTTP/1.0 200"), "{v6}");
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}
