//! The hand-over between a source's receiving thread and its reader: only the newest frame
//! (a reader that falls behind gets the latest pose, never a backlog), events in order (the
//! oldest dropped beyond [`EVENT_QUEUE`]), and a failure to report once they are read.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use super::Event;
use crate::skeleton::frame::SkeletonFrame;

/// Events kept for a slow reader.
pub const EVENT_QUEUE: usize = 64;

#[derive(Default)]
struct State {
    latest: Option<SkeletonFrame>,
    events: VecDeque<Event>,
    failed: Option<String>,
}

impl State {
    fn queue(&mut self, e: Event) {
        if self.events.len() >= EVENT_QUEUE {
            self.events.pop_front();
        }
        self.events.push_back(e);
    }
}

pub struct Mailbox {
    state: Mutex<State>,
    cond: Condvar,
}

impl Default for Mailbox {
    fn default() -> Mailbox {
        Mailbox::new()
    }
}

impl Mailbox {
    pub fn new() -> Mailbox {
        Mailbox {
            // Room for every event kept: delivering never allocates.
            state: Mutex::new(State {
                events: VecDeque::with_capacity(EVENT_QUEUE + 1),
                ..State::default()
            }),
            cond: Condvar::new(),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// From the receiving thread: a frame replaces the one not yet read; other events queue,
    /// behind the frame not yet read (a user's last frame is read before they are lost).
    pub fn deliver(&self, e: Event) {
        let mut s = self.lock();
        match e {
            Event::Frame(f) => s.latest = Some(f),
            other => {
                if let Some(f) = s.latest.take() {
                    s.queue(Event::Frame(f));
                }
                s.queue(other);
            }
        }
        self.cond.notify_one();
    }

    /// Runs a source's receiving thread: a panic in it (a bug) stops the thread as a failure
    /// the reader sees, so the service reopens the source instead of waiting on it for ever.
    pub fn guard(&self, what: &str, body: impl FnOnce()) {
        if let Err(panic) = crate::guard::catch(what, body) {
            self.fail(format!("{what} stopped: {panic}"));
        }
    }

    /// From the receiving thread: it has stopped, for this reason (reported after the events).
    pub fn fail(&self, why: String) {
        self.lock().failed = Some(why);
        self.cond.notify_one();
    }

    /// Events in the order delivered, then the newest frame, then the failure; `Ok(None)`
    /// after `timeout`.
    pub fn next(&self, timeout: Duration) -> Result<Option<Event>, Stopped> {
        let deadline = Instant::now() + timeout;
        let mut s = self.lock();
        loop {
            if let Some(e) = s.events.pop_front() {
                return Ok(Some(e));
            }
            if let Some(f) = s.latest.take() {
                return Ok(Some(Event::Frame(f)));
            }
            if let Some(why) = &s.failed {
                return Err(Stopped(why.clone()));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            s = self
                .cond
                .wait_timeout(s, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
    }
}

/// The receiving thread stopped, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Stopped(pub String);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Profile;

    #[test]
    fn a_receiving_thread_that_panics_is_a_failure_the_reader_sees() {
        let m = std::sync::Arc::new(Mailbox::new());
        let t = {
            let m = m.clone();
            std::thread::spawn(move || {
                m.guard("test source", || {
                    m.deliver(Event::UserFound(3));
                    panic!("index out of bounds");
                })
            })
        };
        t.join().expect("the thread itself ends normally");
        assert!(matches!(
            m.next(Duration::ZERO),
            Ok(Some(Event::UserFound(3)))
        ));
        let e = m.next(Duration::ZERO).unwrap_err();
        assert!(
            e.0.contains("test source stopped: index out of bounds"),
            "{e}"
        );
    }

    #[test]
    fn a_frame_not_yet_read_is_read_before_the_event_that_follows_it() {
        let m = Mailbox::new();
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 1.0, 1)));
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 2.0, 1)));
        m.deliver(Event::UserLost(1));
        m.deliver(Event::UserFound(2));
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 3.0, 2)));
        let read: Vec<String> = std::iter::from_fn(|| m.next(Duration::ZERO).unwrap())
            .map(|e| match e {
                Event::Frame(f) => format!("frame {} of {}", f.time_s, f.user),
                other => format!("{other:?}"),
            })
            .collect();
        assert_eq!(
            read,
            [
                "frame 2 of 1",
                "UserLost(1)",
                "UserFound(2)",
                "frame 3 of 2"
            ]
        );
    }

    #[test]
    fn events_in_order_then_the_newest_frame_then_the_failure() {
        let m = Mailbox::new();
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 1.0, 1)));
        m.deliver(Event::UserFound(1));
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 2.0, 1)));
        for k in 0..100 {
            m.deliver(Event::UserLost(k));
        }
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 3.0, 1)));
        m.deliver(Event::Frame(SkeletonFrame::empty(Profile::Nite, 4.0, 1)));
        m.fail("gone".into());
        // The oldest events beyond the queue's length are gone: the frames read before them,
        // UserFound and UserLost 0..36.
        assert!(matches!(
            m.next(Duration::ZERO),
            Ok(Some(Event::UserLost(36)))
        ));
        for _ in 37..100 {
            m.next(Duration::ZERO).unwrap();
        }
        // Of the frames after the events, the newest.
        match m.next(Duration::ZERO) {
            Ok(Some(Event::Frame(f))) => assert_eq!(f.time_s, 4.0),
            other => panic!("{other:?}"),
        }
        assert_eq!(m.next(Duration::ZERO).unwrap_err(), Stopped("gone".into()));
        let quiet = Mailbox::new();
        let t = Instant::now();
        assert!(quiet.next(Duration::from_millis(30)).unwrap().is_none());
        assert!(t.elapsed() >= Duration::from_millis(30));
    }
}
