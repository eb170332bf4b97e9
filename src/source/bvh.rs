//! BVH motion capture as kinect-v1 frames.
//!
//! The reader parses `HIERARCHY` (ROOT, JOINT, End Site, OFFSET, CHANNELS in any order and any
//! rotation order) and `MOTION`, runs forward kinematics over every frame, and picks from the
//! joints those that stand for the kinect-v1 joints. A rotation channel list such as
//! `Zrotation Xrotation Yrotation` means `R = Rz · Rx · Ry` (each rotation about the joint's
//! axes as already turned by the ones before it), as BVH writers use it.
//!
//! BVH joint names for the kinect-v1 joints, first match wins (the CMU files come in two
//! namings; `end(J)` is the end site of joint J, `mid(A, B)` the point halfway):
//!
//! | kinect-v1 | BVH |
//! |---|---|
//! | HipCenter | Hips |
//! | Spine | Chest, Spine1, Spine (the first not where Neck is) |
//! | ShoulderCenter | Neck |
//! | Head | mid(Head, end(Head)), Head |
//! | ShoulderLeft / Right | LeftArm, LeftShoulder / RightArm, RightShoulder |
//! | ElbowLeft / Right | LeftForeArm, LeftElbow / … |
//! | WristLeft / Right | LeftHand, LeftWrist / … |
//! | HandLeft / Right | LeftFingerBase, LFingers, LeftHandIndex1, LeftHandMiddle1, LeftHandEnd, end(LeftHand) / … |
//! | HipLeft / Right | LeftUpLeg, LeftHip / … |
//! | KneeLeft / Right | LeftLeg, LeftKnee / … |
//! | AnkleLeft / Right | LeftFoot, LeftAnkle / … |
//! | FootLeft / Right | LeftToeBase, LeftToe / … |
//!
//! (In one CMU naming `LeftShoulder` is the clavicle and `LeftArm` the shoulder joint; in the
//! other `LeftCollar` is the clavicle and `LeftShoulder` the shoulder joint: `LeftArm` is
//! looked for first; names also match ignoring case and a `mixamorig:`-style prefix.) BVH is
//! usually right-handed with +Y up, like performer space, and is then taken as it is; a file
//! whose first frame stands with another axis up (+Z, as from Blender) or faces away is turned
//! upright, the left hip to +X. Units: BVH has none; [`Units::Auto`] reads the skeleton's height at rest and takes
//! metres, centimetres or inches where one of them gives a person 1–2.5 m tall, or else scales
//! the skeleton to 1.75 m (the CMU files in `tests/data/bvh` are in such a unit).

use std::path::Path;

use nalgebra::{Matrix4, Point3, Rotation3, Translation3, Vector3};

use super::{Take, TakeError};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, SkeletonFrame};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Units {
    Auto,
    Metres,
    Centimetres,
    Inches,
    /// Metres per file unit.
    Scale(f64),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    XPos,
    YPos,
    ZPos,
    XRot,
    YRot,
    ZRot,
}

#[derive(Debug, Clone)]
pub struct BvhJoint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: Vector3<f64>,
    channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame's values.
    first_channel: usize,
    pub end_site: Option<Vector3<f64>>,
}

/// A parsed BVH file.
#[derive(Debug, Clone)]
pub struct Bvh {
    pub joints: Vec<BvhJoint>,
    pub frame_time_s: f64,
    /// Channel values, one row per frame.
    pub values: Vec<Vec<f64>>,
}

struct Tokens<'a> {
    words: Vec<(usize, &'a str)>,
    at: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Tokens<'a> {
        let words = text
            .lines()
            .enumerate()
            .flat_map(|(n, l)| l.split_whitespace().map(move |w| (n + 1, w)))
            .collect();
        Tokens { words, at: 0 }
    }

    fn line(&self) -> usize {
        self.words
            .get(self.at)
            .or(self.words.last())
            .map_or(1, |w| w.0)
    }

    fn next(&mut self) -> Option<&'a str> {
        let w = self.words.get(self.at).map(|w| w.1);
        self.at += 1;
        w
    }

    fn peek(&self) -> Option<&'a str> {
        self.words.get(self.at).map(|w| w.1)
    }
}

