//! The demo performer: a person, made up, who moves through a 24-second routine and starts
//! again: waves with the right arm, then the left, reaches forward with both while bending at
//! the waist, then steps on the spot swinging the arms, with breathing and a little sway
//! throughout. kinect-v1 frames at 30 per second, so the default config runs on any machine.
//!
//! The routine is joint rotations turned into joint positions by forward kinematics over the
//! profile's rest pose, each movement eased in and out so that nothing jumps, including from
//! the end of the loop to its start (both are the arms-down idle pose).

use std::f64::consts::PI;
use std::time::{Duration, Instant};

use nalgebra::{Rotation3, Unit, Vector3};

use super::{Event, Source, SourceError};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, MAX_JOINTS, SkeletonFrame};

/// Length of the routine.
pub const LOOP_S: f64 = 24.0;
pub const RATE_HZ: f64 = 30.0;

fn rot(axis: Vector3<f64>, deg: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(axis), deg.to_radians())
}

/// 0 outside `[a, b]`, rising smoothly to 1 within the first and falling in the last `ease`
/// seconds.
fn window(t: f64, a: f64, b: f64, ease: f64) -> f64 {
    let up = ((t - a) / ease).clamp(0.0, 1.0);
    let down = ((b - t) / ease).clamp(0.0, 1.0);
    let s = up.min(down);
    0.5 - 0.5 * (PI * s).cos()
}

/// The demo performer's pose at `t` seconds.
pub fn pose_at(t: f64) -> SkeletonFrame {
    let profile = Profile::KinectV1;
    let s = profile.skeleton();
    let u = t.rem_euclid(LOOP_S);
    let j = |name: &str| {
        s.joints
            .iter()
            .position(|x| x.name == name)
            .expect("kinect-v1 joint")
    };
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());

    let wave_r = window(u, 0.5, 6.0, 1.0);
    let wave_l = window(u, 6.5, 12.0, 1.0);
    let reach = window(u, 12.5, 17.5, 1.2);
    let step = window(u, 18.0, 23.5, 1.0);
    let wave = (2.0 * PI * 1.5 * u).sin();
    let stride = (2.0 * PI * 0.8 * u).sin();
    let breathe = (2.0 * PI * 0.25 * t).sin();

    // A rotation per joint, turning everything below it, in performer axes at rest.
    // Fixed arrays: a frame allocates nothing.
    let mut local = [Rotation3::identity(); MAX_JOINTS];
    // Arms hang at rest (75° down from the T-pose), rise to wave, and come forward to reach.
    local[j("ShoulderRight")] =
        rot(x, -80.0 * reach) * rot(z, 75.0 - 135.0 * wave_r + 10.0 * stride * step);
    local[j("ShoulderLeft")] =
        rot(x, -80.0 * reach) * rot(z, -75.0 + 135.0 * wave_l - 10.0 * stride * step);
    local[j("ElbowRight")] = rot(z, -35.0 * wave * wave_r) * rot(y, 20.0 * (1.0 - wave_r));
    local[j("ElbowLeft")] = rot(z, 35.0 * wave * wave_l) * rot(y, -20.0 * (1.0 - wave_l));
    local[j("WristRight")] = rot(z, -15.0 * wave * wave_r);
    local[j("WristLeft")] = rot(z, 15.0 * wave * wave_l);
    // Bending forward to reach, a breath, a sway.
    local[j("Spine")] =
        rot(x, 25.0 * reach + 2.0 * breathe) * rot(z, 3.0 * (2.0 * PI * 0.1 * t).sin());
    local[j("ShoulderCenter")] = rot(x, -10.0 * reach);
    // Stepping: thighs swing opposite, knees bend on the swing forward.
    local[j("HipLeft")] = rot(x, -25.0 * stride * step);
    local[j("HipRight")] = rot(x, 25.0 * stride * step);
    local[j("KneeLeft")] = rot(x, 40.0 * stride.max(0.0) * step);
    local[j("KneeRight")] = rot(x, 40.0 * (-stride).max(0.0) * step);
    local[j("AnkleLeft")] = rot(x, -10.0 * stride.max(0.0) * step);
    local[j("AnkleRight")] = rot(x, -10.0 * (-stride).max(0.0) * step);

    // Forward kinematics over the joint tree (parents come first in the profile).
    let mut world = [Rotation3::identity(); MAX_JOINTS];
    let mut frame = SkeletonFrame::empty(profile, t, 1);
    let sway = Vector3::new(
        0.02 * (2.0 * PI * 0.1 * t).sin(),
        0.01 * breathe.abs() * step,
        0.0,
    );
    for (i, joint) in s.joints.iter().enumerate() {
        let (position, turn) = match joint.parent {
            None => (joint.rest + sway, local[i]),
            Some(p) => (
                frame.joints[p].position + world[p] * (joint.rest - s.joints[p].rest),
                world[p] * local[i],
            ),
        };
        world[i] = turn;
        frame.joints[i] = JointSample::tracked(position);
    }
    frame
}

