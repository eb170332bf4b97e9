//! The live view from a test: a running service with it on, and plain HTTP requests.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use serde_json::Value;

use super::run::{Rigmap, pty};
use super::{armature, free_port, scratch_file};

/// A config: the lamp on a Maestro (a pseudo-terminal), the demo performer, the live view.
pub fn config(port: &str, http: u16, extra: &str) -> tempfile::TempPath {
    let path = scratch_file("web", &http.to_string(), ".toml");
    std::fs::write(
        &path,
        format!(
            "[armature]\nfile = {:?}\n[service]\nhttp = \"127.0.0.1:{http}\"\n{extra}\n\
             [safety]\nestop = \"off\"\n\
             [[output.servo]]\ncontroller = \"maestro\"\nmodel = \"mini-maestro-12\"\nport = {port:?}\n\
             [[output.servo.channel]]\nchannel = 0\nbone = \"lower_arm\"\nlimits_us = [1100, 1900]\n\
             [[output.servo.channel]]\nchannel = 1\nbone = \"shade\"\n",
            armature("lamp.toml")
        ),
    )
    .unwrap();
    path
}

/// One HTTP request to rigmap's live view; the status and the body.
pub fn http(port: u16, method: &str, path: &str, body: &str) -> (u16, String) {
    exchange(
        &format!("127.0.0.1:{port}"),
        &format!(
            "{method} {path} HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\nContent-Type: application/x-www-form-urlencoded\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        ),
    )
}

/// A GET to `host:port` (another server than rigmap's, such as a browser's DevTools).
pub fn http_get(addr: &str, path: &str) -> (u16, String) {
    exchange(
        addr,
        &format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"),
    )
}

/// Sends a request, reads the response to its end: its status and body.
fn exchange(addr: &str, request: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).to_string();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (
        status,
        text.split_once("\r\n\r\n").map_or("", |b| b.1).to_string(),
    )
}

/// The service's state, once it has one (503 "starting" until the frame loop publishes its
/// first).
pub fn state(port: u16) -> Value {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let (status, body) = http(port, "GET", "/state", "");
        if status == 503 && body.starts_with("starting") && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(50));
            continue;
        }
        assert_eq!(status, 200, "{body}");
        return serde_json::from_str(&body).unwrap_or_else(|e| panic!("{e}: {body}"));
    }
}

/// Waits (up to 5 s) until the state's `key` is `want`: it is published ten times a second.
pub fn state_becomes(port: u16, key: &str, want: Value) {
    state_becomes_within(port, key, want, Duration::from_secs(5));
}

/// [`state_becomes`], waiting up to `wait`.
pub fn state_becomes_within(port: u16, key: &str, want: Value, wait: Duration) {
    let deadline = Instant::now() + wait;
    loop {
        let now = state(port);
        if now[key] == want {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "{key} is {} not {want}",
            now[key]
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

pub fn start(extra: &str) -> (Rigmap, u16, serialport::TTYPort, serialport::TTYPort) {
    let (board, slave, name) = pty();
    let http = free_port();
    let c = config(&name, http, extra);
    let mut r = Rigmap::start(&["run", "--config", c.to_str().unwrap()], &[]);
    r.wait_log("live view on", Duration::from_secs(20));
    r.wait_log("running", Duration::from_secs(20));
    r.files.push(c);
    (r, http, board, slave)
}
