//! The live view in a real browser: Debian's Chromium, headless, driven over the DevTools
//! protocol, loads the page from `rigmap run` (the lamp on a Maestro pseudo-terminal, the demo
//! performer), and the test reads the page's DOM as it changes, looks at a screenshot, and
//! presses the e-stop, watching the servo bytes stop.

mod common;

use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::run::time_until;
use common::web::{start, state};
use common::*;
use serde_json::{Value, json};

struct DevTools {
    socket: tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>,
    next: u64,
}

impl DevTools {
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = self.next;
        let msg = json!({"id": id, "method": method, "params": params}).to_string();
        self.socket.send(tungstenite::Message::text(msg)).unwrap();
        loop {
            let m = self.socket.read().unwrap();
            if let tungstenite::Message::Text(t) = m {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                if v["id"] == id {
                    assert!(v.get("error").is_none(), "{method}: {v}");
                    return v["result"].clone();
                }
            }
        }
    }

    /// Evaluates `expr` in the page; its value.
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
        );
        r["result"]["value"].clone()
    }
}

/// The page's view of the show: text the technician reads.
const READ: &str = r##"JSON.stringify({
  source: document.getElementById("source").textContent,
  link: document.getElementById("link").textContent,
  armature: document.getElementById("armature").textContent,
  values: [...document.querySelectorAll("tr.channel td.value")].map(td => td.textContent),
  bones: [...document.querySelectorAll("tr.channel")].map(tr => tr.children[1].textContent),
  human: document.querySelectorAll("#human-front line").length,
  armature_lines: document.querySelectorAll("#arm-front line").length,
  estop: document.getElementById("estop-state").textContent,
  mapping: document.getElementById("mapping").naturalWidth,
})"##;

/// What the page shows, read until `done` says so (or 20 s have passed). Until the page has
/// loaded there is nothing to read (the script throws).
fn read_until(dt: &mut DevTools, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let shown = dt.eval(READ);
        let seen = shown.as_str().map(|s| serde_json::from_str(s).unwrap());
        match seen {
            Some(seen) if done(&seen) || Instant::now() > deadline => return seen,
            None if Instant::now() > deadline => panic!("the page shows nothing: {shown}"),
            _ => std::thread::sleep(Duration::from_millis(100)),
        }
    }
}

