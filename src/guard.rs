//! The last line against a bug: a panic in one part of rigmap (a source's thread, a servo
//! port's writer, a reload's loader, one frame's retargeting) is caught where that part runs,
//! logged, and turned into an error that part already knows how to survive (a source that
//! failed is reopened, a writer restarts from the pulses it was given, a reload fails and the
//! old configuration stays, a frame is dropped). The release profile unwinds (`panic =
//! "unwind"`, Cargo's default) so that this works; stack overflows are not panics, which is why
//! every decoder bounds its own nesting before anything recurses (see `protocol::osc`).

use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::report;

/// A panic caught: what it said.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Panic(pub String);

/// Runs `body`. A panic in it is logged as `what` and returned as an error holding its message.
///
/// The state `body` touched may be half-updated after a panic (hence `AssertUnwindSafe`): each
/// caller either throws that state away or only reads plain numbers from it.
pub fn catch<T>(what: &str, body: impl FnOnce() -> T) -> Result<T, Panic> {
    catch_unwind(AssertUnwindSafe(body)).map_err(|panic| {
        let message = message(panic.as_ref());
        report::error(format_args!("{what}: a bug stopped it ({message})"));
        Panic(message)
    })
}

/// What a panic said.
pub fn message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_an_error_with_its_message() {
        assert_eq!(catch("test", || 7), Ok(7));
        let e = catch("test", || -> u8 { panic!("bad {}", 42) }).unwrap_err();
        assert_eq!(e, Panic("bad 42".into()));
        let e = catch("test", || -> u8 { std::panic::panic_any(3u8) }).unwrap_err();
        assert_eq!(e.to_string(), "a panic without a message");
    }
}
