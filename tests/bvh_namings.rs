//! BVH in the common namings and orientations loads as an upright kinect-v1 performer: CMU's
//! cgspeed files (+Y up) and AnimatedDrawings' (+Z up, `LeftHandEnd` for the hand): the head
//! above the hips, the left side at +X, a person's height, the feet on the ground; and the
//! clip that waves the right hand raises the right wrist, not the left.

mod common;

use common::*;
use rigmap::skeleton::Profile;
use rigmap::skeleton::frame::SkeletonFrame;
use rigmap::source::read_take;

fn at(f: &SkeletonFrame, name: &str) -> nalgebra::Point3<f64> {
    let s = Profile::KinectV1.skeleton();
    f.joints[s.joints.iter().position(|j| j.name == name).unwrap()].position
}

#[test]
fn every_clip_stands_upright_with_its_left_at_plus_x() {
    let dir = third_party("bvh");
    let mut clips: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    clips.sort();
    assert!(clips.len() >= 3, "{clips:?}");
    for clip in clips {
        let m = read_take(&clip).unwrap_or_else(|e| panic!("{e}"));
        let name = clip.file_name().unwrap().to_string_lossy().to_string();
        let f = &m.frames[0];
        let height = at(f, "Head").y - at(f, "AnkleLeft").y.min(at(f, "AnkleRight").y);
        // AnimatedDrawings' figure is a child's drawing, about 1 m tall.
        assert!((0.8..2.2).contains(&height), "{name}: {height:.2} m tall");
        assert!(
            at(f, "Head").y > at(f, "HipCenter").y + 0.3 * height,
            "{name}: head not above the hips"
        );
        assert!(
            at(f, "HipLeft").x > at(f, "HipRight").x,
            "{name}: left hip at −x"
        );
        assert!(
            at(f, "ShoulderLeft").x > at(f, "ShoulderRight").x,
            "{name}: left shoulder at −x"
        );
        // Feet forward of the ankles: the performer faces +Z.
        let toes = (at(f, "FootLeft") - at(f, "AnkleLeft")).z;
        assert!(toes > 0.0, "{name}: faces −z ({toes:.3})");
    }
}

#[test]
fn the_waving_clip_raises_the_right_hand() {
    let m = read_take(&third_party("bvh/animdrawings_fair1_wave_hello.bvh")).unwrap();
    let above = |wrist: &str, shoulder: &str| {
        m.frames
            .iter()
            .map(|f| at(f, wrist).y - at(f, shoulder).y)
            .fold(f64::MIN, f64::max)
    };
    let right = above("WristRight", "ShoulderRight");
    let left = above("WristLeft", "ShoulderLeft");
    assert!(
        right > left + 0.1,
        "the right wrist rose {right:.2} m above its shoulder at most, the left {left:.2} m"
    );
}