#[test]
fn chromium_shows_the_show_and_its_estop_stops_the_servos() {
    let Some(chromium) = peer("chromium", "apt-get install chromium") else {
        return;
    };
    let (mut r, port, mut board, _slave) = start("");
    let profile = scratch("browser", "profile");
    let mut browser = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--remote-debugging-port=0",
            "--window-size=1280,1200",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("about:blank")
        // Chromium's own scratch folders (org.chromium.Chromium.*) go in the profile too, and
        // with it when the test ends.
        .env("TMPDIR", profile.path())
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/..."
    let stderr = std::io::BufReader::new(browser.stderr.take().unwrap());
    let mut ws = None;
    for line in stderr.lines().map_while(Result::ok) {
        if let Some(url) = line.strip_prefix("DevTools listening on ") {
            ws = Some(url.trim().to_string());
            break;
        }
    }
    let ws = ws.expect("chromium's DevTools address");
    let devtools_port = ws
        .split(':')
        .nth(2)
        .unwrap()
        .split('/')
        .next()
        .unwrap()
        .to_string();
    let list: Value = {
        let (status, body) =
            common::web::http_get(&format!("127.0.0.1:{devtools_port}"), "/json/list");
        assert_eq!(status, 200, "{body}");
        serde_json::from_str(&body).unwrap()
    };
    let page = list
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["type"] == "page")
        .expect("a page")["webSocketDebuggerUrl"]
        .as_str()
        .unwrap()
        .to_string();
    let (socket, _) = tungstenite::connect(page).unwrap();
    let mut dt = DevTools { socket, next: 0 };
    dt.call("Page.enable", json!({}));
    dt.call(
        "Page.navigate",
        json!({"url": format!("http://127.0.0.1:{port}/")}),
    );
    // Until the page has loaded, drawn and gone live, however slowly.
    let a = read_until(&mut dt, |a| {
        a["link"] == "live"
            && a["bones"] != json!([])
            && a["human"].as_u64() >= Some(10)
            && a["armature_lines"].as_u64() >= Some(4)
            && a["mapping"].as_u64() > Some(100)
    });
    assert_eq!(a["source"], "demo", "{a}");
    assert_eq!(a["link"], "live", "{a}");
    assert_eq!(a["armature"], "lamp", "{a}");
    assert_eq!(a["bones"], json!(["lower_arm", "shade"]), "{a}");
    assert!(
        a["human"].as_u64().unwrap() >= 10,
        "the performer's bones drawn: {a}"
    );
    assert!(
        a["armature_lines"].as_u64().unwrap() >= 4,
        "the lamp drawn: {a}"
    );
    assert!(
        a["mapping"].as_u64().unwrap() > 100,
        "the mapping picture loaded: {a}"
    );
    // The demo performer moves the lamp: its values change within a few seconds (on a loaded
    // machine the page may take more than one to show the next ones).
    let mut b: Value = a.clone();
    for _ in 0..10 {
        std::thread::sleep(Duration::from_millis(500));
        b = serde_json::from_str(dt.eval(READ).as_str().unwrap()).unwrap();
        if a["values"] != b["values"] {
            break;
        }
    }
    assert_ne!(
        a["values"], b["values"],
        "the channel values on the page never changed"
    );
    // A screenshot, looked at: the performer (yellow) and the lamp (blue) are drawn, the
    // e-stop button (red) is there.
    let shot = dt.call("Page.captureScreenshot", json!({"format": "png"}));
    use base64::Engine as _;
    let png = base64::engine::general_purpose::STANDARD
        .decode(shot["data"].as_str().unwrap())
        .unwrap();
    // The screenshot stays for whoever looks, one file written over by each run.
    let path = std::env::temp_dir().join("rigmap-live-view.png");
    std::fs::write(&path, &png).unwrap();
    if let Some(dir) = std::env::var_os("RIGMAP_SCREENSHOT_DIR") {
        std::fs::write(std::path::Path::new(&dir).join("live-view.png"), &png).unwrap();
    }
    let decoder = png::Decoder::new(std::io::Cursor::new(&png));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    let step = info.color_type.samples();
    let count = |want: [u8; 3]| {
        pixels
            .chunks(step)
            .filter(|p| (0..3).all(|k| (i16::from(p[k]) - i16::from(want[k])).abs() < 40))
            .count()
    };
    assert!(
        count([0xff, 0xcc, 0x55]) > 200,
        "no performer drawn ({})",
        path.display()
    );
    assert!(
        count([0x6f, 0xc3, 0xff]) > 200,
        "no lamp drawn ({})",
        path.display()
    );
    assert!(
        count([0xd4, 0x29, 0x1c]) > 500,
        "no e-stop button ({})",
        path.display()
    );
    // Press the e-stop: the Maestro's pulses stop (target 0 on a channel) within a second.
    let _ = time_until(&mut board, &[0x84], Duration::from_millis(300));
    let t = Instant::now();
    dt.eval("document.getElementById('estop').click(); true");
    let stopped = time_until(
        &mut board,
        &[0x84, 0x00, 0x00, 0x00],
        Duration::from_secs(2),
    );
    assert!(stopped.is_some(), "the servo bytes did not stop");
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    let c = read_until(&mut dt, |c| c["estop"] == "E-STOP engaged");
    assert_eq!(c["estop"], "E-STOP engaged", "{c}");
    assert_eq!(state(port)["estop"], true);
    let _ = browser.kill();
    let _ = browser.wait();
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}