/// The demo performer as a live source, in real time.
pub struct DemoSource {
    start: Instant,
    next_frame: u64,
    announced: bool,
}

impl DemoSource {
    pub fn new() -> DemoSource {
        DemoSource {
            start: Instant::now(),
            next_frame: 0,
            announced: false,
        }
    }
}

impl Default for DemoSource {
    fn default() -> DemoSource {
        DemoSource::new()
    }
}

impl Source for DemoSource {
    fn profile(&self) -> Profile {
        Profile::KinectV1
    }

    fn name(&self) -> String {
        "demo".into()
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, SourceError> {
        if !self.announced {
            self.announced = true;
            return Ok(Some(Event::UserFound(1)));
        }
        let due = Duration::from_secs_f64(self.next_frame as f64 / RATE_HZ);
        let elapsed = self.start.elapsed();
        if due > elapsed {
            let wait = due - elapsed;
            if wait > timeout {
                std::thread::sleep(timeout);
                return Ok(None);
            }
            std::thread::sleep(wait);
        }
        // A slow reader skips frames rather than falling behind.
        let now = self.start.elapsed().as_secs_f64();
        self.next_frame = self.next_frame.max((now * RATE_HZ).floor() as u64) + 1;
        let t = (self.next_frame - 1) as f64 / RATE_HZ;
        Ok(Some(Event::Frame(pose_at(t))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle(f: &SkeletonFrame, a: &str, b: &str) -> Vector3<f64> {
        f.joint(b).unwrap().position - f.joint(a).unwrap().position
    }

    #[test]
    fn bone_lengths_are_kept() {
        let s = Profile::KinectV1.skeleton();
        for k in 0..(LOOP_S * 10.0) as usize {
            let f = pose_at(k as f64 / 10.0);
            for (i, b) in s.bones.iter().enumerate() {
                let rest = (s.tail(i) - s.head(i)).norm();
                let now = (f.joints[b.tail].position - f.joints[b.head].position).norm();
                assert!((rest - now).abs() < 1e-9, "{}", b.name);
            }
        }
    }

    #[test]
    fn it_waves_reaches_and_steps() {
        // Waving: the right hand above the head.
        let f = pose_at(3.0);
        assert!(f.joint("HandRight").unwrap().position.y > f.joint("Head").unwrap().position.y);
        assert!(
            f.joint("HandLeft").unwrap().position.y
                < f.joint("HipCenter").unwrap().position.y + 0.2
        );
        let f = pose_at(9.0);
        assert!(f.joint("HandLeft").unwrap().position.y > f.joint("Head").unwrap().position.y);
        // Reaching: hands in front.
        let f = pose_at(15.0);
        assert!(angle(&f, "ShoulderLeft", "HandLeft").z > 0.4);
        // Stepping: the knees take turns.
        // Half a stride apart (0.8 strides a second).
        let (a, b) = (pose_at(20.3125), pose_at(20.9375));
        let lift =
            |f: &SkeletonFrame, side: &str| f.joint(&format!("Knee{side}")).unwrap().position.z;
        assert!((lift(&a, "Left") - lift(&b, "Left")).abs() > 0.05);
    }

    #[test]
    fn the_loop_closes_without_a_jump() {
        let (end, start) = (pose_at(LOOP_S - 1e-6), pose_at(LOOP_S));
        for (a, b) in end.joints.iter().zip(&start.joints) {
            assert!((a.position - b.position).norm() < 0.03);
        }
        // Consecutive frames move a little, never a leap.
        for k in 0..(LOOP_S * RATE_HZ) as usize {
            let (a, b) = (
                pose_at(k as f64 / RATE_HZ),
                pose_at((k + 1) as f64 / RATE_HZ),
            );
            for (x, y) in a.joints.iter().zip(&b.joints) {
                assert!((x.position - y.position).norm() < 0.15, "frame {k}");
            }
        }
    }
}
