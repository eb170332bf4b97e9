//! Replays a recorded performance as a live source: a rigmap recording, a BVH file or a Kinect
//! v2 capture, at its own rate (times `speed`), or as fast as it can be read (`speed = 0`),
//! once or looping; as another profile's frames where `profile` asks (see
//! [`crate::skeleton::convert`]).
//!
//! At its own rate, frames fall due by their timestamps; a reader that falls behind gets the
//! newest frame due, not every frame in turn (events are never skipped). At the end: with
//! `loop`, from the start again; without, the followed user is lost and then
//! [`SourceError::Finished`].

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::{Event, Source, SourceError, TakeError, read_take, recording};
use crate::skeleton::Profile;
use crate::skeleton::convert::Converter;

#[derive(Debug, Clone, PartialEq)]
pub struct ReplaySettings {
    pub file: PathBuf,
    /// 1.0 for the recorded rate; 0 for as fast as possible.
    pub speed: f64,
    pub looping: bool,
    /// Play the file as this profile's tracker would give it (a BVH clip as NiTE frames, for
    /// a Kinect config): `[skeleton] profile` or `--skeleton` naming another profile than the
    /// file's. `None`: the file's own.
    pub profile: Option<Profile>,
    /// A depth file's tracker (`None`: rigmap's best open one).
    pub tracker: Option<super::Tracker>,
    /// A depth file's frames 640 columns wide or wider are tracked at half their size
    /// (`tracker_resolution = "half"`).
    pub half: bool,
    /// Of the people tracked in a depth file, whom to follow, and whether to mirror them, as
    /// a Kinect source's `follow` and `mirror` say.
    pub follow: super::follow::Follow,
    pub mirror: bool,
}

pub struct ReplaySource {
    profile: Profile,
    entries: Vec<(f64, Event)>,
    name: String,
    speed: f64,
    looping: bool,
    next: usize,
    /// Wall time of the recording's time zero in this pass.
    zero: Instant,
    first_t: f64,
    ended: bool,
    /// Added to frame times from the second pass on, so time keeps running forward.
    offset_s: f64,
}

impl ReplaySource {
    pub fn open(settings: &ReplaySettings) -> Result<ReplaySource, SourceError> {
        let (mut profile, mut entries) = load(&settings.file)?;
        if let Some(to) = settings.profile.filter(|&to| to != profile) {
            let c = Converter::new(profile, to).ok_or_else(|| TakeError::Invalid {
                path: settings.file.clone(),
                message: format!("its {profile} frames cannot be played as {to} frames"),
            })?;
            for (_, e) in &mut entries {
                if let Event::Frame(f) = e {
                    *f = c.convert(f);
                }
            }
            profile = to;
        }
        if !entries.iter().any(|(_, e)| matches!(e, Event::Frame(_))) {
            return Err(TakeError::Invalid {
                path: settings.file.clone(),
                message: "no frames to replay".into(),
            }
            .into());
        }
        let first_t = entries.first().map_or(0.0, |e| e.0);
        Ok(ReplaySource {
            profile,
            entries,
            name: format!("replay {}", settings.file.display()),
            speed: settings.speed.max(0.0),
            looping: settings.looping,
            next: 0,
            zero: Instant::now(),
            first_t,
            ended: false,
            offset_s: 0.0,
        })
    }
}

/// A recording's entries, or a motion file's frames with the user found at the start.
fn load(path: &Path) -> Result<(Profile, Vec<(f64, Event)>), SourceError> {
    let is_recording = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("jsonl"));
    if is_recording {
        let r = recording::read(path)?;
        return Ok((r.profile, r.entries));
    }
    let m = read_take(path)?;
    let mut entries = Vec::with_capacity(m.frames.len() + 1);
    if let Some(f) = m.frames.first() {
        entries.push((f.time_s, Event::UserFound(f.user)));
    }
    entries.extend(m.frames.into_iter().map(|f| (f.time_s, Event::Frame(f))));
    Ok((m.profile, entries))
}

impl Source for ReplaySource {
    fn profile(&self) -> Profile {
        self.profile
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, SourceError> {
        if self.next >= self.entries.len() {
            if self.looping {
                // One frame interval between the last frame and the first of the next pass.
                let last = self.entries.last().map_or(self.first_t, |e| e.0);
                let step = (last - self.first_t) / self.entries.len().max(1) as f64;
                self.offset_s += last - self.first_t + step;
                self.next = 0;
                self.zero = Instant::now();
            } else if !self.ended {
                self.ended = true;
                let user = self.entries.iter().rev().find_map(|(_, e)| {
                    if let Event::Frame(f) = e {
                        Some(f.user)
                    } else {
                        None
                    }
                });
                if let Some(u) = user {
                    return Ok(Some(Event::UserLost(u)));
                }
            } else {
                return Err(SourceError::Finished(self.name.clone()));
            }
        }
        if self.speed <= 0.0 {
            let e = self.take();
            return Ok(Some(e));
        }
        let due = |t: f64, zero: Instant, first: f64, speed: f64| {
            zero + Duration::from_secs_f64(((t - first) / speed).max(0.0))
        };
        let (t, _) = &self.entries[self.next];
        let at = due(*t, self.zero, self.first_t, self.speed);
        let now = Instant::now();
        if at > now {
            if at - now > timeout {
                std::thread::sleep(timeout);
                return Ok(None);
            }
            std::thread::sleep(at - now);
        }
        // Skip frames that are already stale (a later frame is due too); never skip events.
        let now = Instant::now();
        while self.next + 1 < self.entries.len()
            && matches!(self.entries[self.next].1, Event::Frame(_))
            && matches!(self.entries[self.next + 1].1, Event::Frame(_))
            && due(
                self.entries[self.next + 1].0,
                self.zero,
                self.first_t,
                self.speed,
            ) <= now
        {
            self.next += 1;
        }
        Ok(Some(self.take()))
    }
}

impl ReplaySource {
    /// The next entry, frame times shifted into the current pass.
    fn take(&mut self) -> Event {
        let mut e = self.entries[self.next].1.clone();
        self.next += 1;
        if let Event::Frame(f) = &mut e {
            f.time_s += self.offset_s;
        }
        e
    }
}
