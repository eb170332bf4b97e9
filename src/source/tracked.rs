//! Depth frames become a performer: a depth source (a sensor through OpenNI2 or libfreenect, or
//! any depth file) read in the frame loop's own thread, each frame given to a tracker
//! ([`crate::track`]), the followed user's skeleton delivered as a nite frame.
//!
//! Users come and go as the tracker keeps its ids: a user seen is found (and followed, as
//! `follow` says); the followed user unseen for [`OUT_OF_VIEW_S`] is out of view, and in view
//! again when seen; one unseen for [`LOST_AFTER_S`] is lost; at the end of a file every user is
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
/// The followed user not reported for this long is out of view.
pub const OUT_OF_VIEW_S: f64 = 0.2;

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
    /// The followed user, when the last frames did not show them: who, since when, and
    /// whether they have been said to be out of view.
    unseen: Option<(u32, f64, bool)>,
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
            users: Vec::with_capacity(crate::track::segment::MAX_PEOPLE),
            follower: Follower::new(follow, LOST_AFTER_S),
            pending: heapless::Deque::new(),
            mirror,
            ended: false,
            unseen: None,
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

/// A depth source's last frame and what its tracker made of it, for the live view: copied by
/// the frame loop into buffers that keep their size (no allocation once sized), drawn and
/// encoded by whoever wants the picture ([`DepthView::png`]), off the loop.
#[derive(Debug, Clone, Default)]
pub struct DepthView {
    pub info: Option<crate::depth::DepthInfo>,
    pub frame: Option<DepthFrame>,
    /// Per pixel: 0, or 1 + the index of the user it belongs to.
    pub tints: Vec<u8>,
    /// Each user's nite joints, sensor millimetres.
    pub users: heapless::Vec<[[f64; 3]; 15], 8>,
}

impl DepthView {
    /// The picture: depth as grey, each user tinted, their skeletons in red; PNG.
    pub fn png(&self) -> Option<Vec<u8>> {
        let (info, frame) = (self.info.as_ref()?, self.frame.as_ref()?);
        let tints = (self.tints.len() == frame.depth_mm.len()).then_some(self.tints.as_slice());
        let mut rgb = crate::depth::picture::rgb(frame, tints);
        let names = &Profile::Nite.skeleton().joints;
        for u in &self.users {
            let joints = names
                .iter()
                .zip(u)
                .map(|(j, p)| (j.name.to_string(), *p))
                .collect();
            crate::depth::picture::skeleton(&mut rgb, info, Profile::Nite, &joints, [255, 0, 0]);
        }
        crate::depth::picture::encode_rgb(info.width, info.height, &rgb).ok()
    }
}

impl Source for TrackedSource {
    fn profile(&self) -> Profile {
        Profile::Nite
    }

    fn depth_view(&self, view: &mut DepthView) -> bool {
        let info = self.depth.info();
        if view.info.as_ref() != Some(info) {
            view.info = Some(info.clone());
        }
        let frame = view
            .frame
            .get_or_insert_with(|| DepthFrame::new(self.frame.width, self.frame.height));
        frame.width = self.frame.width;
        frame.height = self.frame.height;
        frame.time_s = self.frame.time_s;
        frame.seq = self.frame.seq;
        frame.depth_mm.clear();
        frame.depth_mm.extend_from_slice(&self.frame.depth_mm);
        view.tints.clear();
        if let Some((labels, people)) = self.tracker.labels() {
            view.tints.extend(labels.iter().map(|&l| {
                people
                    .iter()
                    .position(|&p| p == l && l != 0)
                    .map_or(0, |k| (k + 1) as u8)
            }));
        }
        view.users.clear();
        for u in &self.users {
            let mut joints = [[0.0; 3]; 15];
            for (slot, j) in joints.iter_mut().zip(&u.skeleton.joints) {
                let p = crate::track::to_sensor(&j.position);
                *slot = [p.x, p.y, p.z];
            }
            let _ = view.users.push(joints);
        }
        true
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
                // The followed user kept but not seen for [`OUT_OF_VIEW_S`] is out of view
                // until seen again (or lost, or someone else is followed); a frame or two
                // missed says nothing.
                let followed = self.follower.followed();
                let seen = followed.is_some_and(|id| self.users.iter().any(|u| u.id == id));
                self.unseen = match (followed, self.unseen) {
                    (None, _) => None,
                    (Some(id), Some((was, _, said))) if seen && id == was => {
                        if said {
                            out(Event::UserInView(id));
                        }
                        None
                    }
                    (Some(_), _) if seen => None,
                    (Some(id), Some((was, since, said))) if id == was => {
                        if !said && now - since >= OUT_OF_VIEW_S {
                            out(Event::UserOutOfView(id));
                            Some((id, since, true))
                        } else {
                            Some((id, since, said))
                        }
                    }
                    (Some(id), _) => Some((id, now, false)),
                };
                if let Some(id) = followed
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