impl Bvh {
    /// Parses BVH text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Bvh, TakeError> {
        let mut t = Tokens::new(text);
        let err = |t: &Tokens, message: String| TakeError::Parse {
            path: path.into(),
            line: t.line(),
            message,
        };
        let expect = |t: &mut Tokens, word: &str| -> Result<(), TakeError> {
            match t.next() {
                Some(w) if w.eq_ignore_ascii_case(word) => Ok(()),
                other => {
                    t.at = t.at.saturating_sub(1);
                    Err(err(
                        t,
                        format!(
                            "expected {word}, found {}",
                            other.unwrap_or("the end of the file")
                        ),
                    ))
                }
            }
        };
        let number = |t: &mut Tokens, what: &str| -> Result<f64, TakeError> {
            let w = t.next();
            match w.map(str::parse::<f64>) {
                Some(Ok(v)) if v.is_finite() => Ok(v),
                _ => {
                    t.at = t.at.saturating_sub(1);
                    Err(err(
                        t,
                        format!(
                            "{what}: expected a number, found {}",
                            w.unwrap_or("the end of the file")
                        ),
                    ))
                }
            }
        };

        expect(&mut t, "HIERARCHY")?;
        let mut joints: Vec<BvhJoint> = Vec::new();
        let mut names = std::collections::HashSet::new();
        let mut stack: Vec<usize> = Vec::new();
        let mut channel_count = 0;
        // The last thing opened: a joint, or an end site (None).
        let mut opened: Vec<Option<usize>> = Vec::new();
        loop {
            let Some(word) = t.next() else {
                return Err(err(&t, "the file ends inside HIERARCHY".into()));
            };
            match word.to_ascii_uppercase().as_str() {
                "ROOT" | "JOINT" => {
                    let name = t
                        .next()
                        .ok_or_else(|| err(&t, "a joint needs a name".into()))?;
                    if word.eq_ignore_ascii_case("ROOT") != stack.is_empty() {
                        return Err(err(
                            &t,
                            format!(
                                "{word} {name}: ROOT starts the hierarchy and JOINT is inside it"
                            ),
                        ));
                    }
                    expect(&mut t, "{")?;
                    expect(&mut t, "OFFSET")?;
                    let offset = Vector3::new(
                        number(&mut t, "OFFSET")?,
                        number(&mut t, "OFFSET")?,
                        number(&mut t, "OFFSET")?,
                    );
                    let mut channels = Vec::new();
                    if t.peek().is_some_and(|w| w.eq_ignore_ascii_case("CHANNELS")) {
                        t.next();
                        let n = number(&mut t, "CHANNELS")?;
                        if !(0.0..=6.0).contains(&n) || n.fract() != 0.0 {
                            return Err(err(
                                &t,
                                format!("CHANNELS {n}: a joint has 0 to 6 channels"),
                            ));
                        }
                        for _ in 0..n as usize {
                            let c = t.next().unwrap_or("");
                            channels.push(match c.to_ascii_lowercase().as_str() {
                                "xposition" => Channel::XPos,
                                "yposition" => Channel::YPos,
                                "zposition" => Channel::ZPos,
                                "xrotation" => Channel::XRot,
                                "yrotation" => Channel::YRot,
                                "zrotation" => Channel::ZRot,
                                _ => return Err(err(&t, format!("unknown channel {c:?}"))),
                            });
                        }
                    }
                    if !names.insert(name) {
                        return Err(err(&t, format!("joint {name:?} is defined twice")));
                    }
                    joints.push(BvhJoint {
                        name: name.into(),
                        parent: stack.last().copied(),
                        offset,
                        first_channel: channel_count,
                        channels,
                        end_site: None,
                    });
                    channel_count += joints.last().map_or(0, |j| j.channels.len());
                    stack.push(joints.len() - 1);
                    opened.push(Some(joints.len() - 1));
                }
                "END" => {
                    expect(&mut t, "Site")?;
                    expect(&mut t, "{")?;
                    expect(&mut t, "OFFSET")?;
                    let offset = Vector3::new(
                        number(&mut t, "OFFSET")?,
                        number(&mut t, "OFFSET")?,
                        number(&mut t, "OFFSET")?,
                    );
                    let &j = stack
                        .last()
                        .ok_or_else(|| err(&t, "End Site outside a joint".into()))?;
                    joints[j].end_site = Some(offset);
                    opened.push(None);
                }
                "}" => match opened.pop() {
                    Some(Some(_)) => {
                        stack.pop();
                        if stack.is_empty() {
                            break;
                        }
                    }
                    Some(None) => {}
                    None => return Err(err(&t, "unbalanced }".into())),
                },
                _ => return Err(err(&t, format!("unexpected {word:?} in HIERARCHY"))),
            }
        }
        expect(&mut t, "MOTION")?;
        expect(&mut t, "Frames:")?;
        let frames = number(&mut t, "Frames")?;
        if frames < 0.0 || frames.fract() != 0.0 || frames > 1e7 {
            return Err(err(&t, format!("Frames: {frames} is not a frame count")));
        }
        expect(&mut t, "Frame")?;
        expect(&mut t, "Time:")?;
        let frame_time_s = number(&mut t, "Frame Time")?;
        if frame_time_s <= 0.0 {
            return Err(err(
                &t,
                format!("Frame Time: {frame_time_s} must be positive"),
            ));
        }
        // The header's count is a claim: reserve no more than the text can hold.
        let mut values =
            Vec::with_capacity((frames as usize).min(text.len() / (2 * channel_count.max(1))));
        for f in 0..frames as usize {
            let mut row = Vec::with_capacity(channel_count);
            for _ in 0..channel_count {
                row.push(number(&mut t, &format!("frame {}", f + 1))?);
            }
            values.push(row);
        }
        if let Some(extra) = t.next() {
            t.at -= 1;
            return Err(err(
                &t,
                format!("{extra:?} after the {frames} frames the header announced"),
            ));
        }
        Ok(Bvh {
            joints,
            frame_time_s,
            values,
        })
    }

    /// World transforms of every joint in frame `f` (None: the rest pose, all channels zero).
    pub fn world(&self, f: Option<usize>) -> Vec<Matrix4<f64>> {
        let mut world: Vec<Matrix4<f64>> = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let mut translation = j.offset;
            let mut rotation = Rotation3::identity();
            if let Some(row) = f.and_then(|f| self.values.get(f)) {
                for (k, c) in j.channels.iter().enumerate() {
                    let v = row[j.first_channel + k];
                    match c {
                        Channel::XPos => translation.x += v,
                        Channel::YPos => translation.y += v,
                        Channel::ZPos => translation.z += v,
                        Channel::XRot => {
                            rotation *=
                                Rotation3::from_axis_angle(&Vector3::x_axis(), v.to_radians())
                        }
                        Channel::YRot => {
                            rotation *=
                                Rotation3::from_axis_angle(&Vector3::y_axis(), v.to_radians())
                        }
                        Channel::ZRot => {
                            rotation *=
                                Rotation3::from_axis_angle(&Vector3::z_axis(), v.to_radians())
                        }
                    }
                }
            }
            let local =
                Translation3::from(translation).to_homogeneous() * rotation.to_homogeneous();
            let m = match j.parent {
                Some(p) => world[p] * local,
                None => local,
            };
            world.push(m);
        }
        world
    }

    /// A joint by name, exactly, else ignoring case and a namespace prefix (Mixamo's
    /// `mixamorig:LeftHand`).
    fn index(&self, name: &str) -> Option<usize> {
        let bare = |n: &str| n.rsplit(':').next().unwrap_or(n).to_ascii_lowercase();
        let want = name.to_ascii_lowercase();
        self.joints
            .iter()
            .position(|j| j.name == name)
            .or_else(|| self.joints.iter().position(|j| bare(&j.name) == want))
    }
}

