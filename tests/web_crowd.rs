//! The live view under a crowd of browsers, alone in its test binary: tiny_http's connection
//! pool, loaded by the tests beside it, can queue a burst's connections behind long-lived ones
//! (see the README's live view section), which is tiny_http's to fix, not what this checks.

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::run::time_until;
use common::web::{http, start, state};

#[test]
fn a_crowd_of_browsers_cannot_slow_the_service_and_the_estop_still_stops() {
    let (mut r, port, mut board, _slave) = start("");
    // Live pages beyond the limit are turned away, the live ones are not read (until later),
    // and fifty requests come at once. (A request never finished is left out: tiny_http's
    // connection pool can then starve a burst's connections behind it; see the README.)
    let mut pages = Vec::new();
    for _ in 0..12 {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        write!(s, "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
        pages.push(s);
    }
    let burst: Vec<_> = (0..50)
        .map(|_| std::thread::spawn(move || http(port, "GET", "/state", "").0))
        .collect();
    let codes: Vec<u16> = burst.into_iter().map(|t| t.join().unwrap()).collect();
    assert!(
        codes.iter().all(|c| *c == 200 || *c == 503),
        "{codes:?}\n{}",
        r.log_so_far()
    );
    assert!(
        codes.iter().filter(|c| **c == 200).count() >= 10,
        "{codes:?}"
    );
    // The frame rate is counted over the last second: a loaded machine can hold one second up,
    // a loop the pages slowed would stay slow.
    std::thread::sleep(Duration::from_secs(2));
    let mut readings = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline && !readings.iter().any(|f| *f > 25.0) {
        readings.push(state(port)["fps"].as_f64().unwrap());
        std::thread::sleep(Duration::from_millis(500));
    }
    assert!(
        readings.iter().any(|f| *f > 25.0),
        "the frame loop slowed to {readings:?} fps"
    );
    // Some of the pages were turned away (503), the rest are live.
    let mut turned_away = 0;
    for p in &mut pages {
        p.set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        let mut head = [0u8; 12];
        if p.read_exact(&mut head).is_ok() && head.starts_with(b"HTTP/1.1 503") {
            turned_away += 1;
        }
    }
    assert!(turned_away >= 4, "{turned_away} of 12 pages turned away");
    // The e-stop from the page's button (a POST): the servos' pulses stop (Maestro target 0).
    let _ = time_until(&mut board, &[0x84], Duration::from_millis(500));
    let t = Instant::now();
    let (status, body) = http(port, "POST", "/estop", "");
    assert_eq!(status, 200, "{body}");
    let stopped = time_until(
        &mut board,
        &[0x84, 0x00, 0x00, 0x00],
        Duration::from_secs(2),
    );
    assert!(stopped.is_some(), "no pulses-off after the e-stop");
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(state(port)["estop"], true);
    r.signal("TERM");
    r.wait_exit(Duration::from_secs(10));
}
