//! Depth frames become a performer: a depth source (a sensor through OpenNI2 or libfreenect, or
//! any depth file) read in the frame loop's own thread, each frame given to a tracker
//! ([`crate::track`]), the followed user's skeleton delivered as a nite frame.
//!
//! Users come and go as the tracker keeps its ids: a user seen is found (and followed, as
//! `follow` says), one unseen for [`LOST_AFTER_S`] is lost; at the end of a file every user is
//! lost, then the source is finished. `mirror` exchanges left and right, as for NiTE.

use std::time::Duration;

use super::follow::Follower;
use super::{Event, Follow, Source, SourceError};
use crate::depth::{DepthFrame, DepthSource, Read};
use crate::skeleton::Profile;
use crate::skeleton::frame::SkeletonFrame;
use crate::track::{TrackedUser, Tracker};

/// A user the tracker has not reported for this long is lost.
pub const LOST_AFTER_S: f64 = 1.0;

pub struct TrackedSource {
    name: String,
    depth: Box<dyn DepthSource>,
    tracker: Box<dyn Tracker>,
    frame: DepthFrame,
    users: Vec<TrackedUser>,
    follower: Follower,
    pending: heapless::Deque<Event, 16>,
    mirror: bool,
    ended: bool,
}

impl TrackedSource {
    pub fn new(
        depth: Box<dyn DepthSource>,
        tracker: Box<dyn Tracker>,
        follow: Follow,
        mirror: bool,
    ) -> TrackedSource {
        let info = depth.info().clone();
        TrackedSource {
            name: format!("{} tracked by {}", info.sensor, tracker.name()),
            frame: DepthFrame::new(info.width, info.height),
            depth,
            tracker,
            users: Vec::with_capacity(8),
            follower: Follower::new(follow, LOST_AFTER_S),
            pending: heapless::Deque::new(),
            mirror,
            ended: false,
        }
    }

    /// Queues an event; a full queue (a reader far behind) drops its oldest.
    fn push(pending: &mut heapless::Deque<Event, 16>, e: Event) {
        if pending.is_full() {
            let _ = pending.pop_front();
        }
        let _ = pending.push_back(e);
    }
}

/// The skeleton as a mirror would show it: left and right exchanged, +X negated.
fn mirrored(frame: &SkeletonFrame) -> SkeletonFrame {
    let skeleton = frame.profile.skeleton();
    let mut out = frame.clone();
    for (i, slot) in out.joints.iter_mut().enumerate() {
        let mut j = frame.joints[skeleton.mirror_of(i)];
        j.position.x = -j.position.x;
        j.orientation = None;
        *slot = j;
    }
    out
}

impl Source for TrackedSource {
    fn profile(&self) -> Profile {
        Profile::Nite
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, SourceError> {
        if let Some(e) = self.pending.pop_front() {
            return Ok(Some(e));
        }
        if self.ended {
            return Err(SourceError::Finished(self.name.clone()));
        }
        let read = self
            .depth
            .read(&mut self.frame, timeout)
            .map_err(|e| SourceError::Open {
                source_name: self.name.clone(),
                message: e.to_string(),
            })?;
        let pending = &mut self.pending;
        let mut out = |e: Event| Self::push(pending, e);
        match read {
            Read::Waiting => {}
            Read::Ended => {
                let ids: heapless::Vec<u32, 16> = self.follower.users().take(16).collect();
                for id in ids {
                    self.follower.lost(id, &mut out);
                }
                self.ended = true;
            }
            Read::Frame => {
                let info = self.depth.info();
                self.tracker.track(info, &self.frame, &mut self.users);
                let now = self.frame.time_s;
                let torso = Profile::Nite
                    .skeleton()
                    .joints
                    .iter()
                    .position(|j| j.name == "torso")
                    .unwrap_or(0);
                for u in &self.users {
                    let off_axis = u.skeleton.joints[torso].position.x.abs();
                    self.follower.seen(u.id, now, Some(off_axis), &mut out);
                }
                self.follower.tick(now, &mut out);
                if let Some(id) = self.follower.followed()
                    && let Some(u) = self.users.iter().find(|u| u.id == id)
                {
                    let mut f = if self.mirror {
                        mirrored(&u.skeleton)
                    } else {
                        u.skeleton.clone()
                    };
                    f.time_s = now;
                    f.user = id;
                    out(Event::Frame(f));
                }
            }
        }
        Ok(self.pending.pop_front())
    }
}