/// Where a kinect-v1 joint is found in a BVH skeleton.
enum Pick {
    Joint(usize),
    End(usize),
    /// Halfway between the joint and its end site.
    Mid(usize),
}

fn position(world: &[Matrix4<f64>], bvh: &Bvh, pick: &Pick) -> Point3<f64> {
    let at = |j: usize| Point3::from(world[j].fixed_view::<3, 1>(0, 3).into_owned());
    let end = |j: usize| {
        world[j].transform_point(&Point3::from(bvh.joints[j].end_site.unwrap_or_default()))
    };
    match *pick {
        Pick::Joint(j) => at(j),
        Pick::End(j) => end(j),
        Pick::Mid(j) => Point3::from((at(j).coords + end(j).coords) / 2.0),
    }
}

/// The table of the module doc, per side.
fn picks(bvh: &Bvh) -> Result<Vec<Pick>, String> {
    let profile = Profile::KinectV1.skeleton();
    let mut out = Vec::with_capacity(profile.joints.len());
    let rest = bvh.world(None);
    let at_rest = |i: usize| rest[i].fixed_view::<3, 1>(0, 3).into_owned();
    for joint in &profile.joints {
        let (side, base) = if let Some(b) = joint.name.strip_suffix("Left") {
            ("Left", b)
        } else if let Some(b) = joint.name.strip_suffix("Right") {
            ("Right", b)
        } else {
            ("", joint.name)
        };
        let s = side.chars().next().map(String::from).unwrap_or_default(); // "L" / "R"
        let names: Vec<String> = match base {
            "HipCenter" => vec!["Hips".into()],
            "Spine" => vec!["Chest".into(), "Spine1".into(), "Spine".into()],
            "ShoulderCenter" => vec!["Neck".into()],
            "Head" => vec!["mid:Head".into(), "Head".into()],
            "Shoulder" => vec![format!("{side}Arm"), format!("{side}Shoulder")],
            "Elbow" => vec![format!("{side}ForeArm"), format!("{side}Elbow")],
            "Wrist" => vec![format!("{side}Hand"), format!("{side}Wrist")],
            "Hand" => vec![
                format!("{side}FingerBase"),
                format!("{s}Fingers"),
                format!("{side}HandIndex1"),
                format!("{side}HandMiddle1"),
                format!("{side}HandEnd"),
                format!("end:{side}Hand"),
            ],
            "Hip" => vec![format!("{side}UpLeg"), format!("{side}Hip")],
            "Knee" => vec![format!("{side}Leg"), format!("{side}Knee")],
            "Ankle" => vec![format!("{side}Foot"), format!("{side}Ankle")],
            "Foot" => vec![format!("{side}ToeBase"), format!("{side}Toe")],
            other => return Err(format!("no BVH name for {other}")),
        };
        let found = |apart: &dyn Fn(usize) -> bool| {
            names.iter().find_map(|n| {
                if let Some(j) = n.strip_prefix("mid:") {
                    let i = bvh.index(j)?;
                    bvh.joints[i].end_site.map(|_| Pick::Mid(i))
                } else if let Some(j) = n.strip_prefix("end:") {
                    let i = bvh.index(j)?;
                    bvh.joints[i].end_site.map(|_| Pick::End(i))
                } else {
                    bvh.index(n).filter(|&i| apart(i)).map(Pick::Joint)
                }
            })
        };
        // The spine joint must stand apart from the neck: in one CMU naming Spine1 ends where
        // Neck begins (Neck's offset is 0), and picked there it would leave the upper spine no
        // length, a bone that never turns (the shoulders would stay put through a pirouette).
        let neck = (base == "Spine").then(|| bvh.index("Neck")).flatten();
        let apart = |i: usize| neck.is_none_or(|k| (at_rest(i) - at_rest(k)).norm() > 1e-9);
        let found = found(&apart).or_else(|| found(&|_| true));
        match found {
            Some(p) => out.push(p),
            None => {
                return Err(format!(
                    "no joint for kinect-v1 {} (looked for {})",
                    joint.name,
                    names
                        .iter()
                        .map(|n| n.replace("mid:", "").replace("end:", "the end of "))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
    }
    Ok(out)
}

/// Where the kinect-v1 joint `name` is in `world`.
fn joint_at(world: &[Matrix4<f64>], bvh: &Bvh, picks: &[Pick], name: &str) -> Point3<f64> {
    let i = Profile::KinectV1
        .skeleton()
        .joints
        .iter()
        .position(|j| j.name == name)
        .expect("profile joint");
    position(world, bvh, &picks[i])
}

/// The turn from the file's axes into performer space. Most BVH files are +Y up with the
/// performer facing +Z (the left at +X), as performer space is, and are taken as they are; a
/// file whose first frame stands otherwise (+Z up, as Blender and 3ds Max export; or facing
/// away, as a performer seen from behind) is turned so that the trunk points up (hips to head)
/// and the left hip lies at +X: the performer faces the sensor at the start, as a tracker
/// would see them.
fn upright(bvh: &Bvh, picks: &[Pick]) -> Rotation3<f64> {
    let world = bvh.world((!bvh.values.is_empty()).then_some(0));
    let p = |name: &str| joint_at(&world, bvh, picks, name).coords;
    let up = p("Head") - p("HipCenter");
    let left = p("HipLeft") - p("HipRight");
    let Some(up) = up.try_normalize(1e-9) else {
        return Rotation3::identity();
    };
    let Some(left) = (left - up * left.dot(&up)).try_normalize(1e-9) else {
        return Rotation3::identity();
    };
    // Rows: where the file's axes go. Performer space: +X left, +Y up, +Z = left × up.
    let forward = left.cross(&up);
    let turn = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        left.transpose(),
        up.transpose(),
        forward.transpose(),
    ]));
    if turn.angle() < 45f64.to_radians() {
        Rotation3::identity()
    } else {
        turn
    }
}

/// Metres per file unit.
fn scale(bvh: &Bvh, picks: &[Pick], units: Units) -> f64 {
    match units {
        Units::Metres => 1.0,
        Units::Centimetres => 0.01,
        Units::Inches => 0.0254,
        Units::Scale(s) => s,
        Units::Auto => {
            // Height at rest: head above the lowest foot point, along the hierarchy (the rest
            // pose may not stand upright, so add up the leg and trunk lengths instead).
            let world = bvh.world(None);
            let p = |name: &str| joint_at(&world, bvh, picks, name);
            let leg =
                (p("HipLeft") - p("KneeLeft")).norm() + (p("KneeLeft") - p("AnkleLeft")).norm();
            let trunk = (p("HipCenter") - p("Spine")).norm()
                + (p("Spine") - p("ShoulderCenter")).norm()
                + (p("ShoulderCenter") - p("Head")).norm();
            // Leg and trunk to the head's centre are about 0.85 of a person's height.
            let height = (leg + trunk) / 0.85;
            for (unit, m) in [(1.0, 1.0), (0.01, 0.01), (0.0254, 0.0254)] {
                if (1.0..=2.5).contains(&(height * unit)) {
                    return m;
                }
            }
            if height > 0.0 { 1.75 / height } else { 1.0 }
        }
    }
}

/// Reads a BVH file as kinect-v1 frames at the file's frame rate.
pub fn read(path: &Path, units: Units) -> Result<Take, TakeError> {
    let text = std::fs::read_to_string(path).map_err(|source| TakeError::Io {
        path: path.into(),
        source,
    })?;
    let bvh = Bvh::parse(&text, path)?;
    frames(&bvh, path, units)
}

/// Turns a parsed BVH into kinect-v1 frames.
pub fn frames(bvh: &Bvh, path: &Path, units: Units) -> Result<Take, TakeError> {
    let picks = picks(bvh).map_err(|message| TakeError::Invalid {
        path: path.into(),
        message,
    })?;
    let scale = scale(bvh, &picks, units);
    let turn = upright(bvh, &picks);
    let frames = (0..bvh.values.len())
        .map(|f| {
            let world = bvh.world(Some(f));
            let mut frame = SkeletonFrame::empty(Profile::KinectV1, f as f64 * bvh.frame_time_s, 1);
            for (sample, pick) in frame.joints.iter_mut().zip(&picks) {
                let p = turn * position(&world, bvh, pick).coords * scale;
                *sample = JointSample::tracked(Point3::from(p));
            }
            frame
        })
        .collect();
    Ok(Take {
        profile: Profile::KinectV1,
        frames,
        path: path.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n OFFSET 0 0 0\r\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n JOINT Spine\r\n {\r\n  OFFSET 0 10 0\r\n  CHANNELS 3 Xrotation Yrotation Zrotation\r\n  End Site\r\n  {\r\n   OFFSET 0 5 0\r\n  }\r\n }\r\n}\r\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 0 0 0 0 0 0\n0 0 0 90 0 0 0 0 0\n";

    #[test]
    fn parses_channels_and_runs_forward_kinematics() {
        let bvh = Bvh::parse(SMALL, Path::new("s.bvh")).unwrap();
        assert_eq!(bvh.joints.len(), 2);
        assert_eq!(bvh.values.len(), 2);
        let w = bvh.world(Some(0));
        let at = |m: &Matrix4<f64>| m.fixed_view::<3, 1>(0, 3).into_owned();
        assert_eq!(at(&w[1]), Vector3::new(1.0, 12.0, 3.0));
        // 90° about Z at the root turns the spine from +Y to -X.
        let w = bvh.world(Some(1));
        assert!((at(&w[1]) - Vector3::new(-10.0, 0.0, 0.0)).norm() < 1e-9);
        let end = w[1].transform_point(&Point3::new(0.0, 5.0, 0.0));
        assert!((end - Point3::new(-15.0, 0.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn rotation_order_follows_the_channel_list() {
        // Zrotation 90 then Xrotation 90 (R = Rz · Rx): the child offset +Y goes to +Z
        // under Rx, then +Z stays +Z under Rz.
        let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nJOINT B\n{\nOFFSET 0 1 0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n90 90 0\n";
        let bvh = Bvh::parse(text, Path::new("o.bvh")).unwrap();
        let w = bvh.world(Some(0));
        let b = w[1].fixed_view::<3, 1>(0, 3).into_owned();
        assert!((b - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9, "{b:?}");
    }

    #[test]
    fn errors_name_file_and_line() {
        let bad = SMALL.replace("OFFSET 0 10 0", "OFFSET 0 ten 0");
        let err = Bvh::parse(&bad, Path::new("s.bvh"))
            .unwrap_err()
            .to_string();
        assert_eq!(err, "s.bvh:8: OFFSET: expected a number, found ten");
        let short = SMALL.replace("0 0 0 90 0 0 0 0 0\n", "0 0 0 90\n");
        let err = Bvh::parse(&short, Path::new("s.bvh"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("frame 2: expected a number, found the end of the file"),
            "{err}"
        );
        let err = Bvh::parse("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\n", Path::new("s.bvh"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("ends inside HIERARCHY"), "{err}");
        let err = Bvh::parse(
            &SMALL.replace("Frame Time: 0.5", "Frame Time: 0"),
            Path::new("s.bvh"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("must be positive"), "{err}");
        // Missing kinect joints are named.
        let bvh = Bvh::parse(SMALL, Path::new("s.bvh")).unwrap();
        let err = frames(&bvh, Path::new("s.bvh"), Units::Auto)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("no joint for kinect-v1 ShoulderCenter (looked for Neck)"),
            "{err}"
        );
    }

    #[test]
    fn the_upper_spine_turns_with_the_shoulders_where_spine1_ends_at_the_neck() {
        use crate::retarget::human::{HumanTracker, TrackerSettings};
        // CMU's 5/11 in the MotionBuilder naming: Spine1 and Neck stand at one point. The
        // kinect-v1 Spine is then the file's Spine, and the upper spine keeps its length.
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/bvh/cmu_05_11_dance_sidesteps_pirouette.bvh");
        let take = read(&path, Units::Auto).unwrap();
        let skeleton = Profile::KinectV1.skeleton();
        let joint = |n: &str| skeleton.joints.iter().position(|j| j.name == n).unwrap();
        let bone = |n: &str| skeleton.bones.iter().position(|b| b.name == n).unwrap();
        let (spine, neck) = (joint("Spine"), joint("ShoulderCenter"));
        let (left, right) = (joint("ShoulderLeft"), joint("ShoulderRight"));
        let mut tracker = HumanTracker::new(skeleton, TrackerSettings::default());
        let yaw = |v: Vector3<f64>| v.z.atan2(v.x).to_degrees();
        let (mut turned, mut off) = (0.0f64, 0usize);
        for f in &take.frames[1..] {
            let length = (f.joints[neck].position - f.joints[spine].position).norm();
            assert!(length > 0.05, "upper spine {length} m at {} s", f.time_s);
            tracker.update(f);
            // The upper spine's frame turns as the shoulder line does, through every pirouette.
            let across = yaw(f.joints[left].position - f.joints[right].position);
            let turn = yaw(tracker.world_delta(bone("spine.001")) * Vector3::x());
            turned = turned.max(across.abs());
            let d = (turn - across + 540.0).rem_euclid(360.0) - 180.0;
            off += usize::from(d.abs() > 20.0);
        }
        assert!(turned > 150.0, "the dancer turns round ({turned}°)");
        assert!(
            off * 50 < take.frames.len(),
            "{off} frames off the shoulder line"
        );
    }
}
