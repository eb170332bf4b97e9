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

/// An error and its causes on one line, each said once: a cause whose words its error already
/// says (`x.glb: cannot read the armature: No such file or directory`) is not repeated.
pub fn one_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_says_each_cause_once() {
        let io = std::io::Error::from(std::io::ErrorKind::NotFound);
        let e = crate::armature::ArmatureError::Io {
            path: "rig.glb".into(),
            source: io,
        };
        let line = one_line(&e);
        assert_eq!(line.matches("not found").count(), 1, "{line}");
        let wrapped = anyhow::Error::from(e).context("loading the config");
        let line = one_line(wrapped.as_ref());
        assert!(
            line.starts_with("loading the config: rig.glb: cannot read"),
            "{line}"
        );
        assert_eq!(line.matches("not found").count(), 1, "{line}");
    }
}
