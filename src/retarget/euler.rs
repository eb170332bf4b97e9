//! Euler angles in Blender's six rotation orders. Blender's `XYZ` turns about X, then Y, then
//! Z, each about the parent's fixed axes (extrinsic): `R = Rz · Ry · Rx`. Angles are always
//! given by axis, `[x, y, z]`, whatever the order, as Blender's `rotation_euler` holds them.
//! The conversion itself is glam's.

use glam::{DQuat, EulerRot};
use nalgebra::{Quaternion, UnitQuaternion};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EulerOrder {
    #[default]
    Xyz,
    Xzy,
    Yxz,
    Yzx,
    Zxy,
    Zyx,
}

impl EulerOrder {
    pub const ALL: [EulerOrder; 6] = [
        EulerOrder::Xyz,
        EulerOrder::Xzy,
        EulerOrder::Yxz,
        EulerOrder::Yzx,
        EulerOrder::Zxy,
        EulerOrder::Zyx,
    ];

    /// Blender's name: `XYZ`, `XZY`, ...
    pub fn name(self) -> &'static str {
        match self {
            EulerOrder::Xyz => "XYZ",
            EulerOrder::Xzy => "XZY",
            EulerOrder::Yxz => "YXZ",
            EulerOrder::Yzx => "YZX",
            EulerOrder::Zxy => "ZXY",
            EulerOrder::Zyx => "ZYX",
        }
    }

    pub fn from_name(s: &str) -> Option<EulerOrder> {
        EulerOrder::ALL
            .into_iter()
            .find(|o| o.name().eq_ignore_ascii_case(s))
    }

    /// glam's extrinsic sequence and, for each of its three angles, the axis it turns about.
    fn glam(self) -> (EulerRot, [usize; 3]) {
        match self {
            EulerOrder::Xyz => (EulerRot::XYZEx, [0, 1, 2]),
            EulerOrder::Xzy => (EulerRot::XZYEx, [0, 2, 1]),
            EulerOrder::Yxz => (EulerRot::YXZEx, [1, 0, 2]),
            EulerOrder::Yzx => (EulerRot::YZXEx, [1, 2, 0]),
            EulerOrder::Zxy => (EulerRot::ZXYEx, [2, 0, 1]),
            EulerOrder::Zyx => (EulerRot::ZYXEx, [2, 1, 0]),
        }
    }
}

/// `[x, y, z]` in degrees.
pub fn to_euler_deg(q: &UnitQuaternion<f64>, order: EulerOrder) -> [f64; 3] {
    let c = q.into_inner().coords;
    let (rot, axes) = order.glam();
    let (a, b, c3) = DQuat::from_xyzw(c.x, c.y, c.z, c.w).to_euler(rot);
    let mut out = [0.0; 3];
    for (angle, axis) in [a, b, c3].into_iter().zip(axes) {
        out[axis] = angle.to_degrees();
    }
    out
}

/// The rotation for `[x, y, z]` in degrees.
pub fn from_euler_deg(angles: [f64; 3], order: EulerOrder) -> UnitQuaternion<f64> {
    let (rot, axes) = order.glam();
    let q = DQuat::from_euler(
        rot,
        angles[axes[0]].to_radians(),
        angles[axes[1]].to_radians(),
        angles[axes[2]].to_radians(),
    );
    UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn xyz_is_x_first_about_fixed_axes() {
        // Blender XYZ (10, 20, 30): R = Rz(30) · Ry(20) · Rx(10).
        let r = |axis: Vector3<f64>, deg: f64| {
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians())
        };
        let expected = r(Vector3::z(), 30.0) * r(Vector3::y(), 20.0) * r(Vector3::x(), 10.0);
        let q = from_euler_deg([10.0, 20.0, 30.0], EulerOrder::Xyz);
        assert!(q.angle_to(&expected) < 1e-12);
        let zxy = r(Vector3::y(), 20.0) * r(Vector3::x(), 10.0) * r(Vector3::z(), 30.0);
        assert!(from_euler_deg([10.0, 20.0, 30.0], EulerOrder::Zxy).angle_to(&zxy) < 1e-12);
    }

    #[test]
    fn round_trips_in_every_order() {
        for order in EulerOrder::ALL {
            for angles in [[10.0, 20.0, 30.0], [-45.0, 5.0, 80.0], [0.0, -60.0, 0.0]] {
                let back = to_euler_deg(&from_euler_deg(angles, order), order);
                for k in 0..3 {
                    assert!(
                        (back[k] - angles[k]).abs() < 1e-9,
                        "{order:?} {angles:?} → {back:?}"
                    );
                }
            }
            assert_eq!(EulerOrder::from_name(order.name()), Some(order));
        }
    }
}
