//! Which performer to follow when a tracker sees several: shared by the OSC and Kinect
//! sources.
//!
//! - `"first"`: the performer tracked longest (when they leave, the next longest);
//! - `"nearest"`: the performer nearest the sensor's centre line, switching only when another
//!   is nearer by [`HYSTERESIS_M`], so two performers side by side do not flicker;
//! - a user id: that one, when present.
//!
//! A performer is lost when the tracker says so, or after `lost_after_s` without a frame.
//! At most [`MAX_USERS`] are kept: a flood of ids cannot grow memory.

use super::Event;

pub const MAX_USERS: usize = 16;
pub const HYSTERESIS_M: f64 = 0.25;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Follow {
    First,
    Nearest,
    User(u32),
}

/// As `[source] follow` and `rigmap track-eval --follow` write it: `first`, `nearest`, or the id.
impl std::fmt::Display for Follow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Follow::First => f.write_str("first"),
            Follow::Nearest => f.write_str("nearest"),
            Follow::User(id) => write!(f, "{id}"),
        }
    }
}

impl Follow {
    /// As a TOML value: `"first"`, `"nearest"`, or the id bare.
    pub fn as_toml(&self) -> String {
        match self {
            Follow::User(id) => id.to_string(),
            named => format!("{:?}", named.to_string()),
        }
    }
}

impl std::str::FromStr for Follow {
    type Err = String;

    fn from_str(s: &str) -> Result<Follow, String> {
        match s {
            "first" => Ok(Follow::First),
            "nearest" => Ok(Follow::Nearest),
            _ => s
                .parse()
                .map(Follow::User)
                .map_err(|_| format!("{s:?}: expected first, nearest or a user id")),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Tracked {
    id: u32,
    first_s: f64,
    last_s: f64,
    off_axis_m: f64,
}

/// The users a tracker reports, and the one followed.
#[derive(Debug, Clone)]
pub struct Follower {
    policy: Follow,
    lost_after_s: f64,
    users: heapless::Vec<Tracked, MAX_USERS>,
    followed: Option<u32>,
}

impl Follower {
    pub fn new(policy: Follow, lost_after_s: f64) -> Follower {
        Follower {
            policy,
            lost_after_s,
            users: heapless::Vec::new(),
            followed: None,
        }
    }

    pub fn followed(&self) -> Option<u32> {
        self.followed
    }

    pub fn users(&self) -> impl Iterator<Item = u32> + '_ {
        self.users.iter().map(|u| u.id)
    }

    pub fn knows(&self, id: u32) -> bool {
        self.users.iter().any(|u| u.id == id)
    }

    /// A user was seen (`off_axis_m`: their distance from the sensor's centre line, if
    /// known). Returns false when there is no room for a new user.
    pub fn seen(
        &mut self,
        id: u32,
        now_s: f64,
        off_axis_m: Option<f64>,
        out: &mut dyn FnMut(Event),
    ) -> bool {
        match self.users.iter_mut().find(|u| u.id == id) {
            Some(u) => {
                u.last_s = now_s;
                if let Some(d) = off_axis_m {
                    u.off_axis_m = d;
                }
            }
            None => {
                let fresh = Tracked {
                    id,
                    first_s: now_s,
                    last_s: now_s,
                    off_axis_m: off_axis_m.unwrap_or(f64::INFINITY),
                };
                if self.users.push(fresh).is_err() {
                    return false;
                }
            }
        }
        self.choose(out);
        true
    }

    /// The tracker lost a user.
    pub fn lost(&mut self, id: u32, out: &mut dyn FnMut(Event)) {
        if let Some(k) = self.users.iter().position(|u| u.id == id) {
            self.users.swap_remove(k);
            if self.followed == Some(id) {
                self.followed = None;
                out(Event::UserLost(id));
            }
            self.choose(out);
        }
    }

    /// Users silent for `lost_after_s` are lost.
    pub fn tick(&mut self, now_s: f64, out: &mut dyn FnMut(Event)) {
        while let Some(u) = self
            .users
            .iter()
            .find(|u| now_s - u.last_s > self.lost_after_s)
        {
            let id = u.id;
            self.lost(id, out);
        }
    }

    fn choose(&mut self, out: &mut dyn FnMut(Event)) {
        let pick = match self.policy {
            Follow::User(id) => self.knows(id).then_some(id),
            Follow::First => match self.followed {
                Some(f) if self.knows(f) => Some(f),
                _ => self
                    .users
                    .iter()
                    .min_by(|a, b| a.first_s.total_cmp(&b.first_s))
                    .map(|u| u.id),
            },
            Follow::Nearest => {
                let best = self
                    .users
                    .iter()
                    .min_by(|a, b| a.off_axis_m.total_cmp(&b.off_axis_m));
                let current = self
                    .followed
                    .and_then(|f| self.users.iter().find(|u| u.id == f));
                match (current, best) {
                    (Some(c), Some(b)) if b.off_axis_m + HYSTERESIS_M < c.off_axis_m => Some(b.id),
                    (Some(c), _) => Some(c.id),
                    (None, b) => b.map(|b| b.id),
                }
            }
        };
        if pick != self.followed {
            if let Some(old) = self.followed
                && self.knows(old)
            {
                out(Event::UserLost(old));
            }
            self.followed = pick;
            if let Some(id) = pick {
                out(Event::UserFound(id));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(
        f: &mut Follower,
        step: impl FnOnce(&mut Follower, &mut dyn FnMut(Event)),
    ) -> Vec<Event> {
        let mut out = Vec::new();
        step(f, &mut |e| out.push(e));
        out
    }

    #[test]
    fn first_keeps_the_longest_tracked() {
        let mut f = Follower::new(Follow::First, 1.0);
        assert_eq!(
            run(&mut f, |f, o| {
                f.seen(3, 0.0, None, o);
            }),
            vec![Event::UserFound(3)]
        );
        assert!(
            run(&mut f, |f, o| {
                f.seen(4, 0.1, None, o);
            })
            .is_empty()
        );
        assert_eq!(
            run(&mut f, |f, o| f.lost(3, o)),
            vec![Event::UserLost(3), Event::UserFound(4)]
        );
        assert_eq!(run(&mut f, |f, o| f.tick(5.0, o)), vec![Event::UserLost(4)]);
    }

    #[test]
    fn a_given_user_only() {
        let mut f = Follower::new(Follow::User(9), 1.0);
        run(&mut f, |f, o| {
            f.seen(1, 0.0, None, o);
        });
        assert_eq!(f.followed(), None);
        run(&mut f, |f, o| {
            f.seen(9, 0.0, None, o);
        });
        assert_eq!(f.followed(), Some(9));
    }

    #[test]
    fn room_is_bounded() {
        let mut f = Follower::new(Follow::First, 1.0);
        let kept = (0..100)
            .filter(|&id| f.seen(id, 0.0, None, &mut |_| {}))
            .count();
        assert_eq!(kept, MAX_USERS);
    }

    #[test]
    fn rules_read_as_they_are_written() {
        for rule in ["first", "nearest", "12"] {
            let f: Follow = rule.parse().unwrap();
            assert_eq!(f.to_string(), rule);
        }
        assert_eq!("12".parse::<Follow>(), Ok(Follow::User(12)));
        assert_eq!(Follow::Nearest.as_toml(), "\"nearest\"");
        assert_eq!(Follow::User(12).as_toml(), "12");
        let e = "-1".parse::<Follow>().unwrap_err();
        assert_eq!(e, "\"-1\": expected first, nearest or a user id");
    }
}
