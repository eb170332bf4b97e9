//! Rotation conventions shared by the armature loaders, the retargeter and the outputs: Euler
//! angles in Blender's six orders ([`euler`]), and how a joint's frame becomes a bone's
//! ([`align_y`]). It depends on nothing else in rigmap, so every layer above can use it.

pub mod euler;

use nalgebra::{Unit, UnitQuaternion, Vector3};

/// Turns a frame so that its +Y points along `direction` by the smallest rotation, keeping
/// its X and Z as close as possible: how a joint node's orientation becomes a bone frame when
/// the file's joint axes do not follow the bone.
pub fn align_y(frame: &UnitQuaternion<f64>, direction: &Vector3<f64>) -> UnitQuaternion<f64> {
    let y = frame * Vector3::y();
    let dir = direction.normalize();
    let turn = UnitQuaternion::rotation_between(&y, &dir).unwrap_or_else(|| {
        // Opposite: turn half a revolution about the frame's own X.
        UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(frame * Vector3::x()),
            std::f64::consts::PI,
        )
    });
    turn * frame
}
