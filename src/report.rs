//! Messages for the technician, on standard error: `rigmap: <what>: <message>`. Under systemd
//! (when `JOURNAL_STREAM` says standard error is the journal) each line starts with its syslog
//! priority, `<3>` error, `<4>` warning, `<6>` information, so `journalctl -p warning` finds
//! them. Nothing here allocates when the message is formatted from plain arguments.

use std::fmt;
use std::io::Write;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// A live status line is on the terminal: messages clear it first (the next status redraws it).
static STATUS_LINE: AtomicBool = AtomicBool::new(false);

pub fn status_line_shown(shown: bool) {
    STATUS_LINE.store(shown, Ordering::Relaxed);
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Error = 3,
    Warning = 4,
    Info = 6,
}

fn journal() -> bool {
    static JOURNAL: OnceLock<bool> = OnceLock::new();
    *JOURNAL.get_or_init(|| std::env::var_os("JOURNAL_STREAM").is_some())
}

pub fn emit(level: Level, args: fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    if STATUS_LINE.load(Ordering::Relaxed) {
        let _ = write!(err, "\r\x1b[K");
    }
    let _ = if journal() {
        writeln!(err, "<{}>rigmap: {args}", level as u8)
    } else {
        writeln!(err, "rigmap: {args}")
    };
}

pub fn error(args: fmt::Arguments<'_>) {
    emit(Level::Error, args);
}

pub fn warn(args: fmt::Arguments<'_>) {
    emit(Level::Warning, args);
}

pub fn info(args: fmt::Arguments<'_>) {
    emit(Level::Info, args);
}
