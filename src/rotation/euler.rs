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

    /// The axes (0 = x, 1 = y, 2 = z) of its first, middle and last rotations.
    pub fn axes(self) -> [usize; 3] {
        self.glam().1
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

/// The other Euler triple of the same rotation: every rotation but a gimbal-locked one has
/// two, `(a, b, c)` and `(a + 180°, 180° − b, c + 180°)` in the order's own sequence. The one
/// [`to_euler_deg`] gives keeps the middle angle within ±90°, so a bone whose middle angle
/// passes 90° flips its other two angles by half a turn; the other triple continues them.
/// Angles in (−180, 180].
pub fn other_solution(deg: [f64; 3], order: EulerOrder) -> [f64; 3] {
    let (_, [first, middle, last]) = order.glam();
    let mut out = deg;
    out[first] += 180.0;
    out[middle] = 180.0 - out[middle];
    out[last] += 180.0;
    out.map(wrap_deg)
}

/// At gimbal lock (the middle angle at ±90°) only the sum or difference of the other two
/// angles is defined, and a decomposition picks one of them arbitrarily (0°). The triple that
/// keeps the first angle where it was and moves the last one to make up the same rotation;
/// `None` away from the lock.
fn gimbal_locked(e: [f64; 3], order: EulerOrder, last: &[f64; 3]) -> Option<[f64; 3]> {
    let [first, middle, third] = order.axes();
    if (e[middle].abs() - 90.0).abs() > 1e-3 {
        return None;
    }
    let q = from_euler_deg(e, order);
    let shift = last[first] - e[first];
    [1.0, -1.0].into_iter().find_map(|sign| {
        let mut t = e;
        t[first] = last[first];
        t[third] = wrap_deg(e[third] + sign * shift);
        (from_euler_deg(t, order).angle_to(&q) < 1e-6).then_some(t)
    })
}

/// Of a rotation's two Euler triples, the one nearest `last` (the triple chosen the frame
/// before, each angle compared modulo a turn): a bone whose middle angle passes 90° keeps its
/// other two angles turning instead of flipping by half a turn. At gimbal lock, the triple
/// that keeps the first angle as it was. Angles in (−180, 180].
pub fn nearest_triple(e: [f64; 3], order: EulerOrder, last: &[f64; 3]) -> [f64; 3] {
    let e = gimbal_locked(e, order, last).unwrap_or(e);
    let other = other_solution(e, order);
    let far =
        |t: &[f64; 3]| -> f64 { t.iter().zip(last).map(|(a, l)| wrap_deg(a - l).abs()).sum() };
    if far(&other) < far(&e) { other } else { e }
}

/// Into (−180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r > 180.0 { r - 360.0 } else { r }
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
